"""The Mamdani engine: analytic cases, validation, and scikit-fuzzy agreement."""

import numpy as np
import pytest

from tsfmpc.controllers import output_rule_base
from tsfmpc.fuzzy import (
    Mamdani,
    MembershipFunction,
    Rule,
    Variable,
    gaussian,
    trapezoidal,
    triangular,
)
from tsfmpc.fuzzy._centroid import (
    breakpoint_centroid,
    chain_centroid,
    chain_centroid_one,
    chain_of,
)

LABELS = ["NB", "NS", "ZE", "PS", "PB"]
TABLE_5X5 = [
    [0, 0, 1, 1, 2],
    [0, 1, 1, 2, 3],
    [1, 1, 2, 3, 3],
    [1, 2, 3, 3, 4],
    [2, 3, 3, 4, 4],
]


def tri_partition(name):
    c = np.linspace(-1, 1, 5)
    w = c[1] - c[0]
    return Variable(
        name,
        (-1, 1),
        {
            label: MembershipFunction("triangular", (ci - w, ci, ci + w))
            for label, ci in zip(LABELS, c, strict=True)
        },
    )


def classic_5x5(**options):
    rules = [
        Rule(((("e", LABELS[i]), ("de", LABELS[j]))), ("u", LABELS[TABLE_5X5[i][j]]))
        for i in range(5)
        for j in range(5)
    ]
    return Mamdani(
        [tri_partition("e"), tri_partition("de")],
        [tri_partition("u")],
        rules,
        **options,
    )


def trapezoid_gaussian(**options):
    a = Variable(
        "a",
        (0, 10),
        {
            "low": MembershipFunction("trapezoidal", (0, 0, 2, 5)),
            "mid": MembershipFunction("triangular", (2, 5, 8)),
            "high": MembershipFunction("trapezoidal", (5, 8, 10, 10)),
        },
    )
    b = Variable(
        "b",
        (0, 10),
        {
            "low": MembershipFunction("trapezoidal", (0, 0, 3, 6)),
            "high": MembershipFunction("trapezoidal", (4, 7, 10, 10)),
        },
    )
    out = Variable(
        "out",
        (0, 25),
        {
            "small": MembershipFunction("gaussian", (5, 2.5)),
            "medium": MembershipFunction("gaussian", (12.5, 3)),
            "large": MembershipFunction("gaussian", (20, 2.5)),
        },
    )
    rules = [
        Rule((("a", "low"), ("b", "low")), ("out", "small"), "or"),
        Rule((("b", "high"),), ("out", "medium")),
        Rule((("a", "high"), ("b", "high")), ("out", "large"), "or"),
        Rule((("a", "mid"),), ("out", "medium")),
    ]
    return Mamdani([a, b], [out], rules, **options)


def skfuzzy_system(fis):
    """Build the same system with scikit-fuzzy at the same output grid."""
    # scikit-fuzzy (the test extra, installed in CI) is the reference: an import
    # error fails the test rather than skipping it
    import skfuzzy as fuzz
    import skfuzzy.control as ctrl

    fns = {
        "triangular": fuzz.trimf,
        "trapezoidal": fuzz.trapmf,
        "gaussian": lambda u, p: fuzz.gaussmf(u, *p),
    }
    made = {}
    for kind, variables in (("in", fis.inputs), ("out", fis.outputs)):
        for v in variables:
            # inputs: a grid on which every vertex lies, so interpolated
            # fuzzification is exact; outputs: the engine's own grid
            n = 2001 if kind == "in" else fis.resolution
            u = np.linspace(*v.universe, n)
            var = (ctrl.Antecedent if kind == "in" else ctrl.Consequent)(u, v.name)
            for label, mf in v.terms.items():
                p = list(mf.params)
                var[label] = fns[mf.kind](u, p)
            made[v.name] = var
    rules = []
    for r in fis.rules:
        terms = [made[v][t] for v, t in r.antecedent]
        ante = terms[0]
        for t in terms[1:]:
            ante = (ante & t) if r.connective == "and" else (ante | t)
        rules.append(ctrl.Rule(ante, made[r.consequent[0]][r.consequent[1]]))
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


# scikit-fuzzy 0.5 calls np.maximum(a, b, out) positionally (its own deprecation)
@pytest.mark.filterwarnings("ignore:Passing more than 2 positional:DeprecationWarning")
@pytest.mark.parametrize(
    "build",
    [classic_5x5, trapezoid_gaussian, lambda **kw: output_rule_base(0.02, **kw)],
    ids=["classic_5x5", "trapezoid_gaussian", "compensator"],
)
def test_agrees_with_scikit_fuzzy(build, rng):
    fis = build(centroid="sampled")
    sim = skfuzzy_system(fis)
    lo = np.array([v.universe[0] for v in fis.inputs])
    hi = np.array([v.universe[1] for v in fis.inputs])
    x = lo + (hi - lo) * rng.random((500, len(fis.inputs)))
    ours = fis.evaluate(x).value[:, 0]
    theirs = []
    for xi in x:
        for v, value in zip(fis.inputs, xi, strict=True):
            sim.input[v.name] = value
        sim.compute()
        theirs.append(sim.output[fis.outputs[0].name])
    # same polygon (grid + cut crossings), summed in another order: round-off
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-9)


def test_membership_functions_analytic():
    x = np.array([-1.0, 0.0, 0.5, 1.0, 2.0, 3.0])
    np.testing.assert_allclose(triangular(x, 0, 1, 2), [0, 0, 0.5, 1, 0, 0])
    np.testing.assert_allclose(trapezoidal(x, 0, 1, 2, 3), [0, 0, 0.5, 1, 1, 0])
    np.testing.assert_allclose(
        trapezoidal(x, 0, 0, 1, 2), [0, 1, 1, 1, 0, 0]
    )  # shoulder
    np.testing.assert_allclose(gaussian(0.0, 0.0, 1.0), 1.0)
    # degenerate sides stay finite in [0, 1]
    d = triangular(np.linspace(-1, 3, 41), 1, 1, 1.0000001)
    assert np.all(np.isfinite(d))
    assert d.min() >= 0.0
    assert d.max() <= 1.0


def test_nan_propagates_through_the_t_norm():
    """Guard: min/max (not fmin/fmax) so NaN is never masked (RELIABILITY F3)."""
    assert np.isnan(np.minimum(np.nan, 0.5))  # the t-norm the engine uses
    # the public functions refuse NaN (outside [a, d] it was a silent 0)
    for membership in (
        lambda: trapezoidal(np.nan, 0, 1, 2, 3),
        lambda: triangular([0.5, np.inf], 0, 1, 2),
        lambda: gaussian(np.nan, 0.0, 1.0),
    ):
        with pytest.raises(ValueError, match="`x` must be finite"):
            membership()
    with pytest.raises(ValueError, match="`sigma`"):
        gaussian(0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="`a`, `b`, `c` must satisfy a <= b <= c"):
        triangular(0.0, 1.0, 0.0, 2.0)
    with pytest.raises(ValueError, match="`x` must be finite"):
        classic_5x5().evaluate([np.nan, 0.0])


def test_symmetric_triangle_centroid_is_its_apex_and_converges():
    out = Variable(
        "u",
        (-1, 1),
        {
            "A": MembershipFunction("triangular", (-0.2, 0.3, 0.8)),
            "B": MembershipFunction("trapezoidal", (-1, -1, -0.9, -0.8)),
        },
    )
    inp = Variable("x", (0, 1), {"on": MembershipFunction("trapezoidal", (0, 0, 1, 1))})
    for centroid in ("exact", "sampled"):
        fis = Mamdani(
            [inp],
            [out],
            [Rule((("x", "on"),), ("u", "A"))],
            resolution=101,
            centroid=centroid,
        )
        # fully fired symmetric triangle: centroid = apex (exact on the grid)
        np.testing.assert_allclose(fis.evaluate([0.5]).value, [0.3], atol=1e-12)


def test_clipped_trapezoid_centroid_matches_closed_form():
    """A clipped right triangle has a closed-form centroid.

    The triangle (0, 0, 1) cut at c has centroid (3 - 3c + c^2) / (3 (2 - c)).
    """
    out = Variable("u", (0, 1), {"R": MembershipFunction("triangular", (0, 0, 1))})
    inp = Variable("x", (0, 1), {"lvl": MembershipFunction("triangular", (0, 1, 1))})
    for n, centroid in ((51, "sampled"), (201, "sampled"), (3, "exact")):
        fis = Mamdani(
            [inp],
            [out],
            [Rule((("x", "lvl"),), ("u", "R"))],
            resolution=n,
            check_coverage=False,
            centroid=centroid,
        )
        for c in (0.25, 0.5, 0.8):
            got = float(fis.evaluate([c]).value[0])
            exact = (3 - 3 * c + c * c) / (3 * (2 - c))
            # the cut crossing is inserted exactly: the polygon is exact here
            assert got == pytest.approx(exact, abs=1e-12)


def test_coverage_gap_is_refused_and_fallback_is_zero():
    inp = Variable(
        "x",
        (0, 1),
        {
            "lo": MembershipFunction("triangular", (0, 0, 0.3)),
            "hi": MembershipFunction("triangular", (0.7, 1, 1)),
        },
    )
    out = Variable(
        "u",
        (-1, 1),
        {
            "N": MembershipFunction("triangular", (-1, -1, 0)),
            "P": MembershipFunction("triangular", (0, 1, 1)),
        },
    )
    rules = [Rule((("x", "lo"),), ("u", "N")), Rule((("x", "hi"),), ("u", "P"))]
    with pytest.raises(ValueError, match="no rule fires at x="):
        Mamdani([inp], [out], rules)
    fis = Mamdani([inp], [out], rules, check_coverage=False)
    with pytest.warns(UserWarning, match="no rule fired"):
        res = fis.evaluate([[0.5], [0.1]])
    assert res.value[0, 0] == 0.0
    assert res.value[1, 0] < 0
    assert res.n_fallback == 1


def test_clipping_counted_or_refused():
    fis = classic_5x5()
    res = fis.evaluate([[1.5, -3.0], [0.0, 0.0]])
    assert res.n_clipped == 2
    np.testing.assert_allclose(res.value[0], fis.evaluate([1.0, -1.0]).value)
    strict = Mamdani(fis.inputs, fis.outputs, fis.rules, clip=False)
    for bad in ([1.5, 0.0], [-1.5, 0.0]):  # both sides of the universe
        with pytest.raises(ValueError, match="outside universe"):
            strict.evaluate(bad)


def test_activations_on_request_and_batching(rng):
    fis = classic_5x5()
    x = rng.uniform(-1, 1, (4, 3, 2))
    res = fis.evaluate(x, return_activations=True)
    assert res.value.shape == (4, 3, 1)
    assert res.activations.shape == (4, 3, 25)
    flat = fis.evaluate(x.reshape(-1, 2)).value
    np.testing.assert_array_equal(res.value.reshape(-1, 1), flat)
    assert fis.evaluate(x[0, 0]).activations is None


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: MembershipFunction("triangular", (1, 0, 2)), "a <= b <= c"),
        (lambda: MembershipFunction("trapezoidal", (0, 1, 3, 2)), "a <= b <= c <= d"),
        (lambda: MembershipFunction("gaussian", (0, 0)), "sigma"),
        (lambda: MembershipFunction("bell", (0, 1)), "`kind` must be one of"),
        (
            lambda: Variable(
                "x", (1, 0), {"a": MembershipFunction("triangular", (0, 0.5, 1))}
            ),
            "low < high",
        ),
        (
            lambda: Mamdani(
                [tri_partition("e")],
                [tri_partition("u")],
                [Rule((("e", "XX"),), ("u", "ZE"))],
            ),
            "unknown term 'XX'",
        ),
        (
            lambda: Mamdani(
                [tri_partition("e")],
                [tri_partition("u")],
                [Rule((("q", "ZE"),), ("u", "ZE"))],
            ),
            "unknown input variable",
        ),
        (
            lambda: Mamdani(
                [tri_partition("e")],
                [tri_partition("u")],
                [Rule((("e", "ZE"),), ("u", "ZE")), Rule((("e", "ZE"),), ("u", "PS"))],
            ),
            "repeats",
        ),
        (
            lambda: Mamdani(
                [tri_partition("e")],
                [tri_partition("e")],
                [Rule((("e", "ZE"),), ("e", "ZE"))],
            ),
            "unique",
        ),
        (lambda: classic_5x5(centroid="mean"), "`centroid` must be"),
        (lambda: trapezoid_gaussian(centroid="exact"), "piecewise-linear"),
    ],
)
def test_construction_validates(build, match):
    with pytest.raises(ValueError, match=match):
        build()


def test_sampled_centroid_converges_to_the_exact_one_at_second_order(rng):
    """Sampling misses the kinks where two clipped sets cross: O(dz^2)."""
    x = rng.uniform(-1, 1, (300, 2))
    exact = classic_5x5().evaluate(x).value[:, 0]
    sizes = np.array([101, 201, 401, 801, 1601])
    errors = [
        np.abs(
            classic_5x5(resolution=n, centroid="sampled").evaluate(x).value[:, 0]
            - exact
        ).max()
        for n in sizes
    ]
    order = np.polyfit(np.log(2.0 / (sizes - 1)), np.log(errors), 1)[0]
    assert 1.7 < order < 2.5, (order, errors)
    assert errors[-1] < 1e-6


def test_chain_and_breakpoint_centroids_agree(rng):
    """Two exact algorithms: polygon sums for a chain, breakpoints for any sets."""
    sets = output_rule_base(0.02).outputs[0].terms.values()
    chain_params = np.array([mf.trapezoid for mf in sets])
    chain = chain_of(chain_params, -1.0, 1.0)
    assert chain is not None
    cut = rng.uniform(0, 1, (3000, 5)) * (rng.uniform(size=(3000, 5)) < 0.6)
    by_chain, empty_chain = chain_centroid(chain, cut)
    by_points, empty_points = breakpoint_centroid(chain_params, -1.0, 1.0, cut)
    np.testing.assert_allclose(by_chain, by_points, rtol=0, atol=1e-13)
    np.testing.assert_array_equal(empty_chain, empty_points)
    ones = [chain_centroid_one(chain, list(c)) for c in cut[:300]]
    np.testing.assert_allclose(
        [0.0 if v is None else v for v in ones], by_chain[:300], rtol=0, atol=1e-14
    )


def test_breakpoint_centroid_on_sets_that_are_no_chain(rng):
    """Three-way overlaps, sets reaching past the universe: against a fine grid."""
    params = np.array(
        [
            [-1.5, -0.5, -0.5, 0.6],  # reaches past lo
            [-0.8, -0.1, 0.2, 0.9],
            [-0.3, 0.4, 0.4, 0.7],
            [0.1, 0.8, 1.2, 1.6],  # reaches past hi
        ]
    )
    assert chain_of(params, -1.0, 1.0) is None
    cut = rng.uniform(0, 1, (40, 4))
    got, _ = breakpoint_centroid(params, -1.0, 1.0, cut)
    x = np.linspace(-1, 1, 400_001)
    mu = np.stack([trapezoidal(x, *p) for p in params])
    for k in range(len(cut)):
        f = np.max(np.minimum(mu, cut[k][:, None]), axis=0)
        # continuous f: the trapezoid rule's error is O(dx^2) ~ 1e-11 here
        want = np.trapezoid(x * f, x) / np.trapezoid(f, x)
        assert got[k] == pytest.approx(want, abs=1e-9)


def test_vertical_side_inside_the_universe_is_exact():
    """A jump of the aggregate at a shoulder (a == b) inside the universe."""
    params = np.array([[0.2, 0.2, 0.5, 0.7], [0.45, 0.6, 0.6, 0.9]])
    cut = np.array([[0.8, 0.5], [0.3, 0.0]])
    got, _ = breakpoint_centroid(params, 0.0, 1.0, cut)
    # second row, a single clipped set: rectangle [0.2, r] and triangle [r, 0.7]
    z = 0.3
    r = 0.7 - z * 0.2
    area = z * (r - 0.2) + 0.5 * z * (0.7 - r)
    moment = z * (r - 0.2) * (0.2 + r) / 2 + 0.5 * z * (0.7 - r) * (2 * r + 0.7) / 3
    assert got[1] == pytest.approx(moment / area, abs=1e-15)
    x = np.linspace(0.2, 0.9, 700_001)  # starts at the jump: f is continuous here
    f = np.maximum(
        np.minimum(trapezoidal(x, *params[0]), 0.8),
        np.minimum(trapezoidal(x, *params[1]), 0.5),
    )
    assert got[0] == pytest.approx(
        np.trapezoid(x * f, x) / np.trapezoid(f, x), abs=1e-9
    )


@pytest.mark.parametrize(
    "build",
    [classic_5x5, trapezoid_gaussian, lambda: output_rule_base(0.02)],
    ids=["classic_5x5", "trapezoid_gaussian", "compensator"],
)
def test_one_sample_path_equals_the_batch_path(build, rng):
    fis = build()
    lo = np.array([v.universe[0] for v in fis.inputs])
    hi = np.array([v.universe[1] for v in fis.inputs])
    x = lo + (hi - lo) * rng.uniform(-0.1, 1.1, (200, len(lo)))  # some clipped
    batch = fis.evaluate(x, return_activations=True)
    singles = [fis.evaluate(xi, return_activations=True) for xi in x]
    np.testing.assert_allclose(
        [r.value for r in singles], batch.value, rtol=0, atol=1e-14
    )
    np.testing.assert_array_equal([r.activations for r in singles], batch.activations)
    assert sum(r.n_clipped for r in singles) == batch.n_clipped > 0
