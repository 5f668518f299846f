"""Speed of the Mamdani engine, the compensator and TS-FMPC (issue: fuzzy).

Run: ``python benchmarks/bench_fuzzy.py``. Prints the best of several repeats.
"""

from __future__ import annotations

import timeit

import numpy as np

import tsfmpc as T
from tsfmpc.controllers import TSFMPC, FuzzyCompensator
from tsfmpc.fuzzy import Mamdani, MembershipFunction, Rule, Variable


def best(stmt, number: int, repeat: int = 5) -> float:
    """Return the best time per call in seconds."""
    return min(timeit.repeat(stmt, number=number, repeat=repeat)) / number


def report(what: str, value: float, unit: str, target: str) -> None:
    """Print one benchmark line."""
    print(f"{what:42s} {value:9.2f} {unit}  ({target})")


LABELS = ["NB", "NS", "ZE", "PS", "PB"]
TABLE = [
    [0, 0, 1, 1, 2],
    [0, 1, 1, 2, 3],
    [1, 1, 2, 3, 3],
    [1, 2, 3, 3, 4],
    [2, 3, 3, 4, 4],
]


def classic_5x5() -> Mamdani:
    """Return the classic two-input table on uniform triangles (skfuzzy's layout)."""

    def partition(name: str) -> Variable:
        return Variable(
            name,
            (-1.0, 1.0),
            {
                label: MembershipFunction("triangular", (c - 0.5, c, c + 0.5))
                for label, c in zip(LABELS, np.linspace(-1, 1, 5), strict=True)
            },
        )

    rules = [
        Rule((("e", LABELS[i]), ("de", LABELS[j])), ("u", LABELS[TABLE[i][j]]))
        for i in range(5)
        for j in range(5)
    ]
    return Mamdani([partition("e"), partition("de")], [partition("u")], rules)


def main() -> None:
    comp = FuzzyCompensator()
    rng = np.random.default_rng(0)
    y1 = np.array([0.2, -0.1])
    yb = rng.uniform(-0.6, 0.6, (10_000, 2))
    ref = T.figure_eight()
    sample = ref(1.0)
    q = sample.q + [0.1, -0.2, 0.3]
    ctrl = TSFMPC(h=0.1)
    e_y, v_ref = 0.15, 2.0
    eb, vb = rng.uniform(-0.6, 0.6, 10_000), rng.uniform(0.5, 3.0, 10_000)
    t_one = best(lambda: comp(y1, e_y, v_ref), 2000)
    t_batch = best(lambda: comp(yb, eb, vb), 5)
    t_ctrl = best(lambda: ctrl(0.0, q, sample), 2000)
    report("compensator, one evaluation (3 channels)", t_one * 1e6, "us", "<= 20 us")
    report("compensator, batch of 10,000", t_batch * 1e3, "ms", "<= 20 ms")
    report("TSFMPC call, one robot", t_ctrl * 1e6, "us", "<= 40 us")
    table = classic_5x5()
    x2 = rng.uniform(-1, 1, (10_000, 2))
    t_5x5 = best(lambda: table.evaluate(x2[0]), 200)
    t_5x5_batch = best(lambda: table.evaluate(x2), 3)
    report("25-rule 2-input system, one evaluation", t_5x5 * 1e6, "us", "exact")
    report("25-rule 2-input system, batch of 10,000", t_5x5_batch * 1e3, "ms", "exact")
    try:
        import skfuzzy as fuzz
        from skfuzzy import control as ctrl_sk
    except ImportError:
        print("scikit-fuzzy not installed: reference timing skipped")
        return
    labels = LABELS
    u = np.linspace(-1, 1, 201)
    e, de, out = (
        ctrl_sk.Antecedent(u, "e"),
        ctrl_sk.Antecedent(u, "de"),
        ctrl_sk.Consequent(u, "u"),
    )
    for var in (e, de, out):
        for label, c in zip(labels, np.linspace(-1, 1, 5), strict=True):
            var[label] = fuzz.trimf(u, [c - 0.5, c, c + 0.5])
    rules = [
        ctrl_sk.Rule(e[labels[i]] & de[labels[j]], out[labels[TABLE[i][j]]])
        for i in range(5)
        for j in range(5)
    ]
    sim = ctrl_sk.ControlSystemSimulation(ctrl_sk.ControlSystem(rules))

    inputs = iter(rng.uniform(-1, 1, (10_000, 2)))

    def run() -> None:  # fresh inputs each call: skfuzzy caches repeated ones
        sim.input["e"], sim.input["de"] = next(inputs)
        sim.compute()

    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        t_sk = best(run, 20)
    report("scikit-fuzzy, 25-rule 2-input system", t_sk * 1e3, "ms", "reference")


if __name__ == "__main__":
    main()
