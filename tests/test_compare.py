"""``tsfmpc study compare --quick``: the comparison's files, grid and intervals."""

import importlib
import json

import numpy as np
import pytest

from tsfmpc.cli import main
from tsfmpc.montecarlo import StudyTable, mean_interval
from tsfmpc.studies.compare import CONTROLLERS, NMPC_RATES, cell_summary


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    assert main(["study", "compare", "--quick", "--out", str(out), "--quiet"]) == 0
    return out


def test_quick_mode_writes_the_tidy_table_the_summary_and_the_figure(quick):
    for name in ("compare.csv", "compare.json", "compare.md", "compare.png"):
        assert (quick / name).stat().st_size > 0
    assert (quick / "compare.manifest.json").exists()
    table = StudyTable.from_csv(quick / "compare.csv")
    n = table.metadata["n"]
    cells = len(table) // n
    # figure-eight and line x 50, 20 Hz x nominal, noise x every controller
    # (MPPI at 20 Hz only)
    assert cells == 2 * 2 * (2 * len(CONTROLLERS) - 1)
    assert set(table["controller"].tolist()) == set(CONTROLLERS)
    assert set(table["rate_hz"].tolist()) == set(NMPC_RATES)


def test_the_nmpc_runs_beside_the_taylor_family_on_the_same_cells(quick):
    table = StudyTable.from_csv(quick / "compare.csv")
    nmpc = table["controller"] == "NMPC"
    assert nmpc.any()
    assert (table["fallback_fraction"][nmpc] == 0.0).all()  # every solve solved
    # the NMPC's solves take milliseconds, the closed-form laws' calls do not
    taylor = table["controller"] == "TaylorMPC(period)"
    assert (
        table["compute_median_us"][nmpc].min()
        > table["compute_median_us"][taylor].max()
    )
    # on the figure-eight at 20 Hz both sampled designs track to millimetres
    for ctrl in ("NMPC", "TS-FMPC(period)"):
        m = (
            (table["controller"] == ctrl)
            & (table["reference"] == "figure-eight")
            & (table["rate_hz"] == 20)
        )
        assert table["rmse"][m].max() < 1e-2


def test_nav2s_followers_run_on_the_same_cells(quick):
    """RPP at every rate, MPPI at 20 Hz only; both stay finite on every robot."""
    table = StudyTable.from_csv(quick / "compare.csv")
    for ctrl, rates in (("RPP", set(NMPC_RATES)), ("MPPI", {20})):
        mine = table["controller"] == ctrl
        assert set(table["rate_hz"][mine].tolist()) == rates, ctrl
        assert table["converged"][mine].all(), ctrl
        assert np.isfinite(table["rmse"][mine]).all(), ctrl


def test_the_path_is_never_further_than_the_clock_says(quick):
    """Steady RMS distance to the path <= the steady RMS distance to the clock's point.

    The timed point lies on the path (to the 5 cm polyline's sagitta, below
    1 mm on these references), so no robot is further from the path than
    from it, sample by sample.
    """
    table = StudyTable.from_csv(quick / "compare.csv")
    ok = table["converged"].astype(bool)
    assert np.isfinite(table["path_distance"][ok]).all()
    # sample by sample, so for the RMS over the same window too
    assert (table["path_distance"][ok] <= table["rmse"][ok] + 1e-3).all()


def test_the_summary_holds_each_cells_mean_inside_its_interval(quick):
    table = StudyTable.from_csv(quick / "compare.csv")
    summary = StudyTable.from_csv(quick / "compare_summary.csv")
    again = cell_summary(table)
    np.testing.assert_array_equal(summary["rmse"], again["rmse"])
    finite = np.isfinite(summary["rmse"])
    assert (summary["rmse_low"][finite] <= summary["rmse"][finite]).all()
    assert (summary["rmse"][finite] <= summary["rmse_high"][finite]).all()
    first = (
        (table["reference"] == summary["reference"][0])
        & (table["rate_hz"] == summary["rate_hz"][0])
        & (table["condition"] == summary["condition"][0])
        & (table["controller"] == summary["controller"][0])
    )
    assert summary["rmse"][0] == pytest.approx(table["rmse"][first].mean())
    text = (quick / "compare.md").read_text()
    assert "NMPC" in text
    assert "95 %" in text


def test_mean_interval_is_the_student_t_interval():
    # n = 4, s = 1.2910, t_{0.975, 3} = 3.1824: half-width 2.0543
    mean, low, high = mean_interval([1.0, 2.0, 3.0, 4.0])
    assert (mean, low, high) == pytest.approx((2.5, 0.4457, 4.5543), abs=1e-4)
    assert mean_interval([1.0, np.inf])[1:] == (np.inf, np.inf)
    with pytest.raises(ValueError, match="at least 2"):
        mean_interval([1.0])


def test_the_report_redraws_from_the_saved_table_and_no_partial_is_left(
    quick, tmp_path
):
    from tsfmpc.studies.compare import write_compare_report

    assert not (quick / ".compare.partial").exists()
    write_compare_report(tmp_path, StudyTable.from_csv(quick / "compare.csv"))
    assert (tmp_path / "compare.md").read_text() == (quick / "compare.md").read_text()


def test_an_interrupted_comparison_resumes_its_finished_cells(tmp_path):
    study = importlib.import_module("tsfmpc.studies.compare")  # not the function

    calls = []

    def stop_after_three(message):
        calls.append(message)
        if len(calls) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        study.compare(tmp_path, quick=True, progress=stop_after_three)
    kept = list((tmp_path / ".compare.partial").glob("*.npz"))
    assert len(kept) == 3
    messages = []
    table = study.compare(tmp_path, quick=True, progress=messages.append)
    assert messages[0] == "compare: 3 cells done before, kept"
    cells = 2 * 2 * (2 * len(CONTROLLERS) - 1)
    assert messages[1] == f"compare: 4/{cells} cells"
    assert len(table) == cells * 3


def test_the_docs_carry_the_committed_comparison():
    """docs/studies/compare.md is `tsfmpc study compare --out docs/studies`."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    committed = (root / "docs" / "studies" / "compare.md").read_text().strip()
    assert committed in (root / "docs" / "comparison.md").read_text()
    assert "20 seeds per cell" in committed
    meta = json.loads((root / "docs" / "studies" / "compare.json").read_text())
    assert meta["metadata"]["n"] == 20
    assert not meta["metadata"]["quick"]
