"""A vectorized Mamdani fuzzy inference engine.

Min for AND and implication, max for OR and aggregation, centroid
defuzzification. Inputs are fuzzified exactly (analytic membership functions).
Two centroids:

* ``centroid="exact"``: the exact centroid of the continuous aggregate, for
  piecewise-linear (triangular, trapezoidal) output sets, in closed form
  (:mod:`tsfmpc.fuzzy._centroid`): a polygon sum for the usual partitions where each
  set overlaps only its neighbours, breakpoints otherwise.
* ``centroid="sampled"``: each output variable is sampled on a grid of
  `resolution` points; the aggregate is the max of the clipped sampled sets,
  and its centroid is the exact centroid of the piecewise-linear interpolant
  through the grid *plus* the points where each set crosses its cut level.
  That is the algorithm of scikit-fuzzy's ``ControlSystemSimulation``
  (``CrispValueCalculator.find_memberships`` and ``defuzz.centroid``), so both
  agree to round-off at the same grid; the error against the exact centroid is
  O(1/resolution^2) (kinks where two clipped sets intersect fall between grid
  points). Needed for Gaussian output sets.

The default ``"auto"`` takes the exact centroid when every output set is
piecewise linear. One sample (inputs of shape ``(n_inputs,)``) is evaluated on
Python floats, in microseconds; a batch, with numpy.

The engine is immutable and holds no run-time state; counters of clipped inputs
and empty aggregates come back with every evaluation.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from .._typing import BoolArray, FloatArray
from .._validation import (
    as_finite_array,
    check_finite_float,
    check_positive,
    check_positive_int,
)
from ._centroid import (
    Chain,
    breakpoint_centroid,
    chain_centroid,
    chain_centroid_one,
    chain_of,
)

__all__ = [
    "FuzzyOutput",
    "Mamdani",
    "MembershipFunction",
    "Rule",
    "Variable",
    "gaussian",
    "trapezoidal",
    "triangular",
]


def triangular(x: npt.ArrayLike, a: float, b: float, c: float) -> FloatArray:
    """Return the triangular membership ``(a, b, c)`` of `x`.

    Degenerate sides are shoulders: with ``a == b`` the membership is 1 for
    ``a <= x <= b`` and falls to 0 at `c` (likewise ``b == c``).

    Parameters
    ----------
    x : array_like
        Points of the universe.
    a, b, c : float
        Feet and apex, ``a <= b <= c``.

    Returns
    -------
    ndarray
        Memberships in [0, 1], same shape as `x`.

    Raises
    ------
    TypeError, ValueError
        If `x` or a parameter is not finite numbers, or ``a <= b <= c`` fails.
    """
    a, b, c = _ordered((a, b, c), "a, b, c")
    return _trapezoid(as_finite_array(x, "x"), a, b, b, c)


def trapezoidal(x: npt.ArrayLike, a: float, b: float, c: float, d: float) -> FloatArray:
    """Return the trapezoidal membership ``(a, b, c, d)`` of `x`.

    Parameters
    ----------
    x : array_like
        Points of the universe.
    a, b, c, d : float
        Feet ``a, d`` and shoulders ``b, c``, ``a <= b <= c <= d``; ``a == b``
        (or ``c == d``) makes a vertical side (a shoulder set).

    Returns
    -------
    ndarray
        Memberships in [0, 1], same shape as `x`.

    Raises
    ------
    TypeError, ValueError
        If `x` or a parameter is not finite numbers, or ``a <= b <= c <= d``
        fails.
    """
    a, b, c, d = _ordered((a, b, c, d), "a, b, c, d")
    return _trapezoid(as_finite_array(x, "x"), a, b, c, d)


def _trapezoid(x: FloatArray, a: float, b: float, c: float, d: float) -> FloatArray:
    """Return the trapezoid of validated arguments."""
    # np.minimum/maximum propagate NaN (fmin/fmax would hide it); a slope
    # overflows only outside [a, d], where the membership is 0 anyway
    with np.errstate(over="ignore"):
        rise = np.ones_like(x) if b == a else (x - a) / (b - a)
        fall = np.ones_like(x) if d == c else (d - x) / (d - c)
    inside = (x >= a) & (x <= d)
    mu = np.minimum(np.minimum(rise, fall), 1.0)
    return np.where(inside, np.maximum(mu, 0.0), 0.0)


def gaussian(x: npt.ArrayLike, mean: float, sigma: float) -> FloatArray:
    """Return the Gaussian membership ``exp(-(x - mean)^2 / (2 sigma^2))``.

    Parameters
    ----------
    x : array_like
        Points of the universe.
    mean : float
        Centre.
    sigma : float
        Width, positive.

    Returns
    -------
    ndarray
        Memberships in [0, 1], same shape as `x` (0 where it underflows).

    Raises
    ------
    TypeError, ValueError
        If `x` or a parameter is not finite numbers, or `sigma` is not positive.
    """
    centre = check_finite_float(mean, "mean")
    return _gauss(as_finite_array(x, "x"), centre, check_positive(sigma, "sigma"))


def _gauss(x: FloatArray, mean: float, sigma: float) -> FloatArray:
    """Return the Gaussian of validated arguments (0 where it underflows)."""
    with np.errstate(over="ignore", under="ignore"):
        return np.asarray(np.exp(-0.5 * ((x - mean) / sigma) ** 2))


def _triangle(x: FloatArray, a: float, b: float, c: float) -> FloatArray:
    return _trapezoid(x, a, b, b, c)


def _ordered(params: tuple[Any, ...], names: str) -> tuple[float, ...]:
    """Return the parameters as finite floats, refusing a decreasing pair."""
    p = tuple(
        check_finite_float(v, n) for v, n in zip(params, names.split(", "), strict=True)
    )
    if any(p[i] > p[i + 1] for i in range(len(p) - 1)):
        labels = names.split(", ")
        raise ValueError(
            f"{', '.join(f'`{n}`' for n in labels)} must satisfy "
            f"{' <= '.join(labels)}, got {p}"
        )
    return p


_KINDS = {
    "triangular": (_triangle, 3),
    "trapezoidal": (_trapezoid, 4),
    "gaussian": (_gauss, 2),
}


@dataclass(frozen=True)
class MembershipFunction:
    """A named-kind membership function with validated parameters.

    Parameters
    ----------
    kind : str
        'triangular' ``(a, b, c)``, 'trapezoidal' ``(a, b, c, d)`` or
        'gaussian' ``(mean, sigma)``.
    params : tuple of float
        The parameters of that kind.
    """

    kind: str
    params: tuple[float, ...]

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise ValueError(
                f"`kind` must be one of {', '.join(map(repr, _KINDS))}; "
                f"got {self.kind!r}"
            )
        n = _KINDS[self.kind][1]
        if len(self.params) != n:
            raise ValueError(
                f"a {self.kind} membership needs {n} parameters, got {self.params!r}"
            )
        p = tuple(check_finite_float(v, "params") for v in self.params)
        if self.kind == "gaussian":
            if p[1] <= 0:
                raise ValueError(f"a gaussian's sigma must be positive, got {p[1]}")
        elif any(p[i] > p[i + 1] for i in range(n - 1)):
            raise ValueError(
                f"a {self.kind} membership needs a <= b <= c"
                f"{' <= d' if n == 4 else ''}, got {p}"
            )
        elif p[0] == p[-1]:
            raise ValueError(
                f"a {self.kind} membership needs a < {'dc'[n == 3]}, got {p}"
            )
        object.__setattr__(self, "params", p)

    def __call__(self, x: npt.ArrayLike) -> FloatArray:
        """Return the membership of `x` (array, same shape; finite numbers)."""
        kernel = _KINDS[self.kind][0]
        return kernel(as_finite_array(x, "x"), *self.params)  # type: ignore[operator, no-any-return]

    @property
    def trapezoid(self) -> tuple[float, float, float, float] | None:
        """``(a, b, c, d)`` of a piecewise-linear set; None for a Gaussian."""
        p = self.params
        if self.kind == "triangular":
            return (p[0], p[1], p[1], p[2])
        if self.kind == "trapezoidal":
            return (p[0], p[1], p[2], p[3])
        return None

    def _at(self, x: float) -> float:
        """Return the membership of one float (the same function, through math)."""
        p = self.params
        if self.kind == "gaussian":
            return math.exp(-0.5 * ((x - p[0]) / p[1]) ** 2)
        a, b, c, d = (p[0], p[1], p[1], p[2]) if len(p) == 3 else p
        if x < a or x > d:
            return 0.0
        if x < b:
            return (x - a) / (b - a)
        if x <= c:
            return 1.0
        return (d - x) / (d - c)


@dataclass(frozen=True)
class Variable:
    """A linguistic variable: a name, a universe and its terms.

    Parameters
    ----------
    name : str
        Identifier used in rules.
    universe : tuple of float
        ``(low, high)``, ``low < high``.
    terms : mapping of str to MembershipFunction
        The linguistic terms (at least one).
    """

    name: str
    universe: tuple[float, float]
    terms: Mapping[str, MembershipFunction]

    def __post_init__(self) -> None:
        lo, hi = (check_finite_float(v, "universe") for v in self.universe)
        if not math.isfinite(hi - lo):
            raise ValueError(
                f"`universe` of {self.name!r} must have a finite width, got {(lo, hi)}"
            )
        if not lo < hi:
            raise ValueError(
                f"`universe` of {self.name!r} must have low < high, got {(lo, hi)}"
            )
        if not self.terms:
            raise ValueError(f"variable {self.name!r} must have at least one term")
        for label, mf in self.terms.items():
            if not isinstance(mf, MembershipFunction):
                raise TypeError(
                    f"term {label!r} of {self.name!r} must be a MembershipFunction"
                )
        object.__setattr__(self, "universe", (lo, hi))
        object.__setattr__(self, "terms", dict(self.terms))


@dataclass(frozen=True)
class Rule:
    """``IF a is A AND/OR b is B ... THEN out is C``.

    Parameters
    ----------
    antecedent : sequence of (str, str)
        ``(variable, term)`` pairs.
    consequent : tuple of (str, str)
        ``(output variable, term)``.
    connective : str, optional
        'and' (min) or 'or' (max).
    """

    antecedent: tuple[tuple[str, str], ...]
    consequent: tuple[str, str]
    connective: str = "and"

    def __post_init__(self) -> None:
        if self.connective not in ("and", "or"):
            raise ValueError(
                f"`connective` must be 'and' or 'or'; got {self.connective!r}"
            )
        ante = tuple((str(v), str(t)) for v, t in self.antecedent)
        if not ante:
            raise ValueError("a rule needs at least one antecedent")
        object.__setattr__(self, "antecedent", ante)
        object.__setattr__(
            self, "consequent", (str(self.consequent[0]), str(self.consequent[1]))
        )


@dataclass(frozen=True)
class FuzzyOutput:
    """The result of a Mamdani evaluation.

    Attributes
    ----------
    value : ndarray, shape (..., n_outputs)
        Crisp outputs.
    activations : ndarray, shape (..., n_rules) or None
        Firing strength of each rule (when requested).
    n_clipped : int
        Number of input values that lay outside their universe and were clipped.
    n_fallback : int
        Number of (sample, output) pairs where no rule fired; their value is 0.
    """

    value: FloatArray
    activations: FloatArray | None
    n_clipped: int
    n_fallback: int


@dataclass(frozen=True)
class Mamdani:
    """An immutable Mamdani system, vectorized over a batch of inputs.

    Parameters
    ----------
    inputs : sequence of Variable
        Input variables, in the order of the last axis of the inputs.
    outputs : sequence of Variable
        Output variables, in the order of the last axis of the outputs.
    rules : sequence of Rule
        The rule base; terms are checked against the variables.
    resolution : int, optional
        Points of each output universe's grid (>= 3) for the sampled centroid.
    clip : bool, optional
        Clip inputs outside their universe (counted in the result); with False
        such inputs raise ``ValueError``.
    check_coverage : bool, optional
        At construction, check on a grid of each input box that some rule fires
        everywhere (``ValueError`` naming a gap point otherwise).
    coverage_points : int, optional
        Grid points per input axis for the coverage check.
    centroid : {'auto', 'exact', 'sampled'}, optional
        Defuzzification: the exact centroid of the continuous aggregate
        (piecewise-linear output sets only), scikit-fuzzy's sampled centroid on
        `resolution` points, or 'auto' (exact where possible).

    Raises
    ------
    ValueError
        For unknown or duplicate variables and terms, duplicate rules, a gap
        in coverage, or ``centroid='exact'`` with a Gaussian output set.

    Examples
    --------
    >>> tri, trap = "triangular", "trapezoidal"
    >>> err = Variable("e", (-1, 1), {"N": MembershipFunction(trap, (-1, -1, -0.5, 0)),
    ...                               "Z": MembershipFunction(tri, (-0.5, 0, 0.5)),
    ...                               "P": MembershipFunction(trap, (0, 0.5, 1, 1))})
    >>> out = Variable("u", (-1, 1), {"N": MembershipFunction(tri, (-1, -0.5, 0)),
    ...                               "Z": MembershipFunction(tri, (-0.5, 0, 0.5)),
    ...                               "P": MembershipFunction(tri, (0, 0.5, 1))})
    >>> rules = [Rule(((("e", t),)), ("u", t)) for t in "NZP"]
    >>> fis = Mamdani([err], [out], rules, resolution=201)
    >>> abs(float(fis.evaluate([0.0]).value[0])) < 1e-12  # symmetric: zero
    True
    >>> round(float(fis.evaluate([0.5]).value[0]), 4)  # P fully fired: its apex
    0.5
    """

    inputs: Sequence[Variable]
    outputs: Sequence[Variable]
    rules: Sequence[Rule]
    resolution: int = 201
    clip: bool = True
    check_coverage: bool = True
    coverage_points: int = 101
    centroid: str = "auto"
    _compiled: Any = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        inputs, outputs, rules = (
            tuple(self.inputs),
            tuple(self.outputs),
            tuple(self.rules),
        )
        object.__setattr__(self, "inputs", inputs)
        object.__setattr__(self, "outputs", outputs)
        object.__setattr__(self, "rules", rules)
        z = check_positive_int(self.resolution, "resolution")
        if z < 3:
            raise ValueError(f"`resolution` must be >= 3, got {z}")
        names = [v.name for v in inputs + outputs]
        if len(set(names)) != len(names):
            raise ValueError(f"variable names must be unique, got {names}")
        if not inputs or not outputs or not rules:
            raise ValueError("a Mamdani system needs inputs, outputs and rules")
        in_index = {v.name: i for i, v in enumerate(inputs)}
        out_index = {v.name: i for i, v in enumerate(outputs)}
        seen: set[tuple[Any, ...]] = set()
        for k, rule in enumerate(rules):
            if not isinstance(rule, Rule):
                raise TypeError(f"rule {k} must be a Rule, got {rule!r}")
            key = (rule.antecedent, rule.connective, rule.consequent[0])
            if key in seen:
                raise ValueError(f"rule {k} repeats the antecedent of an earlier rule")
            seen.add(key)
            for var, term in rule.antecedent:
                if var not in in_index:
                    raise ValueError(f"rule {k}: unknown input variable {var!r}")
                if term not in inputs[in_index[var]].terms:
                    raise ValueError(f"rule {k}: unknown term {term!r} of {var!r}")
            var, term = rule.consequent
            if var not in out_index:
                raise ValueError(f"rule {k}: unknown output variable {var!r}")
            if term not in outputs[out_index[var]].terms:
                raise ValueError(f"rule {k}: unknown term {term!r} of {var!r}")
        if self.centroid not in ("auto", "exact", "sampled"):
            raise ValueError(
                "`centroid` must be 'auto', 'exact' or 'sampled', "
                f"got {self.centroid!r}"
            )
        if self.centroid == "exact":
            for out in outputs:
                for label, mf in out.terms.items():
                    if mf.trapezoid is None:
                        raise ValueError(
                            f"centroid='exact' needs piecewise-linear output sets; "
                            f"{out.name}.{label} is {mf.kind} (use 'sampled')"
                        )
        object.__setattr__(
            self, "_compiled", _compile(inputs, outputs, rules, z, self.centroid)
        )
        if self.check_coverage:
            self._check_coverage(
                check_positive_int(self.coverage_points, "coverage_points")
            )

    def evaluate(
        self, x: npt.ArrayLike, *, return_activations: bool = False
    ) -> FuzzyOutput:
        """Evaluate the system at crisp inputs `x`.

        Parameters
        ----------
        x : array_like, shape (..., n_inputs)
            Crisp inputs, last axis in the order of `inputs`.
        return_activations : bool, optional
            Also return each rule's firing strength.

        Returns
        -------
        FuzzyOutput
            Outputs ``(..., n_outputs)``, activations and counters.

        Raises
        ------
        ValueError
            If `x` is non-finite, of the wrong shape, or outside a universe with
            ``clip=False``.

        Warns
        -----
        UserWarning
            When no rule fires for some sample (its output falls back to 0).
        """
        x = as_finite_array(x, "x")
        n_in = len(self.inputs)
        if x.ndim == 0 or x.shape[-1] != n_in:
            raise ValueError(f"`x` must have shape (..., {n_in}), got {x.shape}")
        if x.ndim == 1:  # one sample: on Python floats
            values, strengths, n_clipped, n_fallback = self.evaluate_one(x.tolist())
            value: FloatArray = np.array(values)
            alpha: Any = strengths
        else:
            value, alpha, n_clipped, n_fallback = self._evaluate_batch(x)
        if n_fallback:
            warnings.warn(
                f"no rule fired for {n_fallback} sample output(s): set to 0",
                UserWarning,
                stacklevel=2,
            )
        return FuzzyOutput(
            value,
            np.asarray(alpha, dtype=float) if return_activations else None,
            n_clipped,
            n_fallback,
        )

    def _evaluate_batch(self, x: FloatArray) -> tuple[FloatArray, FloatArray, int, int]:
        """Evaluate a batch ``(..., n_inputs)``: outputs, activations, counters."""
        c = self._compiled
        clipped = np.clip(x, c.lo, c.hi)
        n_clipped = int(np.count_nonzero(clipped != x))
        if n_clipped and not self.clip:
            bad = np.argwhere(clipped != x)[0]
            var = self.inputs[int(bad[-1])]
            raise ValueError(
                f"input {var.name}={float(x[tuple(bad)])} outside universe "
                f"{var.universe}"
            )
        alpha = _activations(c, clipped)
        value, empty = _defuzzify(c, alpha)
        return value, alpha, n_clipped, int(np.count_nonzero(empty))

    def evaluate_one(self, x: list[float]) -> tuple[list[float], list[float], int, int]:
        """One sample on Python floats: outputs, activations and counters.

        The fast path of :meth:`evaluate` for one sample (microseconds). The
        inputs are trusted (finite floats, one per input variable, modified in
        place where clipped): no validation and no fallback warning.

        Parameters
        ----------
        x : list of float
            One value per input variable.

        Returns
        -------
        tuple
            ``(outputs, rule activations, n_clipped, n_fallback)``.

        Raises
        ------
        ValueError
            For an input outside its universe with ``clip=False``.
        """
        c = self._compiled
        n_clipped = 0
        for i, (xi, lo, hi) in enumerate(zip(x, c.lo_list, c.hi_list, strict=True)):
            if not lo <= xi <= hi:
                if not self.clip:
                    var = self.inputs[i]
                    raise ValueError(
                        f"input {var.name}={xi} outside universe {var.universe}"
                    )
                x[i] = min(max(xi, lo), hi)
                n_clipped += 1
        mu = [mf._at(x[i]) for i, mf in c.memberships]
        if c.single_antecedents is not None:  # each rule: one (input, set)
            strengths = [mu[k] for k in c.single_antecedents]
        else:
            strengths = [
                (min if is_and else max)([mu[k] for k in ante])
                for ante, is_and in zip(
                    c.rule_memberships, c.and_rule_list, strict=True
                )
            ]
        values = []
        empty = 0
        for plan, rules_of_term in zip(c.outputs, c.term_rules, strict=True):
            cut = [
                strengths[rules[0]]
                if len(rules) == 1
                else max([strengths[r] for r in rules], default=0.0)
                for rules in rules_of_term
            ]
            if plan.chain is not None:
                value = chain_centroid_one(plan.chain, cut)
            else:
                v, e = _centroid(plan, np.array([cut]))
                value = None if e[0] else float(v[0])
            if value is None:
                empty += 1
                value = 0.0
            values.append(value)
        return values, strengths, n_clipped, empty

    def _check_coverage(self, points: int) -> None:
        axes = [np.linspace(*v.universe, points) for v in self.inputs]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, len(axes))
        strongest = _activations(self._compiled, grid).max(axis=-1)
        if strongest.min() <= 0.0:
            gap = grid[int(np.argmin(strongest))]
            raise ValueError(
                "the rule base does not cover the input box: no rule fires at "
                + ", ".join(
                    f"{v.name}={g:.6g}" for v, g in zip(self.inputs, gap, strict=True)
                )
            )


@dataclass(frozen=True)
class _OutputPlan:
    """How one output variable is defuzzified."""

    lo: float
    hi: float
    rule_term_map: FloatArray  # (R, T) bool: rule r concludes term t
    rule_of_term: npt.NDArray[np.intp] | None  # (T,) when each term has one rule
    chain: Chain | None  # exact, polygon sums
    params: FloatArray | None  # (T, 4) trapezoids: exact, breakpoints
    grid: FloatArray  # (Z,) sampled
    sampled: FloatArray  # (T, Z) sampled


@dataclass(frozen=True)
class _Compiled:
    lo: FloatArray
    hi: FloatArray
    lo_list: tuple[float, ...]
    hi_list: tuple[float, ...]
    terms: tuple[
        tuple[tuple[int, MembershipFunction], ...], ...
    ]  # per rule antecedents
    and_rule: FloatArray  # (R,) bool
    outputs: tuple[_OutputPlan, ...]
    # the one-sample path: distinct (input, set) pairs, each rule's indices
    # into them, and per output and term the rules concluding it
    memberships: tuple[tuple[int, MembershipFunction], ...]
    rule_memberships: tuple[tuple[int, ...], ...]
    and_rule_list: tuple[bool, ...]
    single_antecedents: tuple[int, ...] | None
    term_rules: tuple[tuple[tuple[int, ...], ...], ...]


def _compile(
    inputs: tuple[Variable, ...],
    outputs: tuple[Variable, ...],
    rules: tuple[Rule, ...],
    z: int,
    centroid: str,
) -> _Compiled:
    in_index = {v.name: i for i, v in enumerate(inputs)}
    out_index = {v.name: i for i, v in enumerate(outputs)}
    terms = tuple(
        tuple(
            (in_index[var], inputs[in_index[var]].terms[term])
            for var, term in r.antecedent
        )
        for r in rules
    )
    plans, term_rules = [], []
    for j, var in enumerate(outputs):
        labels = list(var.terms)
        grid = np.linspace(*var.universe, z)
        m = np.zeros((len(rules), len(labels)), dtype=bool)
        for k, r in enumerate(rules):
            if out_index[r.consequent[0]] == j:
                m[k, labels.index(r.consequent[1])] = True
        term_rules.append(tuple(tuple(np.flatnonzero(col).tolist()) for col in m.T))
        traps = [var.terms[t].trapezoid for t in labels]
        exact = centroid != "sampled" and all(t is not None for t in traps)
        params = np.array(traps, dtype=float) if exact else None
        plans.append(
            _OutputPlan(
                lo=var.universe[0],
                hi=var.universe[1],
                rule_term_map=m,
                rule_of_term=(
                    np.argmax(m, axis=0) if np.all(m.sum(axis=0) == 1) else None
                ),
                chain=None if params is None else chain_of(params, *var.universe),
                params=params,
                grid=grid,
                sampled=np.stack([var.terms[t](grid) for t in labels]),
            )
        )
    distinct = list(dict.fromkeys(pair for ante in terms for pair in ante))
    rule_memberships = tuple(
        tuple(distinct.index(pair) for pair in ante) for ante in terms
    )
    return _Compiled(
        lo=np.array([v.universe[0] for v in inputs]),
        hi=np.array([v.universe[1] for v in inputs]),
        lo_list=tuple(v.universe[0] for v in inputs),
        hi_list=tuple(v.universe[1] for v in inputs),
        terms=terms,
        and_rule=np.array([r.connective == "and" for r in rules]),
        outputs=tuple(plans),
        memberships=tuple(distinct),
        rule_memberships=rule_memberships,
        and_rule_list=tuple(r.connective == "and" for r in rules),
        single_antecedents=(
            tuple(ante[0] for ante in rule_memberships)
            if all(len(ante) == 1 for ante in rule_memberships)
            else None
        ),
        term_rules=tuple(term_rules),
    )


def _activations(c: _Compiled, x: FloatArray) -> FloatArray:
    """Return the firing strength of every rule ``(..., R)`` (AND: min, OR: max)."""
    # memberships shared by several rules are computed once per call
    memberships: dict[tuple[int, MembershipFunction], FloatArray] = {}
    strengths = []
    for ante, is_and in zip(c.terms, c.and_rule, strict=True):
        mus = []
        for i, mf in ante:
            if (i, mf) not in memberships:
                memberships[i, mf] = mf(x[..., i])
            mus.append(memberships[i, mf])
        combine = np.minimum if is_and else np.maximum
        s = mus[0]
        for mu in mus[1:]:
            s = combine(s, mu)
        strengths.append(s)
    return np.stack(strengths, -1)


def _defuzzify(c: _Compiled, alpha: FloatArray) -> tuple[FloatArray, BoolArray]:
    """Centroid of each output's aggregate, ``(..., n_out)``, and the empty mask."""
    values, empties = [], []
    for plan in c.outputs:
        # cut of each output term: max over the rules concluding it (0 if none)
        if plan.rule_of_term is not None:  # one rule per term: a gather
            cut = alpha[..., plan.rule_of_term]
        else:
            cut = np.max(
                np.where(plan.rule_term_map, alpha[..., :, None], 0.0), axis=-2
            )
        value, empty = _centroid(plan, cut)
        values.append(value)
        empties.append(empty)
    return np.stack(values, -1), np.stack(empties, -1)


def _centroid(plan: _OutputPlan, cut: FloatArray) -> tuple[FloatArray, BoolArray]:
    """Centroid ``(...)`` of one output's aggregate for cuts ``(..., T)``."""
    if plan.chain is not None:
        return chain_centroid(plan.chain, cut)
    if plan.params is not None:
        return breakpoint_centroid(plan.params, plan.lo, plan.hi, cut)
    area, moment = _polygon_integrals(plan.grid, plan.sampled, cut)
    empty = area <= 0.0
    return np.where(empty, 0.0, moment / np.where(empty, 1.0, area)), empty


def _aggregate_at(
    grid: FloatArray, sampled: FloatArray, cut: FloatArray, points: FloatArray
) -> FloatArray:
    """``max_t min(cut_t, interp(points, grid, sampled_t))``; points ``(..., K)``."""
    out = np.zeros(points.shape)
    for t in range(sampled.shape[0]):
        mu = np.interp(points, grid, sampled[t])
        out = np.maximum(out, np.minimum(cut[..., t, None], mu))
    return out


def _crossings(grid: FloatArray, sampled: FloatArray, cut: FloatArray) -> FloatArray:
    """Where each sampled set's interpolant crosses its cut, ``(..., T, 2)``.

    Assumes unimodal sets (all kinds here are): one crossing on the rising side
    and one on the falling side; where none exists a grid point is returned,
    which leaves the polygon unchanged.
    """
    out = np.empty((*cut.shape, 2))
    for t in range(sampled.shape[0]):
        s = sampled[t]
        peak = int(np.argmax(s))
        y = cut[..., t]
        # rising side: last index with s < y, then linear interpolation
        rise = s[: peak + 1]
        i = np.clip(np.searchsorted(rise, y, side="left") - 1, 0, max(peak - 1, 0))
        out[..., t, 0] = _interp_inverse(grid, s, i, y)
        fall = s[peak:][::-1]
        j = np.clip(np.searchsorted(fall, y, side="left") - 1, 0, max(len(fall) - 2, 0))
        k = len(s) - 2 - j  # interval [k, k+1] on the falling side
        out[..., t, 1] = _interp_inverse(grid, s, k, y)
    return out


def _interp_inverse(
    grid: FloatArray, s: FloatArray, i: Any, y: FloatArray
) -> FloatArray:
    i = np.clip(i, 0, len(grid) - 2)
    s0, s1 = s[i], s[i + 1]
    flat = s1 == s0
    frac = np.where(flat, 0.0, (y - s0) / np.where(flat, 1.0, s1 - s0))
    frac = np.clip(frac, 0.0, 1.0)
    return np.asarray(grid[i] + frac * (grid[i + 1] - grid[i]))


def _segment(
    a: FloatArray, fa: FloatArray, b: FloatArray, fb: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Area and first moment under the line from ``(a, fa)`` to ``(b, fb)``."""
    w = b - a
    return 0.5 * w * (fa + fb), w * (a * (2 * fa + fb) + b * (fa + 2 * fb)) / 6.0


def _polygon_integrals(
    grid: FloatArray, sampled: FloatArray, cut: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Area and moment of the interpolant through the grid and the cut crossings."""
    on_grid = np.max(np.minimum(cut[..., :, None], sampled), axis=-2)  # (..., Z)
    area, moment = _segment(grid[:-1], on_grid[..., :-1], grid[1:], on_grid[..., 1:])
    area, moment = area.sum(-1), moment.sum(-1)
    # insert the crossing points in sorted order, correcting segment by segment
    cand = np.sort(_crossings(grid, sampled, cut).reshape(*cut.shape[:-1], -1), axis=-1)
    f_cand = _aggregate_at(grid, sampled, cut, cand)
    dz = grid[1] - grid[0]
    cell = np.clip(np.floor((cand - grid[0]) / dz).astype(np.intp), 0, len(grid) - 2)
    left_grid, right_grid = grid[cell], grid[cell + 1]
    f_right = np.take_along_axis(on_grid, cell + 1, axis=-1)
    f_left_grid = np.take_along_axis(on_grid, cell, axis=-1)
    prev_same = np.zeros(cand.shape, dtype=bool)
    prev_same[..., 1:] = cell[..., 1:] == cell[..., :-1]
    left = left_grid.copy()
    f_left = f_left_grid.copy()
    left[..., 1:] = np.where(prev_same[..., 1:], cand[..., :-1], left_grid[..., 1:])
    f_left[..., 1:] = np.where(
        prev_same[..., 1:], f_cand[..., :-1], f_left_grid[..., 1:]
    )
    a1, m1 = _segment(left, f_left, cand, f_cand)
    a2, m2 = _segment(cand, f_cand, right_grid, f_right)
    a0, m0 = _segment(left, f_left, right_grid, f_right)
    return area + (a1 + a2 - a0).sum(-1), moment + (m1 + m2 - m0).sum(-1)
