"""`tsfmpc reproduce`: every promised file, numbers within the declared bounds."""

import csv
import json

import pytest

from tsfmpc.cli import main
from tsfmpc.paper import BOUNDS, CONTROLLERS, MANEUVERS, expected_files


@pytest.fixture
def quick_run(quick_reproduction):
    return quick_reproduction


def check_run(out, mode):
    for name in expected_files():
        assert (out / name).stat().st_size > 0, name
    table = json.loads((out / "table1.json").read_text())
    assert table["metadata"]["mode"] == mode
    pairs = {(r["maneuver"], r["controller"]) for r in table["rows"]}
    assert pairs == {(m.name, c) for m in MANEUVERS for c in CONTROLLERS}
    for row in table["rows"]:
        bound = BOUNDS[mode][row["maneuver"]][row["controller"]]
        assert row["rmse_position_m"] <= bound, row
    assert all(check["ok"] for check in table["bounds"])
    with (out / "table1.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(table["rows"])
    for from_csv, from_json in zip(rows, table["rows"], strict=True):
        assert float(from_csv["rmse_position_m"]) == from_json["rmse_position_m"]
        assert from_csv["seed"] == str(table["metadata"]["seed"])
    return table


def test_quick_run_writes_every_file_within_its_bounds(quick_run):
    table = check_run(quick_run, "quick")
    summary = (quick_run / "summary.md").read_text()
    for name in expected_files():
        if name.endswith(".png"):
            assert f"]({name})" in summary, f"summary.md does not link {name}"
    assert "Bounds (quick): all met." in summary
    assert table["metadata"]["version"]


def test_figures_carry_the_run_metadata(quick_run):
    from PIL import Image

    info = Image.open(quick_run / "fig5_maneuver1_path.png").text
    assert info["Software"].startswith("tsfmpc ")
    assert json.loads(info["Description"])["seed"] == 2022


def test_same_seed_gives_identical_numbers(quick_run, tmp_path):
    assert main(["reproduce", "--quick", "--quiet", "--out", str(tmp_path)]) == 0
    for name in ("table1.json", "table1.csv", "table1.md"):
        assert (tmp_path / name).read_text() == (quick_run / name).read_text()


@pytest.mark.slow
def test_full_run_meets_the_bounds_it_declares(tmp_path):
    """The README's main command (about 35 s); deselect with -m 'not slow'."""
    assert main(["reproduce", "--quiet", "--out", str(tmp_path)]) == 0
    check_run(tmp_path, "full")


def test_committed_results_are_the_readme_table_and_meet_the_bounds():
    """docs/results is `tsfmpc reproduce --out docs/results`; the README quotes it."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    results = root / "docs" / "results"
    table_md = (results / "table1.md").read_text().strip()
    assert table_md in (root / "README.md").read_text()
    assert table_md in (root / "docs" / "reproduction.md").read_text()
    table = json.loads((results / "table1.json").read_text())
    assert table["metadata"]["mode"] == "full"
    for row in table["rows"]:
        assert (
            row["rmse_position_m"] <= BOUNDS["full"][row["maneuver"]][row["controller"]]
        )
    for name in expected_files():
        assert (results / name).exists(), name


def test_the_intervals_over_seeds_are_in_the_readme_and_the_docs(quick_run):
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    seeds_md = (root / "docs" / "results" / "table1_seeds.md").read_text().strip()
    for page in ("README.md", "docs/reproduction.md", "docs/comparison.md"):
        assert seeds_md in (root / page).read_text(), page
    table = json.loads((quick_run / "table1.json").read_text())
    for row in table["seed_intervals"]:
        assert row["n_seeds"] == 20
        assert row["low_m"] <= row["mean_m"] <= row["high_m"]
        assert row["min_m"] <= row["mean_m"] <= row["max_m"]
    with (quick_run / "table1_seeds.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 20 * len(table["seed_intervals"])
    assert {int(r["seed"]) for r in rows} == set(range(2023, 2043))
