"""``tsfmpc study nav2 --quick``: its files, its grid, and the followers' success."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tsfmpc.cli import main
from tsfmpc.montecarlo import StudyTable
from tsfmpc.studies.nav2 import CONTROLLERS, SCENARIOS, HeldAtEnd, nav2_summary


@pytest.fixture(scope="module")
def quick(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("nav2")
    assert main(["study", "nav2", "--quick", "--out", str(out), "--quiet"]) == 0
    return out


@pytest.mark.slow
def test_quick_mode_writes_the_table_the_summary_and_the_figure(quick: Path) -> None:
    """Every controller on the U-turn and straight (20 Hz), the U-turn on physics."""
    for name in ("nav2.csv", "nav2.json", "nav2.md", "nav2.png", "nav2_summary.csv"):
        assert (quick / name).stat().st_size > 0
    assert (quick / "nav2.manifest.json").exists()
    table = StudyTable.from_csv(quick / "nav2.csv")
    n = table.metadata["n"]
    assert len(table) // n == 3 * len(CONTROLLERS)
    assert set(table["controller"].tolist()) == set(CONTROLLERS)
    assert set(table["condition"].tolist()) == {"nominal", "physics"}


@pytest.mark.slow
def test_the_followers_complete_and_rpp_converges_on_the_straight(quick: Path) -> None:
    """No strawman: RPP and MPPI reach the goal (physics too); RPP's offset dies out."""
    table = StudyTable.from_csv(quick / "nav2.csv")
    for ctrl in ("RPP", "MPPI"):
        mine = table["controller"] == ctrl
        assert table["success"][mine].all(), ctrl
    straight = (table["controller"] == "RPP") & (table["scenario"] == "straight-offset")
    # started 0.3 m aside; on the second half of the path within 1 cm
    assert (table["max_cross_track"][straight] > 0.25).all()
    assert (table["late_max_cross_track"][straight] < 0.01).all()
    summary = nav2_summary(table)
    for i in range(len(summary)):
        if np.isfinite(summary["max_cross_track"][i]):
            low, high = (
                summary["max_cross_track_low"][i],
                summary["max_cross_track_high"][i],
            )
            assert low <= summary["max_cross_track"][i] <= high


def test_the_scenarios_are_held_at_their_end() -> None:
    """Past t_max the reference stands at its end pose, at rest."""
    for name, scenario in SCENARIOS.items():
        ref = scenario.build()
        held = HeldAtEnd(ref)
        late = held(np.array([ref.t_max, ref.t_max + 5.0]))
        np.testing.assert_allclose(late.q[1], late.q[0], atol=1e-12, err_msg=name)
        assert late.v[1] == 0.0
        assert late.omega[1] == 0.0
        assert abs(float(ref(ref.t_max).v)) < 1e-9, name  # planned to stop there


def test_the_docs_carry_the_committed_study() -> None:
    """docs/studies/nav2.md is `tsfmpc study nav2 --out docs/studies`, 20 seeds."""
    root = Path(__file__).resolve().parents[1]
    committed = (root / "docs" / "studies" / "nav2.md").read_text()
    assert "20 seeds per cell" in committed
    meta = json.loads((root / "docs" / "studies" / "nav2.json").read_text())
    assert meta["metadata"]["n"] == 20
    assert not meta["metadata"]["quick"]
