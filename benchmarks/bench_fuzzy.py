"""Speed of the Mamdani engine, the compensator and TS-FMPC (issue: fuzzy).

Run: ``python benchmarks/bench_fuzzy.py``. Prints the best of several repeats.
"""

from __future__ import annotations

import timeit

import numpy as np

import tsfmpc as T
from tsfmpc.compensator import TSFMPC, FuzzyCompensator


def best(stmt, number: int, repeat: int = 5) -> float:
    """Return the best time per call in seconds."""
    return min(timeit.repeat(stmt, number=number, repeat=repeat)) / number


def report(what: str, value: float, unit: str, target: str) -> None:
    """Print one benchmark line."""
    print(f"{what:42s} {value:9.2f} {unit}  ({target})")


def main() -> None:
    comp = FuzzyCompensator()
    rng = np.random.default_rng(0)
    y1 = np.array([0.2, -0.1])
    yb = rng.uniform(-0.6, 0.6, (10_000, 2))
    ref = T.figure_eight()
    sample = ref(1.0)
    q = sample.q + [0.1, -0.2, 0.3]
    ctrl = TSFMPC(h=0.1)
    t_one = best(lambda: comp(y1), 200)
    t_batch = best(lambda: comp(yb), 3)
    t_ctrl = best(lambda: ctrl(0.0, q, sample), 200)
    report("compensator, one evaluation (2 channels)", t_one * 1e6, "us", "<= 20 us")
    report("compensator, batch of 10,000", t_batch * 1e3, "ms", "<= 20 ms")
    report("TSFMPC call, one robot", t_ctrl * 1e6, "us", "<= 40 us")
    try:
        import skfuzzy as fuzz
        from skfuzzy import control as ctrl_sk
    except ImportError:
        print("scikit-fuzzy not installed: reference timing skipped")
        return
    labels = ["NB", "NS", "ZE", "PS", "PB"]
    u = np.linspace(-1, 1, 201)
    e, de, out = (
        ctrl_sk.Antecedent(u, "e"),
        ctrl_sk.Antecedent(u, "de"),
        ctrl_sk.Consequent(u, "u"),
    )
    for var in (e, de, out):
        for label, c in zip(labels, np.linspace(-1, 1, 5), strict=True):
            var[label] = fuzz.trimf(u, [c - 0.5, c, c + 0.5])
    table = [
        [0, 0, 1, 1, 2],
        [0, 1, 1, 2, 3],
        [1, 1, 2, 3, 3],
        [1, 2, 3, 3, 4],
        [2, 3, 3, 4, 4],
    ]
    rules = [
        ctrl_sk.Rule(e[labels[i]] & de[labels[j]], out[labels[table[i][j]]])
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
