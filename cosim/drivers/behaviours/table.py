"""The transition table: the one place that says which event moves the driver from which
behaviour to which. A row to the behaviour itself keeps it (no ``exit``/``enter``); a
(behaviour, event) pair that is not here is a fault the machine reports. A new behaviour is a
new module with a :class:`~cosim.drivers.behaviours.base.Behaviour` subclass, its entry in
:data:`BEHAVIOURS` and its rows here.

Events (who reports them):

- ``blocked`` / ``free``: a car that is not parked is across the route ahead / no longer
  (the road watch, :func:`cosim.drivers.behaviours.watch.route_blocked`);
- ``standstill``: the car stood still (out of marks away from the goal, or trapped) and got a
  new route from there: a correction near the goal, else a route round the cars standing near;
- ``room``: a manoeuvre that makes room for cars waiting for the ego is planned;
- ``no_route``: no drivable route is left;
- ``guard``: the stopping check stood the car; ``new_route``: its route has been replaced;
- ``rejoin``: the avoider handed back (or holds on only because the marks are out of reach)
  and the route to the goal is joined again from where the car stands;
- ``room_made``: the cars made room for have gone, a new route to the goal is found;
- ``stuck``: on the way to the pose to make room at, the car stood still; a route to the goal;
- ``person`` / ``person_gone``: a person is in the ego's way / no one has been for a while
  (:func:`cosim.drivers.behaviours.yield_to_person.people_in_way`);
- ``creep``: the ego and the people in its way stood still; a route round them.
"""

from __future__ import annotations

from cosim.drivers.behaviours.base import Behaviour
from cosim.drivers.behaviours.follow import Follow
from cosim.drivers.behaviours.give_up import GiveUp
from cosim.drivers.behaviours.make_room import MakeRoom
from cosim.drivers.behaviours.stand import Stand
from cosim.drivers.behaviours.wait import Wait
from cosim.drivers.behaviours.yield_to_person import YieldToPerson

BEHAVIOURS: dict[str, type[Behaviour]] = {
    b.name: b for b in (Follow, Wait, Stand, GiveUp, MakeRoom, YieldToPerson)
}
START = "follow"  # where a run with a route starts (one without starts in GIVE_UP)
GIVE_UP = "give_up"

TRANSITIONS: dict[tuple[str, str], str] = {
    ("follow", "blocked"): "wait",
    ("follow", "guard"): "stand",
    ("follow", "rejoin"): "follow",
    ("follow", "standstill"): "follow",
    ("follow", "room"): "make_room",
    ("follow", "no_route"): "give_up",
    ("wait", "free"): "follow",
    ("wait", "standstill"): "wait",
    ("wait", "room"): "make_room",
    ("stand", "guard"): "stand",
    ("stand", "blocked"): "wait",
    ("stand", "new_route"): "follow",
    ("stand", "rejoin"): "follow",
    ("stand", "standstill"): "follow",
    ("stand", "room"): "make_room",
    ("stand", "no_route"): "give_up",
    ("make_room", "guard"): "make_room",
    ("make_room", "room"): "make_room",
    ("make_room", "rejoin"): "follow",
    ("make_room", "room_made"): "follow",
    ("make_room", "stuck"): "follow",
    ("make_room", "no_route"): "give_up",
    ("follow", "person"): "yield_to_person",
    ("wait", "person"): "yield_to_person",
    ("stand", "person"): "yield_to_person",
    ("yield_to_person", "person_gone"): "follow",
    ("yield_to_person", "creep"): "follow",
    ("yield_to_person", "standstill"): "yield_to_person",
    ("yield_to_person", "room"): "make_room",
    ("yield_to_person", "no_route"): "give_up",
}


def mermaid() -> str:
    """The table as a Mermaid state diagram (``docs/behaviours.md`` shows it)."""
    lines = ["stateDiagram-v2", f"    [*] --> {START}", f"    [*] --> {GIVE_UP}: no route"]
    for (source, event), target in TRANSITIONS.items():
        lines.append(f"    {source} --> {target}: {event}")
    lines.extend(f"    {name} --> [*]" for name, b in BEHAVIOURS.items() if b.final)
    return "\n".join(lines)
