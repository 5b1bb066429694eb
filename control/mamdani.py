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

import bisect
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
        unused = sorted(set(self.outputs) - {v for r in self.rules for v in r.consequent})
        if unused:
            raise ControlError(
                f"output variables {unused} appear in no rule's consequent, so they could never "
                "be computed; add rules for them or drop them"
            )
        # consequent masks per output: (n_rules, n_terms), 1 where the rule sets that term
        self._conseq: dict[str, FloatArray] = {}
        for out_name, out_var in self.outputs.items():
            mask = np.zeros((len(self.rules), len(out_var.terms)))
            for k, rule in enumerate(self.rules):
                if out_name in rule.consequent:
                    mask[k, out_var.term_names.index(rule.consequent[out_name])] = 1.0
            self._conseq[out_name] = mask
        self._compile()

    def _compile(self) -> None:
        """Flatten the antecedents into a program over unique sub-expressions."""
        leaf_row: dict[tuple[str, str], int] = {}
        for name, var in self.inputs.items():
            for term in var.terms:
                leaf_row[(name, term)] = len(leaf_row)
        slots: dict[Expr, int] = {}
        program: list[tuple[str, tuple[int, ...]]] = []

        def visit(expr: Expr) -> int:
            if expr in slots:
                return slots[expr]
            op: tuple[str, tuple[int, ...]]
            if isinstance(expr, Is):
                op = ("leaf", (leaf_row[(expr.variable, expr.term)],))
            elif isinstance(expr, Not):
                op = ("not", (visit(expr.operand),))
            else:
                kind = "and" if isinstance(expr, And) else "or"
                op = (kind, tuple(visit(o) for o in expr.operands))
            program.append(op)
            slots[expr] = len(program) - 1
            return slots[expr]

        self._rule_slots = [visit(rule.antecedent) for rule in self.rules]
        self._program = program
        # plain-float tables for the one-input fast path of evaluate_one
        self._scalar_inputs = [
            (name, var.universe.tolist(), var.mf.tolist()) for name, var in self.inputs.items()
        ]
        self._scalar_conseq = {
            name: [(int(k), int(j)) for k, j in zip(*np.nonzero(mask), strict=True)]
            for name, mask in self._conseq.items()
        }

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
        # fuzzify every input term: rows (n_input_terms, B), linear interpolation as np.interp
        rows = []
        for name, var in self.inputs.items():
            u = var.universe
            x = np.minimum(np.maximum(np.where(valid, flat[name], u[0]), u[0]), u[-1])
            i = np.minimum(np.searchsorted(u, x, side="right") - 1, u.size - 2)
            w = (x - u[i]) / (u[i + 1] - u[i])
            rows.append(var.mf[:, i] + w * (var.mf[:, i + 1] - var.mf[:, i]))
        mu = np.concatenate(rows, axis=0)
        values: list[FloatArray] = []
        for kind, args in self._program:
            if kind == "leaf":
                values.append(mu[args[0]])
            elif kind == "not":
                values.append(1.0 - values[args[0]])
            else:
                acc = values[args[0]]
                for slot in args[1:]:
                    other = values[slot]
                    acc = np.minimum(acc, other) if kind == "and" else np.maximum(acc, other)
                values.append(acc)
        strengths = np.stack([values[k] for k in self._rule_slots], axis=0)  # (R, B)
        strengths = np.where(valid[None, :], strengths, 0.0)
        outputs: dict[str, FloatArray] = {}
        fired = valid.copy()
        for name, var in self.outputs.items():
            cuts = np.max(strengths[:, :, None] * self._conseq[name][:, None, :], axis=0)  # (B, T)
            ok = cuts.max(axis=1) > self.firing_threshold
            value = np.full(cuts.shape[0], np.nan)
            if ok.all():
                value = _defuzzify(var.universe, var.mf, cuts, self.defuzzification)
            elif ok.any():
                value[ok] = _defuzzify(var.universe, var.mf, cuts[ok], self.defuzzification)
            outputs[name] = value.reshape(shape)
            fired &= ok
        strengths = strengths.T
        return MamdaniResult(
            outputs=outputs,
            fired=fired.reshape(shape),
            strengths=strengths.reshape(*shape, len(self.rules)),
        )

    def evaluate_one(self, **inputs: float) -> tuple[dict[str, float], bool]:
        """Evaluate one crisp input set: (outputs as floats, fired).

        Same arithmetic as :meth:`evaluate`, with fuzzification and rules on plain floats
        (several times faster for a single input).
        """
        if set(inputs) != set(self.inputs):
            return self._one_via_batch(inputs)
        mu: list[float] = []
        for name, u, mf in self._scalar_inputs:
            x = float(inputs[name])
            if not math.isfinite(x):
                return self._one_via_batch(inputs)
            x = min(max(x, u[0]), u[-1])
            i = min(bisect.bisect_right(u, x) - 1, len(u) - 2)
            w = (x - u[i]) / (u[i + 1] - u[i])
            mu.extend(row[i] + w * (row[i + 1] - row[i]) for row in mf)
        values: list[float] = []
        for kind, args in self._program:
            if kind == "leaf":
                values.append(mu[args[0]])
            elif kind == "not":
                values.append(1.0 - values[args[0]])
            elif kind == "and":
                values.append(min(values[a] for a in args))
            else:
                values.append(max(values[a] for a in args))
        strengths = [values[k] for k in self._rule_slots]
        outputs: dict[str, float] = {}
        fired = True
        for name, var in self.outputs.items():
            cuts = np.zeros((1, len(var.terms)))
            for k, j in self._scalar_conseq[name]:
                cuts[0, j] = max(cuts[0, j], strengths[k])
            if cuts.max() > self.firing_threshold:
                outputs[name] = float(
                    _defuzzify(var.universe, var.mf, cuts, self.defuzzification)[0]
                )
            else:
                outputs[name] = math.nan
                fired = False
        return outputs, fired

    def _one_via_batch(self, inputs: Mapping[str, ArrayLike]) -> tuple[dict[str, float], bool]:
        res = self.evaluate(inputs)  # validates names; handles non-finite inputs
        return {k: float(v) for k, v in res.outputs.items()}, bool(res.fired)


# --------------------------------------------------------------------------- defuzzification


def _split(
    x0: FloatArray, x1: FloatArray, m0: FloatArray, m1: FloatArray, cuts: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Refine universe intervals at the points where clipped terms cross their cut.

    ``x0``, ``x1``: interval ends, shape S; ``m0``, ``m1``: each term's membership at the ends and
    ``cuts`` its clip level, shape (T, *S) (broadcastable). Returns the points ``p`` (the two ends
    plus, per term, the crossing of its interpolated membership with its cut; sorted, unused
    slots repeat the right end) and the aggregated membership ``y`` there, both (*S, T + 2).
    This is exactly the refinement scikit-fuzzy applies before defuzzifying.
    """
    shape = np.broadcast_shapes(x0.shape, x1.shape, m0.shape[1:], m1.shape[1:], cuts.shape[1:])
    n_terms = m0.shape[0]
    full = (n_terms, *shape)
    x0, x1 = (a if a.shape == shape else np.broadcast_to(a, shape) for a in (x0, x1))
    m0, m1, c = (a if a.shape == full else np.broadcast_to(a, full) for a in (m0, m1, cuts))
    dx = x1 - x0
    cross = (m0 >= c) != (m1 >= c)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(cross, x0 + (c - m0) * dx / (m1 - m0), np.nan)
    inner = np.sort(np.moveaxis(t, 0, -1), axis=-1)  # nan sorts last
    inner = np.where(np.isnan(inner), x1[..., None], inner)
    p = np.concatenate([x0[..., None], inner, x1[..., None]], axis=-1)
    rel = p - x0[..., None]
    slope = (m1 - m0) / dx
    y = np.zeros_like(p)
    for j in range(n_terms):
        term = m0[j][..., None] + rel * slope[j][..., None]
        np.maximum(y, np.minimum(term, c[j][..., None]), out=y)
    return p, y


def _trapezoids(
    p0: FloatArray, p1: FloatArray, y0: FloatArray, y1: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Area and first moment of the linear pieces from (p0, y0) to (p1, y1)."""
    h = p1 - p0
    area = 0.5 * h * (y0 + y1)
    moment = 0.5 * h * p0 * (y0 + y1) + h * h * (y0 + 2.0 * y1) / 6.0
    return area, moment


def _centroid(x: FloatArray, mf: FloatArray, cuts: FloatArray) -> FloatArray:
    """Exact centroid of the refined piecewise-linear aggregate (see :func:`_split`).

    Integrates on the universe grid and refines only the intervals where some term crosses its
    cut (at most two per unimodal term), which keeps large batches cheap.
    """
    grid = np.max(np.minimum(mf[None], cuts[:, :, None]), axis=1)  # (B, N)
    area, moment = _trapezoids(x[:-1], x[1:], grid[:, :-1], grid[:, 1:])  # (B, N-1)
    c = cuts[:, :, None]
    crossing = ((mf[None, :, :-1] >= c) != (mf[None, :, 1:] >= c)).any(axis=1)  # (B, N-1)
    rows, cols = np.nonzero(crossing)
    if rows.size:
        p, y = _split(x[cols], x[cols + 1], mf[:, cols], mf[:, cols + 1], cuts[rows].T)
        a, m = _trapezoids(p[:, :-1], p[:, 1:], y[:, :-1], y[:, 1:])
        area[rows, cols] = a.sum(axis=1)
        moment[rows, cols] = m.sum(axis=1)
    return moment.sum(axis=1) / area.sum(axis=1)


def _defuzzify(x: FloatArray, mf: FloatArray, cuts: FloatArray, method: str) -> FloatArray:
    """Crisp values for each row of ``cuts`` (B, T); every row has some cut > 0."""
    if method == "centroid":
        return _centroid(x, mf, cuts)
    # bisector and mean of maximum: on the fully refined sequence of points
    p, y = _split(x[:-1], x[1:], mf[:, None, :-1], mf[:, None, 1:], cuts.T[:, :, None])
    b = p.shape[0]
    p = p.reshape(b, -1)
    y = y.reshape(b, -1)
    if method == "mom":
        # mean of the distinct points (grid and crossings) where the aggregated set is maximal
        distinct = np.ones_like(p, dtype=bool)
        distinct[:, 1:] = np.diff(p, axis=1) > 0
        top = distinct & (y >= y.max(axis=1, keepdims=True))
        return (top * p).sum(axis=1) / top.sum(axis=1)
    # bisector: first sub-segment where the cumulative area reaches half, solved exactly there
    area, _ = _trapezoids(p[:, :-1], p[:, 1:], y[:, :-1], y[:, 1:])
    h = np.diff(p, axis=1)
    ya, yb, pa = y[:, :-1], y[:, 1:], p[:, :-1]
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
