"""Mamdani engine: golden cases, scikit-fuzzy agreement, validation, output-range property."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from control import ControlError
from control.mamdani import (
    And,
    Defuzzification,
    Gaussian,
    Is,
    LinguisticVariable,
    MamdaniEngine,
    MembershipSet,
    Not,
    Or,
    Rule,
    Trapezoidal,
    Triangular,
)

UA = np.linspace(0.0, 10.0, 41)
UB = np.linspace(-1.0, 1.0, 33)
UO = np.linspace(-2.0, 3.0, 57)

SETS_A: dict[str, MembershipSet] = {
    "lo": Trapezoidal(0, 0, 2, 5),
    "mid": Triangular(2.3, 5.1, 7.7),
    "hi": Gaussian(9, 1.3),
}
SETS_B: dict[str, MembershipSet] = {
    "neg": Triangular(-1, -1, 0.1),
    "pos": Trapezoidal(-0.2, 0.4, 1, 1),
}
SETS_O: dict[str, MembershipSet] = {
    "s": Triangular(-2, -2, 0),
    "m": Gaussian(0.5, 0.4),
    "l": Trapezoidal(0.7, 1.9, 2.2, 3),
}
RULES = [
    Rule(And(Is("a", "lo"), Not(Is("b", "pos"))), {"o": "s"}),
    Rule(Or(Is("a", "mid"), Is("b", "neg")), {"o": "m"}),
    Rule(And(Is("a", "hi"), Is("b", "pos")), {"o": "l"}),
    Rule(Not(Is("a", "lo")), {"o": "l"}),
]


def make_engine(
    method: Defuzzification = "centroid", rules: list[Rule] | None = None
) -> MamdaniEngine:
    a = LinguisticVariable("a", UA, SETS_A)
    b = LinguisticVariable("b", UB, SETS_B)
    o = LinguisticVariable("o", UO, SETS_O)
    return MamdaniEngine([a, b], [o], RULES if rules is None else rules, defuzzification=method)


def _skfuzzy_system(method: str, gap: bool = False):  # type: ignore[no-untyped-def]
    fuzz = pytest.importorskip("skfuzzy")
    ctrl = pytest.importorskip("skfuzzy.control")
    sa, sb = ctrl.Antecedent(UA, "a"), ctrl.Antecedent(UB, "b")
    so = ctrl.Consequent(UO, "o", defuzzify_method=method)
    sa["lo"] = fuzz.trapmf(UA, [0, 0, 2, 5])
    sa["mid"] = fuzz.trimf(UA, [2.3, 5.1, 7.7])
    sa["hi"] = fuzz.gaussmf(UA, 9, 1.3)
    sb["neg"] = fuzz.trimf(UB, [-1, -1, 0.1])
    sb["pos"] = fuzz.trapmf(UB, [-0.2, 0.4, 1, 1])
    so["s"] = fuzz.trimf(UO, [-2, -2, 0])
    so["m"] = fuzz.gaussmf(UO, 0.5, 0.4)
    so["l"] = fuzz.trapmf(UO, [0.7, 1.9, 2.2, 3])
    if gap:
        rules = [ctrl.Rule(sa["lo"] & sb["neg"], so["s"]), ctrl.Rule(sa["mid"], so["m"])]
    else:
        rules = [
            ctrl.Rule(sa["lo"] & ~sb["pos"], so["s"]),
            ctrl.Rule(sa["mid"] | sb["neg"], so["m"]),
            ctrl.Rule(sa["hi"] & sb["pos"], so["l"]),
            ctrl.Rule(~sa["lo"], so["l"]),
        ]
    return ctrl, ctrl.ControlSystem(rules)


SKFUZZY_WARNINGS = pytest.mark.filterwarnings("ignore::DeprecationWarning:skfuzzy")

GRID_A, GRID_B = np.meshgrid(np.linspace(-1.0, 11.0, 37), np.linspace(-1.2, 1.2, 29))


@SKFUZZY_WARNINGS
@pytest.mark.parametrize("method", ["centroid", "bisector", "mom"])
def test_matches_skfuzzy_on_a_grid(method: Defuzzification) -> None:
    ctrl, system = _skfuzzy_system(method)
    sim = ctrl.ControlSystemSimulation(system)
    sim.input["a"] = GRID_A.ravel()
    sim.input["b"] = GRID_B.ravel()
    sim.compute()
    ours = make_engine(method).evaluate({"a": GRID_A, "b": GRID_B})
    assert ours.fired.all()
    assert ours.outputs["o"].shape == GRID_A.shape
    np.testing.assert_allclose(ours.outputs["o"].ravel(), sim.output["o"], rtol=0, atol=1e-6)


@SKFUZZY_WARNINGS
def test_no_rule_fires_is_reported_not_hidden() -> None:
    """Where no rule fires we give nan and fired=False; skfuzzy silently drops the output."""
    ctrl, system = _skfuzzy_system("centroid", gap=True)
    gap_rules = [
        Rule(And(Is("a", "lo"), Is("b", "neg")), {"o": "s"}),
        Rule(Is("a", "mid"), {"o": "m"}),
    ]
    engine = make_engine(rules=gap_rules)
    a = np.array([1.0, 4.0, 6.0, 9.5, 10.0])
    b = np.array([-0.5, 0.0, 0.9, 0.0, 1.0])
    res = engine.evaluate({"a": a, "b": b})
    # a=9.5, 10: neither "lo" (zero above 5) nor "mid" (zero above 7.7) holds
    np.testing.assert_array_equal(res.fired, [True, True, True, False, False])
    assert np.isnan(res.outputs["o"][~res.fired]).all()
    for ai, bi, fired, value in zip(a, b, res.fired, res.outputs["o"], strict=True):
        sim = ctrl.ControlSystemSimulation(system)  # lenient=True, skfuzzy's default
        sim.input["a"] = ai
        sim.input["b"] = bi
        sim.compute()
        if fired:
            assert sim.output["o"] == pytest.approx(value, abs=1e-6)
        else:
            assert "o" not in sim.output


def test_golden_right_triangle_centroid_and_clip() -> None:
    """Hand-computed: full triangle (0, 0, 1) has centroid 1/3; clipped at 1/2 it is 7/18."""
    x = LinguisticVariable.linspace("x", 0.0, 1.0, 11, {"on": Trapezoidal(0, 0, 1, 1)})
    y = LinguisticVariable.linspace("y", 0.0, 1.0, 7, {"t": Triangular(0, 0, 1)})
    engine = MamdaniEngine([x], [y], [Rule(Is("x", "on"), {"y": "t"})])
    out, fired = engine.evaluate_one(x=0.3)
    assert fired
    assert out["y"] == pytest.approx(1.0 / 3.0, abs=1e-12)
    # clipped at h = 1/2: rectangle [0, 1/2] x 1/2 and triangle [1/2, 1] of height 1/2
    # moment = 1/16 + (1/8)(2/3) = 1/16 + 1/12 = 7/48, area = 1/4 + 1/8 = 3/8 -> 7/18
    half = MamdaniEngine(
        [LinguisticVariable.linspace("x", 0.0, 1.0, 3, {"on": Triangular(0, 1, 1)})],
        [y],
        [Rule(Is("x", "on"), {"y": "t"})],
    )
    out, fired = half.evaluate_one(x=0.5)
    assert fired
    assert out["y"] == pytest.approx(7.0 / 18.0, abs=1e-12)


def test_mean_of_maximum_and_bisector_by_hand() -> None:
    x = LinguisticVariable.linspace("x", 0.0, 1.0, 3, {"on": Triangular(0, 1, 1)})
    y = LinguisticVariable.linspace("y", 0.0, 4.0, 5, {"t": Trapezoidal(0, 1, 3, 4)})
    rule = [Rule(Is("x", "on"), {"y": "t"})]
    mom = MamdaniEngine([x], [y], rule, defuzzification="mom")
    bis = MamdaniEngine([x], [y], rule, defuzzification="bisector")
    # symmetric trapezoid: both give its centre
    assert mom.evaluate_one(x=1.0)[0]["y"] == pytest.approx(2.0)
    assert bis.evaluate_one(x=0.5)[0]["y"] == pytest.approx(2.0)
    # left shoulder (0, 0, 4) clipped at 1/2: maximal on [0, 2] -> mean of max 1
    y2 = LinguisticVariable.linspace("y", 0.0, 4.0, 5, {"t": Triangular(0, 0, 4)})
    mom2 = MamdaniEngine([x], [y2], rule, defuzzification="mom")
    assert mom2.evaluate_one(x=0.5)[0]["y"] == pytest.approx(1.0)


def test_batch_equals_single_evaluations_and_operators() -> None:
    engine = make_engine()
    rng = np.random.default_rng(3)
    a = rng.uniform(-1, 11, 20)
    b = rng.uniform(-1.2, 1.2, 20)
    batch = engine.evaluate({"a": a, "b": b}).outputs["o"]
    singles = [
        engine.evaluate_one(a=float(ai), b=float(bi))[0]["o"] for ai, bi in zip(a, b, strict=True)
    ]
    np.testing.assert_allclose(batch, singles, rtol=0, atol=1e-12)
    ops = [
        Rule(Is("a", "lo") & ~Is("b", "pos"), {"o": "s"}),
        Rule(Is("a", "mid") | Is("b", "neg"), {"o": "m"}),
        Rule(Is("a", "hi") & Is("b", "pos"), {"o": "l"}),
        Rule(~Is("a", "lo"), {"o": "l"}),
    ]
    np.testing.assert_array_equal(
        make_engine(rules=ops).evaluate({"a": a, "b": b}).outputs["o"], batch
    )


def test_inputs_are_clipped_and_nan_does_not_fire() -> None:
    engine = make_engine()
    res = engine.evaluate({"a": [10.0, 50.0, np.nan], "b": [1.0, 7.0, 0.0]})
    assert res.outputs["o"][0] == res.outputs["o"][1]
    np.testing.assert_array_equal(res.fired, [True, True, False])
    assert np.isnan(res.outputs["o"][2])
    assert (res.strengths[2] == 0).all()


def test_firing_threshold_turns_weak_firing_into_no_fire() -> None:
    x = LinguisticVariable.linspace("x", 0.0, 1.0, 11, {"on": Triangular(0, 1, 1)})
    y = LinguisticVariable.linspace("y", 0.0, 1.0, 11, {"t": Triangular(0, 0.5, 1)})
    engine = MamdaniEngine([x], [y], [Rule(Is("x", "on"), {"y": "t"})], firing_threshold=0.25)
    res = engine.evaluate({"x": [0.1, 0.2, 0.3]})
    np.testing.assert_array_equal(res.fired, [False, False, True])


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (
            lambda: LinguisticVariable("v", np.array([0, 2, 1]), {"t": Triangular(0, 1, 2)}),
            "increasing",
        ),
        (
            lambda: LinguisticVariable("v", np.array([0.0]), {"t": Triangular(0, 1, 2)}),
            "at least 2",
        ),
        (lambda: LinguisticVariable("v", np.array([0, 1]), {}), "no terms"),
        (lambda: LinguisticVariable("v", np.array([0, 1]), {"t": Triangular(5, 6, 7)}), "zero on"),
        (lambda: LinguisticVariable.linspace("v", 1.0, 0.0, 5, {}), "low < high"),
        (lambda: Triangular(0, 2, 1), "a <= b <= c"),
        (lambda: Trapezoidal(0, 0, 0, 0), "a < d"),
        (lambda: Gaussian(0, 0), "sigma"),
        (lambda: Triangular(0, float("nan"), 1), "finite"),
        (lambda: And(Is("a", "lo")), "at least 2"),
        (lambda: Rule(Is("a", "lo"), {}), "non-empty"),
        (lambda: make_engine(rules=[Rule(Is("zz", "lo"), {"o": "s"})]), "unknown input"),
        (lambda: make_engine(rules=[Rule(Is("a", "huge"), {"o": "s"})]), "no term 'huge'"),
        (lambda: make_engine(rules=[Rule(Is("a", "lo"), {"a": "lo"})]), "unknown output"),
        (lambda: make_engine(rules=[Rule(Is("a", "lo"), {"o": "xl"})]), "no term 'xl'"),
        (
            lambda: MamdaniEngine(
                [LinguisticVariable("a", UA, SETS_A)],
                [LinguisticVariable("o", UO, SETS_O), LinguisticVariable("p", UO, SETS_O)],
                [Rule(Is("a", "lo"), {"o": "s"})],
            ),
            "appear in no rule",
        ),
        (lambda: make_engine(method="median"), "defuzzification"),  # type: ignore[arg-type]
        (lambda: make_engine().evaluate({"a": 1.0}), "missing inputs"),
        (lambda: make_engine().evaluate({"a": 1.0, "b": 0.0, "c": 2.0}), "unknown inputs"),
        (
            lambda: MamdaniEngine(
                [LinguisticVariable("a", UA, SETS_A)], [LinguisticVariable("a", UO, SETS_O)], RULES
            ),
            "unique",
        ),
    ],
)
def test_validation_errors(build, match: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ControlError, match=match):
        build()


@settings(max_examples=200, deadline=None)
@given(
    a=st.floats(allow_nan=False, allow_infinity=False, min_value=-1e6, max_value=1e6),
    b=st.floats(allow_nan=False, allow_infinity=False, min_value=-1e6, max_value=1e6),
    method=st.sampled_from(["centroid", "bisector", "mom"]),
)
def test_output_stays_inside_output_universe(a: float, b: float, method: Defuzzification) -> None:
    out, fired = make_engine(method).evaluate_one(a=a, b=b)
    assert fired
    assert UO[0] <= out["o"] <= UO[-1]
