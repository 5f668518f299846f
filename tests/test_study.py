"""Monte Carlo studies: deterministic, chunk- and executor-independent, tidy."""

import os
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest

from tsfmpc import TSFMPC, TaylorMPC, circle, figure_eight, tracking_error
from tsfmpc.montecarlo import (
    StudyTable,
    monte_carlo,
    poses_from_errors,
    random_initial_errors,
    wilson_interval,
)


def test_wilson_interval_known_values_and_edges():
    assert wilson_interval(8, 10) == pytest.approx((0.4902, 0.9433), abs=1e-4)
    low, high = wilson_interval(0, 50)
    assert low == 0.0
    assert high == pytest.approx(0.0714, abs=1e-4)
    assert wilson_interval(50, 50)[1] == pytest.approx(1.0, abs=1e-15)
    with pytest.raises(ValueError, match="successes"):
        wilson_interval(11, 10)
    with pytest.raises(ValueError, match="trials"):
        wilson_interval(0, 0)


def test_poses_from_errors_inverts_the_tracking_error(rng):
    ref = figure_eight()(0.7).q
    e0 = random_initial_errors(200, rng)
    np.testing.assert_allclose(
        tracking_error(poses_from_errors(ref, e0), ref), e0, atol=1e-12
    )


@pytest.mark.parametrize(
    "ctrl", [TaylorMPC(h=0.1), TSFMPC(h=0.1)], ids=["taylor", "tsfmpc"]
)
def test_a_noisy_table_does_not_depend_on_chunking_or_executor(rng, ctrl):
    """Each robot draws its own noise stream: bit-identical tables."""
    e0 = random_initial_errors(64, rng, (0.5, 0.5, 1.0))
    kwargs = {"t_final": 3.0, "dt": 1e-2, "seed": 3, "measurement_noise": 1e-3}
    tables = [
        monte_carlo(ctrl, circle(), e0, chunk_size=size, **kwargs)
        for size in (1, 7, 64, 1000)
    ]
    with ThreadPoolExecutor(2) as threads:
        tables.append(monte_carlo(ctrl, circle(), e0, executor=threads, **kwargs))
    with ProcessPoolExecutor(2) as pool:
        tables.append(
            monte_carlo(ctrl, circle(), e0, chunk_size=9, executor=pool, **kwargs)
        )
    for other in tables[1:]:
        for name in tables[0].columns:
            np.testing.assert_array_equal(other[name], tables[0][name])
    assert len(tables[0]) == 64
    assert tables[0]["tail_max_error"].std() > 0  # the robots' noise differs


def test_same_seed_same_table_in_process_or_in_a_process_pool(rng):
    e0 = random_initial_errors(40, rng, (0.5, 0.5, 1.0))
    kwargs = {
        "t_final": 3.0,
        "dt": 1e-2,
        "measurement_noise": 1e-3,
        "seed": 11,
        "chunk_size": 10,
    }
    here = monte_carlo(TSFMPC(h=0.1), figure_eight(), e0, **kwargs)
    again = monte_carlo(TSFMPC(h=0.1), figure_eight(), e0, **kwargs)
    with ProcessPoolExecutor(2) as pool:
        there = monte_carlo(TSFMPC(h=0.1), figure_eight(), e0, executor=pool, **kwargs)
    for name in here.columns:
        np.testing.assert_array_equal(here[name], again[name])
        np.testing.assert_array_equal(here[name], there[name])
    other = monte_carlo(TSFMPC(h=0.1), figure_eight(), e0, **{**kwargs, "seed": 12})
    assert not np.array_equal(here["tail_max_error"], other["tail_max_error"])


class BlowsUpAboveTheLine:
    """A controller that diverges for robots starting at y > 0.3."""

    def __init__(self):
        self.law = TaylorMPC(h=0.1)

    def __call__(self, t, q, ref):
        u = np.atleast_2d(self.law(t, q, ref)).copy()
        if t < 0.05:  # a kick at the start sends them beyond the bound
            u[np.atleast_1d(q[..., 1] > 0.3), 0] = 1e6
        return u.reshape(np.shape(q)[:-1] + (2,))


def test_diverging_robots_are_flagged_and_do_not_stop_the_others():
    ref = circle(radius=1.0, speed=1.0)  # starts at (1, 0) heading +y
    # e_x < 0 puts the robot ahead of the reference, at y = -e_x
    e0 = np.array(
        [
            [0.0, 0.0, 0.1],
            [-0.6, 0.0, 0.0],
            [0.0, 0.1, 0.0],
            [-0.8, 0.1, 0.0],
            [0.2, 0.0, 0.0],
        ]
    )
    q0 = poses_from_errors(ref(0.0).q, e0)
    table = monte_carlo(
        BlowsUpAboveTheLine(), ref, e0, t_final=8.0, dt=1e-2, chunk_size=5
    )
    assert len(table) == 5
    expected = q0[:, 1] > 0.3
    assert expected.sum() >= 1  # the test bites
    np.testing.assert_array_equal(table["diverged"], expected)
    assert np.all(table["converged"][~expected])
    assert not np.any(table["converged"][expected])


def test_csv_round_trip_and_summary(tmp_path, rng):
    e0 = random_initial_errors(30, rng, (0.5, 0.5, 1.0))
    table = monte_carlo(
        TaylorMPC(h=0.1),
        circle(),
        e0,
        t_final=3.0,
        dt=1e-2,
        labels={"controller": "TaylorMPC", "case": "a"},
    )
    path = table.to_csv(tmp_path / "runs.csv")
    back = StudyTable.from_csv(path)
    assert back.metadata == table.metadata
    for name in table.columns:
        assert back[name].dtype == table[name].dtype
        np.testing.assert_array_equal(back[name], table[name])
    (row,) = table.summary("tail_max_error", by=("controller",))
    values = table["tail_max_error"]
    assert row["median"] == pytest.approx(np.median(values))
    assert row["p05"] == pytest.approx(np.percentile(values, 5))
    assert row["converged"] == pytest.approx(table["converged"].mean())
    assert row["converged_low"] <= row["converged"] <= row["converged_high"]


def test_bad_study_arguments_raise():
    with pytest.raises(ValueError, match="initial_errors"):
        monte_carlo(TaylorMPC(h=0.1), circle(), [0.0, 0.0, 0.0], t_final=1.0, dt=0.1)
    with pytest.raises(ValueError, match="chunk_size"):
        monte_carlo(
            TaylorMPC(h=0.1),
            circle(),
            np.zeros((2, 3)),
            t_final=1.0,
            dt=0.1,
            chunk_size=0,
        )
    with pytest.raises(ValueError, match="equal length"):
        StudyTable({"a": np.zeros(2), "b": np.zeros(3)})


def test_cli_basin_study_quick(tmp_path, capsys):
    from tsfmpc.cli import main

    assert main(["study", "basin", "--quick", "--quiet", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "basin.csv").exists()
    assert (tmp_path / "basin.png").exists()
    table = StudyTable.from_csv(tmp_path / "basin.csv")
    assert len(table) == 100 * 16
    out = capsys.readouterr().out
    assert "straight line" in out
    # the paper's law leaves e_y on the straight line (C1): no robot converges
    line = (table["reference"] == "straight line") & (
        table["controller"] == "TaylorMPC"
    )
    assert table["converged"][line].mean() < 0.05
    assert table["converged_x_theta"][line].mean() > 0.9


def test_sampling_study_bisection_agrees_with_the_linearized_bound(tmp_path):
    from tsfmpc.controllers import max_stable_ratio
    from tsfmpc.studies import sampling

    table = sampling(tmp_path, quick=True)
    sim = table["source"] == "simulation"
    for variant, omega_h, bound in zip(
        table["variant"][sim], table["omega_h"][sim], table["bound"][sim], strict=True
    ):
        passes = {"plain": 0, "midpoint": 1}[str(variant)]
        theory = max_stable_ratio(float(omega_h), passes=passes)
        # the finite-run criterion lands a little inside the bound (docstring);
        # measured 0.007-0.011 below it
        assert theory - 0.03 < bound <= theory + 0.01, (variant, omega_h, bound)
    assert (tmp_path / "sampling.png").exists()


def test_noise_study_matches_the_heading_theory(tmp_path):
    """Heading std sigma sqrt(a / (2 - a)) (RELIABILITY N1) within 15 %.

    The heading error is AR(1) with correlation time 1/a samples, so the 8
    robots of the quick run give an effective sample size of ~150 at the
    smallest a = 0.02: 15 % is about 3 standard errors there.
    """
    from tsfmpc.studies import noise

    table = noise(tmp_path, quick=True)
    ratio = table["heading_std"] / table["heading_std_theory"]
    assert np.all(np.abs(ratio - 1.0) < 0.15), ratio
    for h in (0.1, 0.25, 0.5, 1.0):
        m = table["h"] == h
        slope = np.polyfit(
            np.log(table["sigma"][m]), np.log(table["rmse_position"][m]), 1
        )[0]
        assert slope == pytest.approx(1.0, abs=0.1)


def test_saturation_study_counts_more_saturation_for_tighter_limits(tmp_path):
    from tsfmpc.studies import saturation

    table = saturation(tmp_path, quick=True)
    for ref in ("circle, omega_r h = 0.1", "figure-eight"):
        for mode in ("scale", "clip"):
            fractions = [
                table["saturated_fraction"][
                    (table["reference"] == ref)
                    & (table["mode"] == mode)
                    & (table["ratio"] == r)
                ].mean()
                for r in (1.1, 1.5, 2.0, 4.0)
            ]
            assert fractions == sorted(fractions, reverse=True), (ref, mode, fractions)
        free = (table["reference"] == ref) & (table["mode"] == "none")
        assert table["saturated_fraction"][free].max() == 0.0
    assert (tmp_path / "saturation.md").read_text().count("|") > 50


def test_a_dask_local_cluster_of_worker_processes_gives_the_same_table(rng):
    """Two worker processes behind a scheduler: the jobs are pickled across."""
    import distributed  # the dask extra, installed by CI

    e0 = random_initial_errors(40, rng, (0.5, 0.5, 1.0))
    kwargs = {
        "t_final": 2.0,
        "dt": 1e-2,
        "seed": 3,
        "chunk_size": 5,
        "measurement_noise": 1e-3,
    }
    here = monte_carlo(TSFMPC(h=0.1), figure_eight(), e0, **kwargs)
    with (
        distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        workers = client.scheduler_info()["workers"]
        assert len(workers) == 2
        pids = set(client.run(os.getpid).values())
        assert len(pids) == 2
        assert os.getpid() not in pids
        there = monte_carlo(
            TSFMPC(h=0.1),
            figure_eight(),
            e0,
            executor=client.get_executor(),
            **kwargs,
        )
    for name in here.columns:
        np.testing.assert_array_equal(here[name], there[name])


def test_mismatch_study_drift_matches_p2_and_nominal_cell_is_the_best(tmp_path):
    from tsfmpc.studies import mismatch

    table = mismatch(tmp_path, quick=True)
    line = (table["panel"] == "asymmetry") & (table["reference"] == "straight line")
    np.testing.assert_allclose(
        table["value"][line], table["theory"][line], rtol=0.01, atol=1e-6
    )
    grid = table["panel"] == "radius-track"
    for case in dict.fromkeys(table["reference"][grid].tolist()):
        m = grid & (table["reference"] == case)
        nominal = m & (table["radius_ratio"] == 1.0) & (table["track_ratio"] == 1.0)
        assert table["value"][nominal][0] == table["value"][m].min(), case
    assert (tmp_path / "mismatch.png").exists()


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # inside Ray itself
@pytest.mark.filterwarnings("ignore::ResourceWarning")
def test_a_local_ray_instance_gives_the_same_table(rng):
    """Ray (the ray extra, installed by CI) started by the executor, then stopped."""
    import ray

    from tsfmpc.executors import RayExecutor

    e0 = random_initial_errors(30, rng, (0.5, 0.5, 1.0))
    kwargs = {
        "t_final": 2.0,
        "dt": 1e-2,
        "seed": 5,
        "chunk_size": 6,
        "measurement_noise": 1e-3,
    }
    here = monte_carlo(TSFMPC(h=0.1), figure_eight(), e0, **kwargs)
    assert not ray.is_initialized()
    with RayExecutor(num_cpus=2, address="local") as executor:
        there = monte_carlo(
            TSFMPC(h=0.1), figure_eight(), e0, executor=executor, **kwargs
        )
        workers = {n["NodeID"] for n in ray.nodes() if n["Alive"]}
        assert len(workers) == 1  # one local node, its worker processes
    assert not ray.is_initialized()
    for name in here.columns:
        np.testing.assert_array_equal(here[name], there[name])


def test_the_command_line_runs_a_study_on_a_dask_scheduler(tmp_path):
    """`tsfmpc study NAME --scheduler ADDRESS`: the table of `--workers 1`."""
    import distributed

    from tsfmpc.cli import main

    common = ["study", "saturation", "--quick", "--quiet"]  # --quick: 50 robots
    assert main([*common, "--workers", "1", "--out", str(tmp_path / "serial")]) == 0
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        address = cluster.scheduler_address
        out = str(tmp_path / "cluster")
        assert main([*common, "--scheduler", address, "--out", out]) == 0
    serial = (tmp_path / "serial" / "saturation.csv").read_bytes()
    assert (tmp_path / "cluster" / "saturation.csv").read_bytes() == serial
