"""A small vectorised Mamdani fuzzy inference engine.

Linguistic variables live on a discretised universe (a strictly increasing 1-D grid); each term is a
triangular, trapezoidal or Gaussian set sampled on that grid. Rules combine ``Is(variable, term)``
with ``And`` (min), ``Or`` (max) and ``Not`` (1 - mu). Inference is Mamdani: min implication
(each consequent set is clipped at the rule's firing strength), max aggregation, then
defuzzification (centroid, bisector or mean of maximum).

Discretisation, chosen to be exact and reproducible (and equal to scikit-fuzzy's ``control``):

- a crisp input is clipped to its universe and fuzzified by linear interpolation of the sampled
  membership function;
- the aggregated output set is the piecewise-linear function through the universe grid plus the
  points where each clipped term's interpolated membership crosses its clip level; the centroid
  and bisector are computed exactly for that piecewise-linear function, the mean of maximum is
  the mean of those points where it is maximal.

When no rule fires for an output (every rule that names it has firing strength
``<= firing_threshold``) the output is ``nan`` and ``fired`` is False: the caller must choose an
explicit fallback.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal, TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

from control.errors import ControlError

FloatArray: TypeAlias = NDArray[np.float64]
Defuzzification = Literal["centroid", "bisector", "mom"]
DEFUZZIFICATIONS: tuple[str, ...] = ("centroid", "bisector", "mom")


# --------------------------------------------------------------------------- membership sets


def _check_finite(kind: str, **values: float) -> None:
    for name, value in values.items():
        if not (isinstance(value, int | float) and math.isfinite(value)):
            raise ControlError(f"{kind}.{name} must be a finite number, got {value!r}")


@dataclass(frozen=True)
class Triangular:
    """Triangle with feet ``a``, ``c`` and peak ``b`` (``a <= b <= c``, ``a < c``).

    ``a == b`` or ``b == c`` gives a shoulder (a right triangle), as in ``skfuzzy.trimf``.
    """

    a: float
    b: float
    c: float

    def __post_init__(self) -> None:
        _check_finite("Triangular", a=self.a, b=self.b, c=self.c)
        if not (self.a <= self.b <= self.c and self.a < self.c):
            raise ControlError(
                f"Triangular needs a <= b <= c with a < c, got ({self.a}, {self.b}, {self.c}); "
                "order the corners from left to right"
            )

    def sample(self, x: FloatArray) -> FloatArray:
        """Membership at the points ``x``."""
        a, b, c = self.a, self.b, self.c
        y = np.zeros_like(x, dtype=np.float64)
        if a != b:
            m = (a < x) & (x < b)
            y[m] = (x[m] - a) / (b - a)
        if b != c:
            m = (b < x) & (x < c)
            y[m] = (c - x[m]) / (c - b)
        y[x == b] = 1.0
        return y


@dataclass(frozen=True)
class Trapezoidal:
    """Trapezoid with feet ``a``, ``d`` and plateau ``[b, c]`` (``a <= b <= c <= d``, ``a < d``)."""

    a: float
    b: float
    c: float
    d: float

    def __post_init__(self) -> None:
        _check_finite("Trapezoidal", a=self.a, b=self.b, c=self.c, d=self.d)
        if not (self.a <= self.b <= self.c <= self.d and self.a < self.d):
            raise ControlError(
                "Trapezoidal needs a <= b <= c <= d with a < d, got "
                f"({self.a}, {self.b}, {self.c}, {self.d}); order the corners from left to right"
            )

    def sample(self, x: FloatArray) -> FloatArray:
        """Membership at the points ``x``."""
        a, b, c, d = self.a, self.b, self.c, self.d
        y = np.ones_like(x, dtype=np.float64)
        left = x <= b
        y[left] = Triangular(a, b, b).sample(x[left]) if a < b else (x[left] == b).astype(float)
        right = x >= c
        y[right] = Triangular(c, c, d).sample(x[right]) if c < d else (x[right] == c).astype(float)
        y[(x < a) | (x > d)] = 0.0
        return y


@dataclass(frozen=True)
class Gaussian:
    """Gaussian bell ``exp(-(x - mean)^2 / (2 sigma^2))`` (``sigma > 0``)."""

    mean: float
    sigma: float

    def __post_init__(self) -> None:
        _check_finite("Gaussian", mean=self.mean, sigma=self.sigma)
        if self.sigma <= 0:
            raise ControlError(f"Gaussian.sigma must be > 0, got {self.sigma!r}")

    def sample(self, x: FloatArray) -> FloatArray:
        """Membership at the points ``x``."""
        return np.exp(-((x - self.mean) ** 2) / (2.0 * self.sigma**2))


MembershipSet: TypeAlias = Triangular | Trapezoidal | Gaussian


@dataclass(frozen=True, eq=False)
class LinguisticVariable:
    """A named variable with a discretised universe and its terms (name -> membership set).

    ``universe`` must be strictly increasing with at least 2 points; every term must reach a
    positive membership somewhere on it. ``mf`` holds the sampled terms, shape (n_terms, n_points).
    """

    name: str
    universe: FloatArray
    terms: Mapping[str, MembershipSet]
    mf: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ControlError(f"LinguisticVariable.name must be a non-empty string: {self.name!r}")
        u = np.array(self.universe, dtype=np.float64).ravel()
        if u.size < 2 or not np.all(np.isfinite(u)):
            raise ControlError(
                f"variable {self.name!r}: universe must hold at least 2 finite points, got "
                f"{u.size}; use LinguisticVariable.linspace(name, low, high, n, terms)"
            )
        if not np.all(np.diff(u) > 0):
            raise ControlError(
                f"variable {self.name!r}: universe must be strictly increasing (sorted, no "
                "repeated points); sort it or build it with np.linspace(low, high, n)"
            )
        if not self.terms:
            raise ControlError(f"variable {self.name!r} has no terms; give at least one")
        u.setflags(write=False)
        rows = []
        for term, mset in self.terms.items():
            if not isinstance(term, str) or not term:
                raise ControlError(f"variable {self.name!r}: term names must be strings: {term!r}")
            if not isinstance(mset, Triangular | Trapezoidal | Gaussian):
                raise ControlError(
                    f"variable {self.name!r}, term {term!r}: expected Triangular, Trapezoidal or "
                    f"Gaussian, got {type(mset).__name__}"
                )
            row = mset.sample(u)
            if not np.max(row) > 0:
                raise ControlError(
                    f"variable {self.name!r}, term {term!r}: {mset} is zero on the whole universe "
                    f"[{u[0]}, {u[-1]}]; move the set inside the universe"
                )
            rows.append(row)
        mf = np.vstack(rows)
        mf.setflags(write=False)
        object.__setattr__(self, "universe", u)
        object.__setattr__(self, "terms", dict(self.terms))
        object.__setattr__(self, "mf", mf)

    @classmethod
    def linspace(
        cls, name: str, low: float, high: float, n: int, terms: Mapping[str, MembershipSet]
    ) -> LinguisticVariable:
        """Variable on ``n`` evenly spaced points from ``low`` to ``high`` (inclusive)."""
        if not (math.isfinite(low) and math.isfinite(high) and low < high):
            raise ControlError(
                f"variable {name!r}: need finite low < high for the universe, got "
                f"low={low!r}, high={high!r}"
            )
        if not isinstance(n, int) or n < 2:
            raise ControlError(f"variable {name!r}: universe needs n >= 2 points, got {n!r}")
        return cls(name, np.linspace(low, high, n), terms)

    @property
    def term_names(self) -> tuple[str, ...]:
        """Term names in definition order (the row order of ``mf``)."""
        return tuple(self.terms)

    @property
    def bounds(self) -> tuple[float, float]:
        """(lowest, highest) universe value."""
        return float(self.universe[0]), float(self.universe[-1])

    def membership(self, term: str, x: ArrayLike) -> FloatArray:
        """Membership of crisp values ``x`` (clipped to the universe) in ``term``."""
        if term not in self.terms:
            raise ControlError(
                f"variable {self.name!r} has no term {term!r}; known: {sorted(self.terms)}"
            )
        i = self.term_names.index(term)
        xc = np.clip(np.asarray(x, dtype=np.float64), self.universe[0], self.universe[-1])
        return np.interp(xc, self.universe, self.mf[i])


# --------------------------------------------------------------------------- rules


class _Expr:
    """Base of antecedent expressions; supports ``&``, ``|`` and ``~``."""

    def __and__(self, other: Expr) -> And:
        return And(self, other)  # type: ignore[arg-type]

    def __or__(self, other: Expr) -> Or:
        return Or(self, other)  # type: ignore[arg-type]

    def __invert__(self) -> Not:
        return Not(self)  # type: ignore[arg-type]


@dataclass(frozen=True)
class Is(_Expr):
    """``variable IS term``: the membership of the variable's input in the term."""

    variable: str
    term: str

    def __str__(self) -> str:
        return f"{self.variable} is {self.term}"


@dataclass(frozen=True)
class Not(_Expr):
    """Complement ``1 - mu``."""

    operand: Expr

    def __str__(self) -> str:
        return f"not ({self.operand})"


@dataclass(frozen=True, init=False)
class And(_Expr):
    """Conjunction (minimum) of two or more operands."""

    operands: tuple[Expr, ...]

    def __init__(self, *operands: Expr) -> None:
        if len(operands) < 2:
            raise ControlError(f"And needs at least 2 operands, got {len(operands)}")
        object.__setattr__(self, "operands", tuple(operands))

    def __str__(self) -> str:
        return " and ".join(f"({o})" for o in self.operands)


@dataclass(frozen=True, init=False)
class Or(_Expr):
    """Disjunction (maximum) of two or more operands."""

    operands: tuple[Expr, ...]

    def __init__(self, *operands: Expr) -> None:
        if len(operands) < 2:
            raise ControlError(f"Or needs at least 2 operands, got {len(operands)}")
        object.__setattr__(self, "operands", tuple(operands))

    def __str__(self) -> str:
        return " or ".join(f"({o})" for o in self.operands)


Expr: TypeAlias = Is | Not | And | Or


@dataclass(frozen=True)
class Rule:
    """``IF antecedent THEN output_1 IS term_1 AND ...``; ``consequent`` maps output -> term."""

    antecedent: Expr
    consequent: Mapping[str, str]

    def __post_init__(self) -> None:
        if not isinstance(self.antecedent, Is | Not | And | Or):
            raise ControlError(
                f"Rule.antecedent must be built from Is/Not/And/Or, got {self.antecedent!r}"
            )
        if not isinstance(self.consequent, Mapping) or not self.consequent:
            raise ControlError(
                "Rule.consequent must be a non-empty mapping output -> term, got "
                f"{self.consequent!r}"
            )
        object.__setattr__(self, "consequent", dict(self.consequent))

    def __str__(self) -> str:
        then = " and ".join(f"{v} is {t}" for v, t in self.consequent.items())
        return f"if {self.antecedent} then {then}"


def _leaves(expr: Expr) -> list[Is]:
    if isinstance(expr, Is):
        return [expr]
    if isinstance(expr, Not):
        return _leaves(expr.operand)
    if isinstance(expr, And | Or):
        return [leaf for o in expr.operands for leaf in _leaves(o)]
    raise ControlError(f"unknown antecedent node {expr!r}; use Is, Not, And or Or")


# --------------------------------------------------------------------------- engine


@dataclass(frozen=True, eq=False)
class MamdaniResult:
    """Result of a batch evaluation.

    ``outputs[name]`` has the broadcast input shape (``nan`` where no rule fired for it);
    ``fired`` is True where every output had at least one firing rule; ``strengths`` is the
    firing strength of each rule, shape (*input shape, n_rules).
    """

    outputs: dict[str, FloatArray]
    fired: NDArray[np.bool_]
    strengths: FloatArray


class MamdaniEngine:
    """Mamdani inference over a fixed rule base (min implication, max aggregation).

    Example::

        front = LinguisticVariable.linspace("front", 0, 8, 81, {"near": Trapezoidal(0, 0, 1, 3),
                                                                "far": Trapezoidal(1, 3, 8, 8)})
        steer = LinguisticVariable.linspace("steer", -0.6, 0.6, 121, {...})
        engine = MamdaniEngine([front], [steer], [Rule(Is("front", "near"), {"steer": "left"})])
        engine.evaluate({"front": [0.5, 2.0]}).outputs["steer"]
    """

    def __init__(
        self,
        inputs: Sequence[LinguisticVariable],
        outputs: Sequence[LinguisticVariable],
        rules: Sequence[Rule],
        defuzzification: Defuzzification = "centroid",
        firing_threshold: float = 0.0,
    ) -> None:
        if not inputs or not outputs:
            raise ControlError("MamdaniEngine needs at least one input and one output variable")
        names = [v.name for v in (*inputs, *outputs)]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise ControlError(f"variable names must be unique across inputs/outputs: {dupes}")
        if defuzzification not in DEFUZZIFICATIONS:
            raise ControlError(
                f"defuzzification must be one of {DEFUZZIFICATIONS}, got {defuzzification!r}"
            )
        if not (math.isfinite(firing_threshold) and 0.0 <= firing_threshold < 1.0):
            raise ControlError(f"firing_threshold must be in [0, 1), got {firing_threshold!r}")
        if not rules:
            raise ControlError("MamdaniEngine needs at least one rule")
        self.inputs: dict[str, LinguisticVariable] = {v.name: v for v in inputs}
        self.outputs: dict[str, LinguisticVariable] = {v.name: v for v in outputs}
        self.rules: tuple[Rule, ...] = tuple(rules)
        self.defuzzification: str = defuzzification
        self.firing_threshold = float(firing_threshold)
        for k, rule in enumerate(self.rules):
            if not isinstance(rule, Rule):
                raise ControlError(f"rule {k} is not a Rule: {rule!r}")
            for leaf in _leaves(rule.antecedent):
                self._check_term(k, leaf.variable, leaf.term, self.inputs, "input")
            for var, term in rule.consequent.items():
                self._check_term(k, var, term, self.outputs, "output")
        # consequent index table per output: (rule index, term row) pairs
        self._conseq: dict[str, list[tuple[int, int]]] = {name: [] for name in self.outputs}
        for k, rule in enumerate(self.rules):
            for var, term in rule.consequent.items():
                self._conseq[var].append((k, self.outputs[var].term_names.index(term)))

    @staticmethod
    def _check_term(
        k: int, var: str, term: str, table: Mapping[str, LinguisticVariable], kind: str
    ) -> None:
        if var not in table:
            raise ControlError(
                f"rule {k}: unknown {kind} variable {var!r}; known {kind}s: {sorted(table)}"
            )
        if term not in table[var].terms:
            raise ControlError(
                f"rule {k}: variable {var!r} has no term {term!r}; "
                f"known: {sorted(table[var].terms)}"
            )

    # ---- inference

    def evaluate(self, inputs: Mapping[str, ArrayLike]) -> MamdaniResult:
        """Evaluate a batch: each input is a scalar or an array (all broadcast together).

        Inputs are clipped to their universes; a non-finite input gives ``nan`` outputs and
        ``fired=False`` at that position.
        """
        missing = sorted(set(self.inputs) - set(inputs))
        unknown = sorted(set(inputs) - set(self.inputs))
        if missing or unknown:
            raise ControlError(
                f"MamdaniEngine.evaluate: missing inputs {missing}, unknown inputs {unknown}; "
                f"expected exactly {sorted(self.inputs)}"
            )
        arrays = np.broadcast_arrays(
            *(np.asarray(inputs[n], dtype=np.float64) for n in self.inputs)
        )
        shape = arrays[0].shape
        flat = {n: a.ravel() for n, a in zip(self.inputs, arrays, strict=True)}
        valid = np.ones(arrays[0].size, dtype=bool)
        for a in flat.values():
            valid &= np.isfinite(a)
        # fuzzify: memberships[var][term] -> (B,)
        mu: dict[str, dict[str, FloatArray]] = {}
        for name, var in self.inputs.items():
            x = np.clip(np.where(valid, flat[name], var.universe[0]), *var.bounds)
            mu[name] = {t: np.interp(x, var.universe, var.mf[i]) for i, t in enumerate(var.terms)}
        strengths = np.stack([self._strength(r.antecedent, mu) for r in self.rules], axis=-1)
        strengths = np.where(valid[:, None], strengths, 0.0)
        outputs: dict[str, FloatArray] = {}
        fired = valid.copy()
        for name, var in self.outputs.items():
            cuts = np.zeros((strengths.shape[0], len(var.terms)))
            for k, row in self._conseq[name]:
                np.maximum(cuts[:, row], strengths[:, k], out=cuts[:, row])
            ok = cuts.max(axis=1, initial=0.0) > self.firing_threshold
            value = np.full(strengths.shape[0], np.nan)
            if np.any(ok):
                value[ok] = _defuzzify(var.universe, var.mf, cuts[ok], self.defuzzification)
            outputs[name] = value.reshape(shape)
            fired &= ok
        return MamdaniResult(
            outputs=outputs,
            fired=fired.reshape(shape),
            strengths=strengths.reshape(*shape, len(self.rules)),
        )

    def evaluate_one(self, **inputs: float) -> tuple[dict[str, float], bool]:
        """Evaluate one crisp input set: (outputs as floats, fired)."""
        res = self.evaluate(inputs)
        return {k: float(v) for k, v in res.outputs.items()}, bool(res.fired)

    def _strength(self, expr: Expr, mu: dict[str, dict[str, FloatArray]]) -> FloatArray:
        if isinstance(expr, Is):
            return mu[expr.variable][expr.term]
        if isinstance(expr, Not):
            return 1.0 - self._strength(expr.operand, mu)
        parts = [self._strength(o, mu) for o in expr.operands]
        if isinstance(expr, And):
            return np.minimum.reduce(parts)
        return np.maximum.reduce(parts)


# --------------------------------------------------------------------------- defuzzification


def _refined(x: FloatArray, mf: FloatArray, cuts: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Points and aggregated membership of the clipped, max-aggregated output set.

    Per universe interval the points are its two ends plus, for each term, the point where the
    term's interpolated membership crosses its cut (sorted; unused slots repeat the right end).
    Returns ``p`` and ``y``, both shape (B, n_intervals, n_terms + 2).
    """
    x0, x1 = x[:-1], x[1:]  # (N-1,)
    m0, m1 = mf[:, :-1], mf[:, 1:]  # (T, N-1)
    dx = x1 - x0
    c = cuts[:, :, None]  # (B, T, 1)
    ge0 = m0[None] >= c
    ge1 = m1[None] >= c
    cross = ge0 != ge1
    with np.errstate(divide="ignore", invalid="ignore"):
        t = x0 + (c - m0[None]) * dx / (m1 - m0)[None]
    t = np.where(cross, t, np.nan)  # (B, T, N-1)
    inner = np.sort(np.moveaxis(t, 1, 2), axis=-1)  # (B, N-1, T), nan last
    inner = np.where(np.isnan(inner), x1[None, :, None], inner)
    b = cuts.shape[0]
    p = np.concatenate(
        [
            np.broadcast_to(x0[None, :, None], (b, x0.size, 1)),
            inner,
            np.broadcast_to(x1[None, :, None], (b, x0.size, 1)),
        ],
        axis=-1,
    )  # (B, N-1, T+2)
    slope = (m1 - m0) / dx  # (T, N-1)
    rel = p - x0[None, :, None]
    y = np.zeros_like(p)
    for j in range(mf.shape[0]):
        term = m0[j][None, :, None] + rel * slope[j][None, :, None]
        np.maximum(y, np.minimum(term, cuts[:, j][:, None, None]), out=y)
    return p, y


def _defuzzify(x: FloatArray, mf: FloatArray, cuts: FloatArray, method: str) -> FloatArray:
    """Crisp values for each row of ``cuts`` (B, T); every row has some cut > 0."""
    p, y = _refined(x, mf, cuts)
    b = p.shape[0]
    p = p.reshape(b, -1)
    y = y.reshape(b, -1)
    if method == "mom":
        # mean of the distinct points (grid and crossings) where the aggregated set is maximal
        distinct = np.ones_like(p, dtype=bool)
        distinct[:, 1:] = np.diff(p, axis=1) > 0
        top = distinct & (y >= y.max(axis=1, keepdims=True))
        return (top * p).sum(axis=1) / top.sum(axis=1)
    h = np.diff(p, axis=1)
    ya, yb = y[:, :-1], y[:, 1:]
    pa = p[:, :-1]
    area = 0.5 * h * (ya + yb)
    if method == "centroid":
        moment = 0.5 * h * pa * (ya + yb) + h * h * (ya + 2.0 * yb) / 6.0
        return moment.sum(axis=1) / area.sum(axis=1)
    # bisector: first sub-segment where the cumulative area reaches half, solved exactly there
    cum = np.cumsum(area, axis=1)
    half = 0.5 * cum[:, -1]
    k = np.argmax(cum >= half[:, None], axis=1)
    rows = np.arange(b)
    before = np.where(k > 0, cum[rows, np.maximum(k - 1, 0)], 0.0)
    need = half - before
    y1, y2, hh, x1 = ya[rows, k], yb[rows, k], h[rows, k], pa[rows, k]
    m = (y2 - y1) / np.where(hh > 0, hh, 1.0)
    # solve y1*s + m*s^2/2 = need for s in [0, hh]
    with np.errstate(divide="ignore", invalid="ignore"):
        s_quad = (-y1 + np.sqrt(np.maximum(y1 * y1 + 2.0 * m * need, 0.0))) / m
        s_lin = need / y1
    s = np.where(np.abs(m) > 1e-12, s_quad, s_lin)
    return x1 + np.clip(np.nan_to_num(s), 0.0, hh)
