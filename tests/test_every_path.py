"""TS-FMPC on the paths robots drive (the look-ahead outputs, their sampled bound).

The slow tests pin what ``benchmarks/bench_every_path.py`` prints.
"""

import warnings

import numpy as np
import pytest

from tsfmpc import (
    TSFMPC,
    FuzzyCompensator,
    LookaheadTaylorMPC,
    figure_eight,
    line,
    simulate,
    summarize,
    unicycle,
)
from tsfmpc.controllers.lookahead import lookahead_time, max_heading_ratio
from tsfmpc.controllers.stability import sampled_spectral_radius
from tsfmpc.paper import MANEUVERS
from tsfmpc.studies.path_table import (
    DrivenBackwards,
    cross_track,
    path_summary,
    paths,
    run_cell,
    wins,
    write_path_report,
)


@pytest.fixture(scope="module")
def the_paths():
    return paths()


@pytest.mark.parametrize("midsample", [False, True])
@pytest.mark.parametrize("a", [0.25, 0.5, 1.0, 1.5])
def test_the_heading_bound_is_where_the_sampled_map_loses_stability(a, midsample):
    """max_heading_ratio against the eigenvalues of the linearized one-sample map.

    The map is the exact unicycle under the held input (central differences,
    stability.sampled_spectral_radius); at 2 % inside the bound the radius is
    below 1, at 2 % beyond above it.
    """
    h, v = 0.2, 1.0
    ts = a * h
    bound = max_heading_ratio(a, midsample=midsample)
    for factor, stable in ((0.98, True), (1.02, False)):
        b = ts * v / (factor * bound)
        ctrl = LookaheadTaylorMPC(
            h=h, lookahead=b, lookahead_time=0.0, period=ts if midsample else None
        )
        radius = sampled_spectral_radius(ctrl, ts, v, 0.0)
        assert (radius < 1.0) is stable, (a, midsample, factor, radius)


@pytest.mark.parametrize("period", [0.02, 0.05, 0.1])
def test_the_default_schedule_is_stable_at_every_speed(period):
    """|b| = max(b0, |v| tau) keeps the held loop stable from 0.05 to 20 m/s."""
    ctrl = TSFMPC(h=0.2, lookahead=0.2, period=period)
    for v in (0.05, 0.5, 2.0, 7.0, 20.0):
        for omega in (0.0, 0.5 * v):
            assert sampled_spectral_radius(ctrl, period, v, omega) < 1.0, (v, omega)
            assert sampled_spectral_radius(ctrl, period, -v, omega) < 1.0, (v, omega)


def test_the_schedule_refuses_a_period_the_point_cannot_follow():
    with pytest.raises(ValueError, match=r"below 2 / rate = 0\.4 s"):
        lookahead_time(0.4, 5.0)
    with pytest.raises(ValueError, match="period"):
        LookaheadTaylorMPC(h=0.1, period=0.2)


def test_the_distance_takes_the_sign_of_the_speed():
    ctrl = LookaheadTaylorMPC(h=0.2, period=0.05)  # tau = 0.05 / 0.875
    np.testing.assert_allclose(
        ctrl.distance([-10.0, -0.1, 0.0, 0.1, 10.0]),
        [-10.0 * 0.05 / 0.875, -0.2, 0.2, 0.2, 10.0 * 0.05 / 0.875],
        rtol=1e-12,
    )


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"lookahead": 0.0}, "lookahead"),
        ({"lookahead": 0.2, "lookahead_time": -1.0}, "lookahead_time"),
        ({"lookahead_time": 0.1}, "needs a `lookahead`"),
        ({"lookahead": 0.2, "compensator": FuzzyCompensator()}, "lateral_gain"),
    ],
)
def test_bad_look_ahead_options_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        TSFMPC(h=0.2, **kwargs)


def test_the_compensator_default_follows_the_outputs():
    assert TSFMPC(h=0.2).compensator == FuzzyCompensator()
    ahead = TSFMPC(h=0.2, lookahead=0.2)
    assert ahead.compensator.lateral_gain == 0.0
    assert ahead.compensator.scale == (0.05, 0.05)
    with pytest.raises(TypeError, match="compensator"):
        TSFMPC(h=0.2, compensator="paper")


def test_look_ahead_outputs_obey_the_compensated_dynamics(rng):
    """The point's error obeys z' = -z/h - psi(z) up to the frame's rotation.

    So d|z|^2/2 = -|z|^2/h - z.psi.

    And z . psi >= 0 (the sector): |z| decays at least as fast as without
    the compensator. Central differences along the true motion.
    """
    ref_of = line(speed=0.5, heading=0.3)
    ctrl = TSFMPC(h=0.3, lookahead=0.25)
    t = rng.uniform(0.5, 5.0, 200)
    ref = ref_of(t)
    q = ref.q + rng.normal(size=(200, 3)) * [0.05, 0.05, 0.2]
    u = ctrl(0.0, q, ref)
    dq = unicycle(0.0, q, u)
    d = 1e-5
    z, _ = ctrl.outputs(q, ref)
    psi = ctrl.compensation(q, ref)
    assert (np.sum(z * psi, -1) >= 0.0).all()
    assert (np.abs(psi) > 0.0).any()  # the test reaches the rules

    def norm2(k):
        return np.sum(ctrl.outputs(q + k * d * dq, ref_of(t + k * d))[0] ** 2, -1)

    rate = (norm2(1) - norm2(-1)) / (4 * d)  # d(|z|^2 / 2)/dt
    expected = -np.sum(z**2, -1) / 0.3 - np.sum(z * psi, -1)
    # central differences: O(d^2) relative to |z| |z'| ~ 1e-2
    np.testing.assert_allclose(rate, expected, atol=1e-8)


def test_batch_equals_single_robots_with_the_rules_firing(rng):
    ctrl = TSFMPC(h=0.2, lookahead=0.2, period=0.05)
    ref = figure_eight(amplitude=1.0, period=60.0)(5.0)
    q = ref.q + rng.normal(size=(10, 3)) * [0.1, 0.1, 0.3]
    np.testing.assert_allclose(
        ctrl(0.0, q, ref), np.stack([ctrl(0.0, qi, ref) for qi in q]), atol=1e-12
    )


@pytest.mark.parametrize("behind", [True, False])
def test_from_rest_it_backs_up_only_if_the_error_is_behind(behind, the_paths):
    """At rest (v_ref = 0), beside a path: v >= 0 unless the reference is behind."""
    ctrl = TSFMPC(h=0.2, lookahead=0.2, period=0.05)
    ref = the_paths["straight line"](0.0)  # at rest, heading along x
    assert float(ref.v) == 0.0
    offsets = [[0.0, 0.05, 0.0], [0.0, -0.05, 0.1], [0.0, 0.02, -0.2]]
    for off in offsets:
        q = ref.q + off + ([0.03, 0.0, 0.0] if behind else [-0.03, 0.0, 0.0])
        v = ctrl(0.0, q, ref)[0]
        # `behind`: the robot is ahead of the reference, which is behind it
        assert (v < 0.0) if behind else (v >= 0.0), (off, v)


def test_a_line_driven_backwards_converges_without_a_setting(the_paths):
    ref = DrivenBackwards(the_paths["straight line"])
    # 5 cm to the side, heading 0.1 rad towards the path
    q0 = ref(0.0).q + [0.0, 0.05, -0.1]
    res = simulate(
        TSFMPC(h=0.2, lookahead=0.2, period=0.05), ref, q0, t_final=10.0, dt=0.01
    )
    assert (res.u[:, 0] <= 0.0).all()  # never forwards
    assert np.abs(res.e[-1, :2]).max() < 1e-3


def test_driven_backwards_reverses_the_path(the_paths):
    back = the_paths["reversing"]
    assert isinstance(back, DrivenBackwards)
    fwd = back.reference(3.0)
    one, many = back.evaluate_one(3.0), back(np.array([3.0]))
    assert one.v == pytest.approx(-float(fwd.v))
    assert one.v < 0.0
    np.testing.assert_allclose(many.q[0], [one.x, one.y, one.theta], atol=1e-12)
    np.testing.assert_allclose(one.theta, fwd.q[2] + np.pi, atol=1e-12)


def test_cross_track_is_the_distance_to_the_polyline():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    dense = np.concatenate(
        [
            np.c_[np.linspace(0, 1, 101), np.zeros(101)],
            np.c_[np.ones(100), np.linspace(0.01, 1, 100)],
        ]
    )
    points = np.array([[0.5, 0.2], [1.3, 0.5], [2.0, -1.0], [np.nan, 0.0]])
    d = cross_track(points, dense)
    np.testing.assert_allclose(d[:3], [0.2, 0.3, np.hypot(1.0, 1.0)], atol=1e-12)
    assert np.isnan(d[3])
    assert cross_track(points[:1], path)[0] == pytest.approx(0.2)


def test_the_summary_gives_intervals_and_wins(tmp_path):
    """Per cell: the mean and Student-t interval of mean_interval, and the winner."""
    from tsfmpc.montecarlo import StudyTable, mean_interval

    rmse = {"ahead": [1e-4, 2e-4, 3e-4], "paper": [1e-2, 3e-2, np.inf]}
    cols = {k: [] for k in ("path", "rate", "condition", "controller", "robot")}
    cols |= {"rmse": [], "worst_cross_track": [], "wrong_way": [], "failed": []}
    for name, values in rmse.items():
        for i, value in enumerate(values):
            for k, v in zip(
                ("path", "rate", "condition", "controller", "robot"),
                ("line", 20.0, "nominal", name, i),
                strict=True,
            ):
                cols[k].append(v)
            cols["rmse"].append(value)
            cols["worst_cross_track"].append(2 * value)
            cols["wrong_way"].append(float(name == "paper"))
            cols["failed"].append(float(not np.isfinite(value)))
    cols["saturated"] = [0.0] * 6
    table = StudyTable({k: np.asarray(v) for k, v in cols.items()}, {"n": 3})
    summary = path_summary(table)
    c = summary.columns
    assert list(c["controller"]) == ["ahead", "paper"]
    np.testing.assert_allclose(
        [c["rmse"][0], c["rmse_low"][0], c["rmse_high"][0]],
        mean_interval(rmse["ahead"]),
        rtol=1e-12,
    )
    assert c["rmse"][1] == np.inf  # a diverged robot makes its cell diverged
    assert c["failed"][1] == pytest.approx(1 / 3)
    assert wins(summary) == {"ahead": 1, "paper": 0}
    write_path_report(tmp_path, table)
    text = (tmp_path / "paths.md").read_text()
    assert "Cells won (lowest mean RMSE): ahead 1, paper 0 of 1." in text
    assert "| line | 20 | 0.0002 [" in text
    assert "diverged" in text
    assert (tmp_path / "paths.png").stat().st_size > 0


def _from_5_cm_left(ref):
    """Run the default at 20 Hz, TurtleBot3 limits, from rest 5 cm left."""
    q0 = ref(0.0).q + [0.0, 0.05, 0.0]
    ctrl = TSFMPC(h=0.2, lookahead=0.2, period=0.05)
    return run_cell(ctrl, ref, q0[None], rate=20.0, condition="limits", seed=0)


def _late(res, t=5.0):
    late = res.t >= t
    return np.hypot(res.e[late, ..., 0], res.e[late, ..., 1])


@pytest.mark.slow
def test_the_first_script_square_at_20_hz(the_paths):
    """The issue's square: <= 1e-3 m RMSE, <= 5 mm worst, 0 % saturated, no reverse."""
    res, _ = _from_5_cm_left(the_paths["square"])
    d = _late(res)
    assert np.sqrt(np.mean(d**2)) <= 1e-3  # measured 1.4e-4 m
    assert d.max() <= 5e-3  # measured 6.0e-4 m
    assert res.saturated_fraction == 0.0
    assert (res.u[res.t[:-1] < 1.0, 0, 0] >= 0.0).all()


@pytest.mark.slow
@pytest.mark.parametrize("maneuver", MANEUVERS, ids=[m.name for m in MANEUVERS])
def test_the_paper_maneuvers_at_20_hz(maneuver):
    """At h = 0.1, paper pose, 20 Hz: <= 3e-3 m steady RMSE and no warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = simulate(
            TSFMPC(h=0.1, lookahead=0.2, period=0.05),
            maneuver.reference(),
            maneuver.q0,
            t_final=maneuver.t_final,
            dt=0.005,
            record_every=10,
        )
    # measured 1.0e-3 m (maneuver 1) and 6e-5 m (maneuver 2)
    assert summarize(res, t_start=maneuver.t_steady).rmse_position <= 3e-3


@pytest.mark.slow
def test_the_u_turn_at_20_hz_stays_within_a_centimetre(the_paths):
    _, m = _from_5_cm_left(the_paths["U-turn"])
    assert m.worst_cross_track[0] <= 1e-2  # measured 1.2e-5 m
    assert m.saturated == 0.0


@pytest.mark.slow
@pytest.mark.parametrize("path", ["square", "U-turn"])
def test_under_mismatch_at_50_hz_the_compensator_cuts_the_error_3x(the_paths, path):
    """The four 20 % gain pairs (robot i: pair i), steady RMSE after 5 s."""
    ref = the_paths[path]
    q0 = np.repeat(ref(0.0).q[None], 4, 0)
    with_, without = (
        run_cell(c, ref, q0, rate=50.0, condition="mismatch", seed=0)[1].rmse
        for c in (
            TSFMPC(h=0.2, lookahead=0.2, period=0.02),
            TSFMPC(h=0.2, lookahead=0.2, period=0.02, compensator=None),
        )
    )
    # measured 3.14x (U-turn, k_v = 1.2, k_omega = 0.8) to 5.98x
    assert (without / with_ >= 3.0).all(), without / with_
