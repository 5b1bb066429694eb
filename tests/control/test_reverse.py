"""Reverse gear and cusps: mark segments, trackers in reverse, the stop at a cusp, (m, 3) marks
unchanged, and what the supervisors do while reversing."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from control import (
    Command,
    ControlError,
    NNTracker,
    PurePursuit,
    Situation,
    Supervisor,
    SupervisorConfig,
    VehicleParams,
    VehicleState,
)
from control.nn import FEATURE_NAMES, features
from control.pursuit import (
    MarkTracker,
    PathBatch,
    TrackerConfig,
    split_segments,
    steer_jump_speed,
    track_state,
)
from control.train import R_MIN, backin_marks, manoeuvre_marks, random_marks, random_start
from control.vehicle import step_vehicle

P = VehicleParams()
DATA = Path(__file__).parent / "data"
GEAR_WEIGHTS = "tracker"  # the shipped weights, trained with reverse segments (control/data)


def gear_tracker() -> NNTracker:
    tr = NNTracker.load_default(name=GEAR_WEIGHTS)
    assert tr.uses_gear
    return tr


def drive(
    tracker: MarkTracker, marks: np.ndarray, start: VehicleState, max_steps: int = 900
) -> dict:
    """Closed loop with step_vehicle in the tracker's gear; what happened at each gear change."""
    tracker.reset()
    s = start
    flips: list[tuple[float, float]] = []  # (|v|, distance to the cusp) when the gear changed
    cusps = [seg.marks[0, :2] for seg in split_segments(marks)]
    gear, min_v, max_v, done = 1, 0.0, 0.0, False
    for _ in range(max_steps):
        cmd, _, done = tracker.command(s, marks)
        if tracker.gear != gear:
            c = cusps[tracker.segment_index]
            flips.append((abs(s.v), math.hypot(s.x - c[0], s.y - c[1])))
        gear = tracker.gear
        if done:
            break
        s = step_vehicle(s, cmd, 0.1, P, gear=gear)
        min_v, max_v = min(min_v, s.v), max(max_v, s.v)
        if gear < 0:
            assert s.v <= 0.0
    return {"state": s, "flips": flips, "min_v": min_v, "max_v": max_v, "done": done}


def test_gear_weights_formats_agree_and_carry_reverse_metrics() -> None:
    import importlib.resources

    base = Path(str(importlib.resources.files("control").joinpath("data")))
    pt = NNTracker.load(base / f"{GEAR_WEIGHTS}.pt")
    npz = NNTracker.load(base / f"{GEAR_WEIGHTS}.npz")
    for (w0, b0), (w1, b1) in zip(pt.layers, npz.layers, strict=True):
        np.testing.assert_array_equal(w0, w1)
        np.testing.assert_array_equal(b0, b1)
    assert pt.uses_gear and pt.meta["features"] == list(FEATURE_NAMES)
    assert pt.config.reverse_speed < P.max_reverse_speed
    m = pt.meta["metrics"]
    assert set(m) == {"smooth", "sharp", "fwd_gear", "reverse", "cusp"}
    assert m["cusp"]["nn"]["done_mean"] == 1.0 and m["cusp"]["nn"]["cusp_speed_max"] < 0.05
    assert m["reverse"]["nn"]["reverse_speed_max"] <= P.max_reverse_speed


# --- (m, 3) marks: the commands of the code before gears existed ---------------------------------
# recorded with the code of commit 0343bf1 (before the gear changes), /tmp script: marks from
# random_marks(default_rng(SeedSequence([2024, 9])), sharp_prob=0.5, jitter=0.05), its
# random_start, 120 steps of 0.1 s, every 20th command
RECORDED = {
    "pp": [
        (0, 0.4205403575826598, 1.5, 0, False),
        (20, 0.10670290658322687, 0.29531160651108435, 0, False),
        (40, 0.47796809750737757, -0.24964392777178424, 3, False),
        (60, 0.39905207779664165, -0.0018848728237015333, 5, False),
        (80, 0.12024824185850558, -0.9981947456794256, 6, False),
        (100, 0.13449814202291716, -4.0, 6, True),
    ],
    "nn": [
        (0, 0.40620995125615883, 1.4820916196540532, 0, False),
        (20, 0.11557955149296667, 0.3311465897334518, 0, False),
        (40, 0.47810104328958214, -0.23536115334608942, 3, False),
        (60, 0.38577372740120325, -0.21165405822702182, 5, False),
        (80, 0.13246874797999175, -1.3344859851743323, 6, False),
        (100, 0.13432425215651447, -4.0, 6, True),
    ],
}
RECORDED_FINAL = {
    "pp": (-3.3385780409737005, 22.40253730156786, 1.2625114556231922, 0.0, 0.13449814202291716),
    "nn": (-3.333366154830332, 22.407885608506724, 1.2577515418566627, 0.0, 0.13432425215651447),
}


@pytest.mark.parametrize("name", ["pp", "nn"])
def test_m3_marks_give_the_recorded_commands(name: str) -> None:
    rng = np.random.default_rng(np.random.SeedSequence([2024, 9]))
    marks = random_marks(rng, sharp_prob=0.5, jitter=0.05)
    s = random_start(rng, marks)
    # the NN with the first, forward-only weights (20 features, no gear), as shipped then
    tr = PurePursuit() if name == "pp" else NNTracker.load(DATA / "tracker_v1.npz")
    got = []
    for k in range(120):
        cmd, mi, done = tr.command(s, marks)
        assert tr.gear == 1 and not tr.stopping_for_cusp and tr.segment_index == 0
        if k % 20 == 0:
            got.append((k, cmd.steer, cmd.accel, mi, done))
        s = step_vehicle(s, cmd, 0.1, P)
    for g, r in zip(got, RECORDED[name], strict=True):
        assert g[0] == r[0] and g[3:] == r[3:]
        assert g[1:3] == pytest.approx(r[1:3], rel=1e-12, abs=1e-14)
    assert (s.x, s.y, s.psi, s.v, s.steer) == pytest.approx(RECORDED_FINAL[name], rel=1e-12)


def test_m4_all_forward_marks_are_one_manoeuvre_segment() -> None:
    """All-forward (m, 4) marks: one segment, no gear change, driven to the end (as a manoeuvre,
    so not command for command as the same (m, 3) marks)."""
    rng = np.random.default_rng(11)
    marks = random_marks(rng)
    start = random_start(rng, marks)
    m4 = np.column_stack([marks, np.ones(len(marks))])
    tr = PurePursuit()
    out = drive(tr, m4, start)
    s = out["state"]
    assert out["done"] and out["flips"] == [] and tr.n_segments == 1 and tr.gear == 1
    assert math.hypot(s.x - marks[-1, 0], s.y - marks[-1, 1]) < 0.3


# --- segments ---------------------------------------------------------------------------------
def test_split_segments_share_the_cusp_and_flip_reverse_headings() -> None:
    marks = manoeuvre_marks(0, 0, 0, [(1, [(4.0, 0.0)]), (-1, [(3.0, 0.0)]), (1, [(2.0, 0.0)])])
    segs = split_segments(marks)
    assert [s.gear for s in segs] == [1, -1, 1]
    cusp = int(np.nonzero(marks[:, 3] < 0)[0][0]) - 1
    assert segs[1].index[0] == cusp and np.allclose(segs[1].marks[0, :2], marks[cusp, :2])
    # the reverse segment runs towards -x, the car facing +x
    assert np.allclose(marks[marks[:, 3] < 0, 2], 0.0)
    assert np.allclose(np.abs(segs[1].marks[:, 2]), math.pi)
    assert segs[1].marks[-1, 0] == pytest.approx(1.0)
    with pytest.raises(ControlError, match="gear"):
        split_segments(np.array([[0, 0, 0, 2.0]]))
    with pytest.raises(ControlError, match=r"\(m, 3\).*\(m, 4\)"):
        split_segments(np.zeros((3, 5)))
    with pytest.raises(ControlError, match="non-finite"):
        split_segments(np.array([[0, 0, 0, 1.0], [np.nan, 0, 0, 1.0]]))


def test_gear_marks_extend_along_the_end_arc_and_m3_marks_straight() -> None:
    r = R_MIN
    marks = manoeuvre_marks(0, 0, 0, [(1, [(math.pi / 2 * r, 1.0 / r)])], spacing=0.5)
    arc = PathBatch([marks[:, :3]], arc_end=True)
    straight = PathBatch([marks[:, :3]])
    q = arc.total[:, None] + np.array([[2.0]])
    kappa = arc.curvature_at(q)[0, 0]
    assert kappa == pytest.approx(1.0 / r, rel=0.05)  # past the end: on the same circle
    assert straight.curvature_at(q)[0, 0] == pytest.approx(0.0, abs=1e-9)
    px, py = arc.points_at(q)
    assert math.hypot(px[0, 0], py[0, 0] - r) == pytest.approx(r, abs=0.02)


def test_manoeuvre_speed_slows_where_the_wheels_must_swing() -> None:
    # an S at the minimum radius: the wheel angle jumps from full left to full right
    r = R_MIN
    marks = manoeuvre_marks(
        0, 0, 0, [(1, [(4.0, 0.0), (2.0, 1.0 / r), (2.0, -1.0 / r), (6.0, 0.0)])], 0.1
    )
    paths = PathBatch([marks[:, :3]], arc_end=True)
    cfg, seg = TrackerConfig(), np.zeros(1, dtype=np.int64)
    v = {}
    for i in range(len(marks)):  # the car on each mark in turn (the projection is local)
        x, y, h = marks[i, :3]
        ts = track_state(paths, seg, np.array([x]), np.array([y]), np.array([h]), 0.3)
        seg = ts.seg
        v[i] = float(steer_jump_speed(paths, ts, cfg, P)[0])
    far, swing = v[0], v[59]  # 0.1 m / 6 m along: 6 m before the S / where it swings
    assert far > 2.0 and swing < 0.7 and swing == pytest.approx(min(v.values()), abs=0.1)


def test_nn_features_gear_and_manoeuvre_columns() -> None:
    marks = manoeuvre_marks(0, 0, 0, [(-1, [(6.0, 0.0)])], spacing=0.5)
    paths = PathBatch([split_segments(marks)[0].marks])
    args = (np.array([0.0]), np.array([0.0]), np.array([math.pi]))
    ts = track_state(paths, np.zeros(1, dtype=np.int64), *args, 0.3)
    f_default = features(paths, ts, *args, np.array([0.5]), np.array([0.0]), P)
    f_rev = features(
        paths, ts, *args, np.array([0.5]), np.array([0.0]), P, np.array([-1.0]), np.array([True])
    )
    assert FEATURE_NAMES[-2:] == ("gear", "manoeuvre")
    assert list(f_default[0, -2:]) == [1.0, 0.0] and list(f_rev[0, -2:]) == [-1.0, 1.0]
    assert np.array_equal(f_default[:, :-2], f_rev[:, :-2])


# --- pure pursuit in reverse --------------------------------------------------------------------
def reverse_path(kind: str) -> np.ndarray:
    r = R_MIN
    pieces = {
        "straight": [(8.0, 0.0)],
        "arc_rmin": [(math.pi / 2 * r, 1.0 / r), (1.0, 0.0)],
        "arc_rmin_right": [(math.pi * r, -1.0 / r), (1.0, 0.0)],
        "s_curve": [(0.8 * r, 1.0 / r), (1.0, 0.0), (0.8 * r, -1.0 / r), (1.5, 0.0)],
    }[kind]
    return manoeuvre_marks(3.0, -2.0, 0.7, [(-1, pieces)], spacing=0.5)


@pytest.mark.parametrize("kind", ["straight", "arc_rmin", "arc_rmin_right", "s_curve"])
@pytest.mark.parametrize("which", ["pp", "nn"])
def test_reverse_paths_are_tracked_to_the_end(kind: str, which: str) -> None:
    marks = reverse_path(kind)
    tr = PurePursuit() if which == "pp" else gear_tracker()
    start = VehicleState(3.0, -2.0, 0.7)  # standing at the start, facing against the travel
    out = drive(tr, marks, start)
    s = out["state"]
    assert out["done"] and tr.gear == -1
    assert out["max_v"] == 0.0 and -P.max_reverse_speed <= out["min_v"] < -0.5
    assert math.hypot(s.x - marks[-1, 0], s.y - marks[-1, 1]) < 0.2
    heading_err = abs((s.psi - marks[-1, 2] + math.pi) % (2 * math.pi) - math.pi)
    assert heading_err < math.radians(3)


def test_pure_pursuit_look_ahead_is_behind_the_car_and_steers_the_rear() -> None:
    # reversing towards -x with the path 0.5 m to the car's left: pure pursuit aims at a point
    # behind the car and swings the rear axle over onto the path
    marks = manoeuvre_marks(0.0, 0.5, 0.0, [(-1, [(10.0, 0.0)])], spacing=0.5)
    tr = PurePursuit()
    s = VehicleState(0.0, 0.0, 0.0)
    for _ in range(60):
        cmd, _, _ = tr.command(s, marks)
        s = step_vehicle(s, cmd, 0.1, P, gear=tr.gear)
    assert s.x < -2.0  # moved backwards
    assert abs(s.y - 0.5) < 0.1  # and onto the path


# --- cusps --------------------------------------------------------------------------------------
@pytest.mark.parametrize("which", ["pp", "nn"])
@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4, 5])
def test_backin_manoeuvres_stop_at_each_cusp_and_reach_the_end(which: str, seed: int) -> None:
    marks = backin_marks(np.random.default_rng(seed))
    n_cusps = int((np.diff(marks[:, 3]) != 0).sum())
    tr = PurePursuit() if which == "pp" else gear_tracker()
    out = drive(tr, marks, VehicleState(-0.5, 0.1, 0.05))
    s = out["state"]
    assert out["done"] and tr.n_segments == n_cusps + 1 >= 2
    assert len(out["flips"]) == n_cusps
    for speed, dist in out["flips"]:
        assert speed < 0.05  # standing when the gear changes
        assert dist < 0.4  # near the cusp
    assert -P.max_reverse_speed <= out["min_v"] and out["max_v"] <= P.max_speed
    assert math.hypot(s.x - marks[-1, 0], s.y - marks[-1, 1]) < 0.25
    heading_err = abs((s.psi - marks[-1, 2] + math.pi) % (2 * math.pi) - math.pi)
    assert heading_err < math.radians(5)


@pytest.mark.parametrize("which", ["pp", "nn"])
def test_a_short_correction_is_driven_not_skipped(which: str) -> None:
    """A correction seen in a co-simulation (E2's bay): 0.29 m back, 0.58 m forward, turning
    the car by 10 degrees; both pieces are shorter than the (m, 3) stop tolerance of 0.3 m."""
    marks = np.array(
        [
            [38.7588, 28.8614, 1.3913, 1.0],
            [38.7156, 28.5747, 1.4513, -1.0],
            [38.7500, 29.1500, 1.5708, 1.0],
        ]
    )
    tr = PurePursuit() if which == "pp" else gear_tracker()
    out = drive(tr, marks, VehicleState(38.7588, 28.8614, 1.3913), max_steps=300)
    s = out["state"]
    assert out["done"] and len(out["flips"]) == 2 and out["min_v"] < -0.05
    assert math.hypot(s.x - 38.75, s.y - 29.15) < 0.03
    assert abs(s.psi - math.pi / 2) < math.radians(1.5)


def test_tracker_reports_gear_and_stopping_for_the_cusp() -> None:
    marks = manoeuvre_marks(0, 0, 0, [(1, [(6.0, 0.0)]), (-1, [(4.0, 0.0)])], spacing=0.5)
    tr = PurePursuit()
    s = VehicleState(0.0, 0.0, 0.0)
    seen = []
    for _ in range(400):
        cmd, _, done = tr.command(s, marks)
        seen.append((tr.gear, tr.stopping_for_cusp, s.v))
        if done:
            break
        s = step_vehicle(s, cmd, 0.1, P, gear=tr.gear)
    assert done
    gears = [g for g, _, _ in seen]
    flip = gears.index(-1)
    assert all(g == 1 for g in gears[:flip]) and all(g == -1 for g in gears[flip:])
    assert seen[flip - 1][1]  # stopping for the cusp just before the gear changed
    assert not any(st for _, st, _ in seen[flip:])  # the last segment has no cusp
    assert abs(seen[flip][2]) < 0.05
    assert s.x == pytest.approx(2.0, abs=0.3)


def test_wheels_turn_at_the_cusp_before_the_car_moves() -> None:
    # forward straight, then reverse along an arc at the minimum radius
    r = R_MIN
    marks = manoeuvre_marks(
        0, 0, 0, [(1, [(5.0, 0.0)]), (-1, [(math.pi / 2 * r, -1.0 / r)])], spacing=0.5
    )
    tr = PurePursuit()
    s = VehicleState(0.0, 0.0, 0.0)
    moved_with = None
    for _ in range(400):
        cmd, _, done = tr.command(s, marks)
        if done:
            break
        s = step_vehicle(s, cmd, 0.1, P, gear=tr.gear)
        if tr.gear < 0 and moved_with is None and s.v < -0.01:
            moved_with = s.steer
    assert done and moved_with is not None
    assert abs(moved_with) > P.max_steer - 0.15  # near full lock before rolling back


def test_new_marks_mid_run_start_from_the_first_segment() -> None:
    marks = manoeuvre_marks(0, 0, 0, [(1, [(3.0, 0.0)]), (-1, [(3.0, 0.0)])], spacing=0.5)
    tr = PurePursuit()
    s = VehicleState(0.0, 0.0, 0.0)
    for _ in range(200):
        cmd, _, _ = tr.command(s, marks)
        s = step_vehicle(s, cmd, 0.1, P, gear=tr.gear)
    assert tr.gear == -1
    tr.command(s, marks + np.array([0.0, 0.01, 0.0, 0.0]))
    assert tr.segment_index == 0 and tr.gear == 1


def test_the_tracker_says_which_marks_its_segments_are_of() -> None:
    marks = manoeuvre_marks(0, 0, 0, [(1, [(3.0, 0.0)]), (-1, [(3.0, 0.0)])], spacing=0.5)
    tr = PurePursuit()
    assert not tr.follows(marks) and tr.segment_count == 0
    tr.command(VehicleState(0.0, 0.0, 0.0), marks)
    assert tr.follows(marks) and tr.segment_count == 2
    assert not tr.follows(marks.copy())  # the same values, another route's array
    tr.reset()
    assert not tr.follows(marks) and tr.segment_count == 0


# --- supervisor ---------------------------------------------------------------------------------
NN = Command(0.1, 0.5)
FC = Command(-0.4, -1.0)


def sit(t: float, **kw: object) -> Situation:
    base = dict(t=t, conflict=False, nearest_range=5.0, marks_in_reach=True, cross_track_error=0.0)
    base.update(kw)
    return Situation(**base)  # type: ignore[arg-type]


@pytest.mark.parametrize("policy", ["paper", "smooth"])
def test_reversing_never_engages_the_fc(policy: str) -> None:
    sup = Supervisor(SupervisorConfig(policy=policy))
    # triggers that engage the FC forward: too close (paper), emergency (smooth), marks lost
    for k in range(10):
        cmd, d = sup.step(
            sit(0.1 * k, gear=-1, nearest_range=0.2, marks_in_reach=False), NN, FC, 0.1
        )
        assert d.mode == "NN" and d.reason == "clear" and d.blend == 0.0
    assert cmd == NN or policy == "smooth"
    # at a cusp in forward gear as well
    sup.reset()
    cmd, d = sup.step(sit(0.0, at_cusp=True, nearest_range=0.2), NN, FC, 0.1)
    assert d.mode == "NN" and cmd == NN


@pytest.mark.parametrize("policy", ["paper", "smooth"])
def test_reverse_conflict_and_rear_range_stop_and_wait(policy: str) -> None:
    cfg = SupervisorConfig(policy=policy)
    sup = Supervisor(cfg)
    cmd, d = sup.step(sit(0.0, gear=-1), NN, FC, 0.1)
    assert d.mode == "NN"
    cmd, d = sup.step(sit(0.1, gear=-1, conflict=True), NN, FC, 0.1)
    assert (d.mode, d.reason, d.blend) == ("FC", "conflict", 1.0)
    assert cmd.accel == -cfg.wait_decel  # a full brake at once (no jerk limit on a stop)
    # the conflict clears: paper drives on at once, smooth waits for conflict_clear_time
    t, reasons = 0.2, []
    while t < 0.2 + cfg.conflict_clear_time + 0.25:
        cmd, d = sup.step(sit(t, gear=-1), NN, FC, 0.1)
        reasons.append(d.reason)
        t += 0.1
    if policy == "paper":
        assert set(reasons) == {"clear"}
    else:
        n_wait = reasons.index("clear")
        assert set(reasons[:n_wait]) == {"wait"} and n_wait >= 19
    # a rear beam close behind the car
    sup.reset()
    cmd, d = sup.step(sit(0.0, gear=-1, rear_range=0.2), NN, FC, 0.1)
    assert (d.mode, d.reason) == ("FC", "rear_close") and cmd.accel == -cfg.wait_decel
    cmd, d = sup.step(sit(0.1, gear=-1, rear_range=0.4), NN, FC, 0.1)  # between stop and resume
    assert d.reason == ("clear" if policy == "paper" else "wait")
    cmd, d = sup.step(sit(0.2, gear=-1, rear_range=0.6), NN, FC, 0.1)
    assert d.reason == "clear" and d.mode == "NN"
    # forward gear: the rear range means nothing
    sup.reset()
    _, d = sup.step(sit(0.0, rear_range=0.1), NN, FC, 0.1)
    assert d.mode == "NN"


@pytest.mark.parametrize("policy", ["paper", "smooth"])
def test_no_blend_across_a_gear_change(policy: str) -> None:
    sup = Supervisor(SupervisorConfig(policy=policy))
    t = 0.0
    for _ in range(8):  # forward conflict: FC takes over (smooth: blending in)
        _, d = sup.step(sit(t, conflict=True), NN, FC, 0.1)
        t += 0.1
    assert d.blend > 0.0 and sup.target == "FC"
    cmd, d = sup.step(sit(t, gear=-1), NN, FC, 0.1)  # the gear changes: pure NN at once
    assert d.mode == "NN" and d.blend == 0.0 and sup.target == "NN"
    if policy == "paper":
        assert cmd == NN
    cmd, d = sup.step(sit(t + 0.1), NN, FC, 0.1)  # and back to forward: NN, no blend
    assert d.mode == "NN" and d.blend == 0.0


# recorded with the supervisor of commit 0343bf1 (before gears), same random sequence
RECORDED_SUP = {
    "paper": [
        (7, "FC", "marks_lost", 1.0, 0.4031955883507381, -0.1049894897398651),
        (32, "NN", "clear", 0.0, -0.40212974558887804, -0.2612566080555161),
        (57, "FC", "conflict", 1.0, 0.1754006668747644, -0.2999326570579409),
        (82, "NN", "clear", 0.0, -0.11023881224144516, -0.023804252254820746),
        (107, "NN", "clear", 0.0, -0.23084304599805427, -0.38699268838922196),
        (132, "FC", "marks_lost", 1.0, -0.47296441686698043, -0.2593626857994462),
        (157, "FC", "marks_lost", 1.0, -0.2499159484255873, 0.16288894224602146),
        (182, "NN", "clear", 0.0, -0.10415270641760799, -0.03905970602409681),
    ],
    "smooth": [
        (7, "NN", "clear", 0.0, -0.00030725946800336246, 0.45597893001872625),
        (32, "FC", "dwell", 1.0, -0.16600819345850115, 0.2677310239264642),
        (57, "FC", "conflict", 1.0, 0.010580854821772123, -0.2999326570579409),
        (82, "FC", "dwell", 1.0, -0.059322633026845234, 0.25600603846352776),
        (107, "FC", "emergency", 1.0, 0.1099487492559913, 0.17738690495031983),
        (132, "FC", "dwell", 1.0, -0.20045392678444549, -0.2593626857994462),
        (157, "FC", "dwell", 1.0, -0.06101288617767542, 0.16288894224602146),
        (182, "FC", "dwell", 1.0, -0.10914112971136153, 0.14114774138973996),
    ],
}


@pytest.mark.parametrize("policy", ["paper", "smooth"])
def test_forward_defaults_are_the_old_behaviour(policy: str) -> None:
    """Forward (gear +1, not at a cusp) gives the recorded decisions of the code before gears,
    and the new fields at these values change nothing (even a small rear range)."""
    rng = np.random.default_rng(4)
    got = []
    a, b = Supervisor(SupervisorConfig(policy=policy)), Supervisor(SupervisorConfig(policy=policy))
    for k in range(200):
        kw = dict(
            t=0.1 * k,
            conflict=bool(rng.random() < 0.2),
            nearest_range=float(rng.uniform(0.1, 3.0)),
            marks_in_reach=bool(rng.random() < 0.8),
            cross_track_error=float(rng.uniform(-2, 2)),
        )
        nn, fc = Command(*rng.uniform(-0.5, 0.5, 2)), Command(*rng.uniform(-0.5, 0.5, 2))
        ra = a.step(Situation(**kw), nn, fc, 0.1)  # type: ignore[arg-type]
        rb = b.step(
            Situation(**kw, gear=1, at_cusp=False, rear_range=0.05),  # type: ignore[arg-type]
            nn,
            fc,
            0.1,
        )
        assert ra == rb
        if k % 25 == 7:
            cmd, d = ra
            got.append((k, d.mode, d.reason, d.blend, cmd.steer, cmd.accel))
    for g, r in zip(got, RECORDED_SUP[policy], strict=True):
        assert g[:4] == r[:4] and g[4:] == pytest.approx(r[4:], rel=1e-12, abs=1e-15)


def test_situation_and_config_validate_the_new_fields() -> None:
    with pytest.raises(ControlError, match="gear"):
        sit(0.0, gear=0)
    with pytest.raises(ControlError, match="rear_range"):
        sit(0.0, rear_range=-1.0)
    with pytest.raises(ControlError, match="reverse_resume_range"):
        SupervisorConfig(reverse_stop_range=0.5, reverse_resume_range=0.4)
    with pytest.raises(ControlError, match="wait_decel"):
        SupervisorConfig(wait_decel=0.0)
