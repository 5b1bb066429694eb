"""Supervisors fed a recorded sequence of situations switch exactly where expected."""

from __future__ import annotations

import math

import pytest

from control import Command, ControlError
from control.supervisor import REASONS, Decision, Situation, Supervisor, SupervisorConfig

DT = 0.1  # [s]
NN_CMD = Command(steer=0.1, accel=0.5)
FC_CMD = Command(steer=-0.4, accel=-2.0)


def recorded() -> list[Situation]:
    """56 steps (t = k * 0.1 s). Default: no conflict, nearest 5 m, marks in reach, on the path."""
    near = {3: 1.2, 20: 0.9, 21: 0.9, 42: 0.4}  # [m] a too-close blip, a slow exit, an emergency
    marks_lost = {6, 7, 37, 38}
    conflict = set(range(10, 20)) | {26, 27}
    return [
        Situation(
            t=k * DT,
            conflict=k in conflict,
            nearest_range=near.get(k, 5.0),
            marks_in_reach=k not in marks_lost,
            cross_track_error=0.1,
        )
        for k in range(56)
    ]


def run(config: SupervisorConfig) -> tuple[list[Command], list[Decision]]:
    sup = Supervisor(config)
    out = [sup.step(s, NN_CMD, FC_CMD, DT) for s in recorded()]
    return [c for c, _ in out], [d for _, d in out]


def mode_changes(decisions: list[Decision]) -> list[int]:
    return [k for k in range(1, len(decisions)) if decisions[k].mode != decisions[k - 1].mode]


def test_paper_policy_toggles_on_every_trigger() -> None:
    cmds, decisions = run(SupervisorConfig(policy="paper", too_close_range=1.5))
    # NN -> FC on any trigger; FC -> NN as soon as no conflict and the marks are in reach, so a
    # lasting "too close" (20, 21) alternates FC/NN every step
    expected_fc = {3: "too_close", 6: "marks_lost", 7: "marks_lost", 42: "too_close"}
    expected_fc |= {k: "conflict" for k in (*range(10, 20), 26, 27)}
    expected_fc |= {21: "too_close", 37: "marks_lost", 38: "marks_lost"}
    for k, (cmd, d) in enumerate(zip(cmds, decisions, strict=True)):
        if k in expected_fc:
            assert (d.mode, d.blend, d.reason, cmd) == ("FC", 1.0, expected_fc[k], FC_CMD), k
        else:
            assert (d.mode, d.blend, d.reason, cmd) == ("NN", 0.0, "clear", NN_CMD), k
    assert mode_changes(decisions) == [3, 4, 6, 8, 10, 20, 21, 22, 26, 28, 37, 39, 42, 43]


def test_paper_policy_chatters_while_too_close() -> None:
    sup = Supervisor(SupervisorConfig(policy="paper", too_close_range=1.5))
    modes = [
        sup.step(Situation(k * DT, False, 0.8, True, 0.0), NN_CMD, FC_CMD, DT)[1].mode
        for k in range(6)
    ]
    assert modes == ["FC", "NN", "FC", "NN", "FC", "NN"]


# expected smooth decisions, written out by hand from the config below:
# (first step, last step, mode, reason, blend at the first step, blend change per step)
SMOOTH_EXPECTED = [
    (0, 9, "NN", "clear", 0.0, 0.0),  # the too-close blip (3) and marks lost (6, 7) are ignored
    (10, 10, "blend", "conflict", 0.2, 0.0),  # conflict: switch, blend in over 0.5 s
    (11, 13, "blend", "blend_in", 0.4, 0.2),
    (14, 19, "FC", "conflict", 1.0, 0.0),
    (20, 21, "FC", "too_close", 1.0, 0.0),  # conflict over but 0.9 m <= exit range 1.0 m
    (22, 22, "blend", "clear", 0.8, 0.0),  # exit: FC for 1.2 s >= dwell 1.0 s
    (23, 25, "blend", "blend_out", 0.6, -0.2),
    (26, 26, "NN", "dwell", 0.0, 0.0),  # conflict only 0.4 s after the hand-back: NN dwell
    (27, 27, "blend", "conflict", 0.2, 0.0),  # 0.5 s: dwell over, switch
    (28, 30, "blend", "blend_in", 0.4, 0.2),
    (31, 36, "FC", "dwell", 1.0, 0.0),  # conflict gone, but FC dwell of 1.0 s
    (37, 38, "FC", "marks_lost", 1.0, 0.0),  # dwell over, but the marks are not in reach
    (39, 39, "blend", "clear", 0.8, 0.0),
    (40, 41, "blend", "blend_out", 0.6, -0.2),
    (42, 42, "FC", "emergency", 1.0, 0.0),  # 0.4 m < 0.6 m: FC at once, dwell and blend skipped
    (43, 51, "FC", "dwell", 1.0, 0.0),
    (52, 52, "blend", "clear", 0.8, 0.0),
    (53, 55, "blend", "blend_out", 0.6, -0.2),
]
SMOOTH_CONFIG = SupervisorConfig(
    policy="smooth",
    emergency_range=0.6,
    exit_range=1.0,
    min_dwell_nn=0.5,
    min_dwell_fc=1.0,
    conflict_clear_time=0.0,
    blend_time=0.5,
    max_steer_rate=math.inf,
    max_jerk=math.inf,
)


def test_smooth_policy_ignores_blips_respects_dwell_and_blends() -> None:
    cmds, decisions = run(SMOOTH_CONFIG)
    expected: list[tuple[str, str, float]] = []
    for first, last, mode, reason, blend0, dblend in SMOOTH_EXPECTED:
        expected += [(mode, reason, blend0 + i * dblend) for i in range(last - first + 1)]
    assert len(expected) == len(decisions)
    for k, (cmd, d, (mode, reason, blend)) in enumerate(
        zip(cmds, decisions, expected, strict=True)
    ):
        assert (d.mode, d.reason) == (mode, reason), k
        assert d.blend == pytest.approx(blend, abs=1e-9), k
        # without rate limits the output is the linear blend of the two commands
        assert cmd.steer == pytest.approx((1 - blend) * NN_CMD.steer + blend * FC_CMD.steer), k
        assert cmd.accel == pytest.approx((1 - blend) * NN_CMD.accel + blend * FC_CMD.accel), k
    # far fewer NN/FC hand-overs than the paper's policy on the same record
    _, paper = run(SupervisorConfig(policy="paper"))
    fc_entries = [
        k for k in range(1, 56) if decisions[k].mode != "NN" and decisions[k - 1].mode == "NN"
    ]
    assert fc_entries == [10, 27]  # the emergency at 42 came while still blending out
    assert len(mode_changes(decisions)) < len(mode_changes(paper))


def test_smooth_exit_needs_the_car_back_on_the_path() -> None:
    sup = Supervisor(SMOOTH_CONFIG)
    base = {"nearest_range": 5.0, "marks_in_reach": True}
    sup.step(Situation(t=0.0, conflict=True, cross_track_error=0.0, **base), NN_CMD, FC_CMD, DT)
    for k in range(1, 30):
        _, d = sup.step(
            Situation(t=k * DT, conflict=False, cross_track_error=1.5, **base), NN_CMD, FC_CMD, DT
        )
        if k >= 5:
            assert (d.mode, d.reason) == ("FC", "off_path")
    _, d = sup.step(
        Situation(t=3.0, conflict=False, cross_track_error=0.5, **base), NN_CMD, FC_CMD, DT
    )
    assert (d.mode, d.reason) == ("blend", "clear")


def test_smooth_holds_fc_until_no_conflict_for_the_clear_time() -> None:
    config = SupervisorConfig(
        policy="smooth", min_dwell_fc=0.0, conflict_clear_time=1.0, blend_time=0.0
    )
    sup = Supervisor(config)
    flicker = [True, False, False, True, False] + [False] * 15  # conflict flickers, then ends
    targets = []
    for k, c in enumerate(flicker):
        situation = Situation(k * DT, c, 5.0, True, 0.0)
        _, d = sup.step(situation, NN_CMD, FC_CMD, DT)
        targets.append(d.mode)
    # last conflict at step 3 (0.3 s): FC until 1.0 s later, NN from step 13 (1.3 s) on
    assert targets == ["FC"] * 13 + ["NN"] * 7


def test_rate_limits_bound_the_output_change() -> None:
    config = SupervisorConfig(policy="smooth", max_steer_rate=0.5, max_jerk=4.0, blend_time=0.0)
    sup = Supervisor(config)
    sits = [
        Situation(t=k * DT, conflict=k >= 3, nearest_range=5.0, marks_in_reach=True,
                  cross_track_error=0.0)
        for k in range(20)
    ]  # fmt: skip
    cmds = [sup.step(s, NN_CMD, FC_CMD, DT)[0] for s in sits]
    assert cmds[0] == NN_CMD
    steps_steer = [abs(b.steer - a.steer) for a, b in zip(cmds, cmds[1:], strict=False)]
    steps_accel = [abs(b.accel - a.accel) for a, b in zip(cmds, cmds[1:], strict=False)]
    assert max(steps_steer) <= 0.5 * DT + 1e-12
    assert max(steps_accel) <= 4.0 * DT + 1e-12
    assert max(steps_steer) == pytest.approx(0.05)  # the limit is reached, so it is active
    # and the FC command is reached (steer: 0.5 rad / 0.05 rad per step = 10 steps)
    assert (cmds[-1].steer, cmds[-1].accel) == pytest.approx((FC_CMD.steer, FC_CMD.accel))
    # the paper policy applies the jump at once
    paper = Supervisor(SupervisorConfig(policy="paper"))
    assert [paper.step(s, NN_CMD, FC_CMD, DT)[0] for s in sits[2:4]] == [NN_CMD, FC_CMD]


def test_reset_forgets_history() -> None:
    sup = Supervisor(SMOOTH_CONFIG)
    s = recorded()
    for sit in s[:15]:
        sup.step(sit, NN_CMD, FC_CMD, DT)
    assert sup.target == "FC"
    sup.reset()
    assert sup.target == "NN"
    _, d = sup.step(s[0], NN_CMD, FC_CMD, DT)
    assert (d.mode, d.blend, d.reason) == ("NN", 0.0, "clear")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"policy": "fancy"}, "policy"),
        ({"too_close_range": -1.0}, "too_close_range"),
        ({"min_dwell_fc": -0.1}, "min_dwell_fc"),
        ({"max_jerk": 0.0}, "max_jerk"),
        ({"emergency_range": 1.2, "exit_range": 1.0}, "emergency_range"),
    ],
)
def test_config_validation(kwargs: dict, match: str) -> None:
    with pytest.raises(ControlError, match=match):
        SupervisorConfig(**kwargs)


def test_value_validation() -> None:
    with pytest.raises(ControlError, match="nearest_range"):
        Situation(t=0.0, conflict=False, nearest_range=math.nan, marks_in_reach=True,
                  cross_track_error=0.0)  # fmt: skip
    with pytest.raises(ControlError, match="reason"):
        Decision(mode="NN", blend=0.0, reason="because")
    with pytest.raises(ControlError, match="blend"):
        Decision(mode="blend", blend=1.5, reason="blend_in")
    sit = Situation(t=0.0, conflict=False, nearest_range=math.inf, marks_in_reach=True,
                    cross_track_error=0.0)  # fmt: skip
    with pytest.raises(ControlError, match="dt"):
        Supervisor().step(sit, NN_CMD, FC_CMD, 0.0)
    assert set(REASONS) >= {"conflict", "too_close", "marks_lost", "clear", "dwell", "emergency"}
