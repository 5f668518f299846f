"""Nothing lost: atomic saves, output folders complete or recognisably not."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from tsfmpc import SimulationResult, TaylorMPC, circle, simulate
from tsfmpc._outputs import MANIFEST, StagedFolder, read_manifest
from tsfmpc.montecarlo import StudyTable


def big_result(n_robots=2000):
    ref = circle()
    q0 = ref(0.0).q + np.zeros((n_robots, 3))
    return simulate(TaylorMPC(h=0.5), ref, q0, t_final=2.0, dt=0.01)


def test_a_save_killed_midway_leaves_the_good_file_intact(tmp_path, kill_while_running):
    good = big_result(10)
    target = good.save(tmp_path / "run.npz")
    # the writer signals once it is inside np.savez (the temporary file is open)
    code = f"""
        import pathlib, numpy as np
        import tsfmpc.simulation.result as result
        from tsfmpc import SimulationResult, TaylorMPC, circle, simulate
        savez = np.savez
        def slow_savez(f, **arrays):
            pathlib.Path({str(tmp_path / "writing")!r}).touch()
            savez(f, **arrays)
            import time; time.sleep(60)
        result.np.savez = slow_savez
        ref = circle()
        res = simulate(TaylorMPC(h=0.5), ref, ref(0.0).q + np.zeros((4000, 3)),
                       t_final=2.0, dt=0.01)
        res.save({str(target)!r})
    """
    kill_while_running(code, tmp_path / "writing")
    back = SimulationResult.load(target)
    np.testing.assert_array_equal(back.q, good.q)
    assert back.metadata == good.metadata


def test_to_csv_killed_midway_leaves_the_good_table_intact(
    tmp_path, kill_while_running
):
    good = StudyTable({"robot": np.arange(3), "x": np.array([0.1, 0.2, 0.3])}, {"n": 3})
    target = good.to_csv(tmp_path / "t.csv")
    code = f"""
        import pathlib, numpy as np
        import tsfmpc._atomic as atomic
        from tsfmpc.montecarlo import StudyTable
        replace = atomic.os.replace
        def stalled(src, dst):
            pathlib.Path({str(tmp_path / "writing")!r}).touch()
            import time; time.sleep(60)
        atomic.os.replace = stalled
        n = 200_000
        StudyTable({{"robot": np.arange(n), "x": np.ones(n)}}, {{"n": n}}).to_csv(
            {str(target)!r})
    """
    kill_while_running(code, tmp_path / "writing")
    back = StudyTable.from_csv(target)
    np.testing.assert_array_equal(back["x"], good["x"])
    assert back.metadata == {"n": 3}


def test_a_table_and_metadata_from_different_writes_are_refused(tmp_path):
    a = StudyTable({"x": np.array([1.0, 2.0])}, {"run": "a"})
    b = StudyTable({"x": np.array([3.0, 4.0])}, {"run": "b"})
    path = a.to_csv(tmp_path / "t.csv")
    meta_a = (tmp_path / "t.json").read_text()
    b.to_csv(path)
    (tmp_path / "t.json").write_text(meta_a)  # as if killed between the two files
    with pytest.raises(ValueError, match="does not match its metadata"):
        StudyTable.from_csv(path)


def test_table_paths_and_metadata_are_checked_before_writing(tmp_path):
    table = StudyTable({"x": np.array([1.0])}, {"ok": 1})
    with pytest.raises(ValueError, match=r"must end in \.csv"):
        table.to_csv(tmp_path / "t.json")
    table.to_csv(tmp_path / "t.CSV")  # any case
    bad = StudyTable({"x": np.array([2.0])}, {"not json": object()})
    with pytest.raises(ValueError, match="JSON-serializable"):
        bad.to_csv(tmp_path / "t.CSV")
    assert StudyTable.from_csv(tmp_path / "t.CSV").metadata == {"ok": 1}


def test_a_result_saved_into_a_folder_name_is_refused(tmp_path):
    res = big_result(2)
    (tmp_path / "d.npz").mkdir()
    with pytest.raises(IsADirectoryError, match="must be a file"):
        res.save(tmp_path / "d.npz")
    assert res.save(tmp_path / "r.NPZ").name == "r.NPZ"


def test_staged_folder_refuses_a_folder_it_did_not_write(tmp_path):
    (tmp_path / "mine.txt").write_text("a user's file")
    with pytest.raises(FileExistsError, match="not empty"):
        StagedFolder(tmp_path, {"a": 1}, overwrite=False)
    assert (tmp_path / "mine.txt").read_text() == "a user's file"


def test_staged_folder_resumes_and_commits(tmp_path):
    out = tmp_path / "out"
    first = StagedFolder(out, {"a": 1}, overwrite=False)
    first.path("one.txt").write_text("1")
    first.record("one", ["one.txt"], {"value": 1})
    del first  # interrupted: nothing in `out`
    assert not out.exists()
    again = StagedFolder(out, {"a": 1}, overwrite=False)
    assert again.finished("one") == {"value": 1}
    again.path("two.txt").write_text("2")
    again.commit(["one.txt", "two.txt"])
    manifest = read_manifest(out / MANIFEST)
    assert manifest["configuration"] == {"a": 1}
    assert set(manifest["files"]) == {"one.txt", "two.txt"}
    assert not (tmp_path / ".out.partial").exists()
    # another configuration does not resume, and must ask to replace
    with pytest.raises(FileExistsError, match=r"a: 1 -> 2"):
        StagedFolder(out, {"a": 2}, overwrite=False)
    other = StagedFolder(out, {"a": 2}, overwrite=True)
    assert other.finished("one") is None


def test_a_corrupted_file_makes_the_manifest_incomplete(tmp_path):
    out = tmp_path / "out"
    staged = StagedFolder(out, {"a": 1}, overwrite=False)
    staged.path("one.txt").write_text("1")
    staged.commit(["one.txt"])
    assert read_manifest(out / MANIFEST) is not None
    (out / "one.txt").write_text("changed")
    assert read_manifest(out / MANIFEST) is None


def run_cli(*args):
    return subprocess.Popen(
        [sys.executable, "-m", "tsfmpc", "reproduce", "--quick", *map(str, args)],
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
    )


@pytest.mark.slow
def test_sigint_during_reproduce_keeps_the_old_folder_and_the_rerun_finishes(tmp_path):
    out = tmp_path / "results"
    first = run_cli("--out", out)
    first.communicate(timeout=300)
    assert first.returncode == 0
    before = read_manifest(out / MANIFEST)
    assert before is not None
    files = {p.name: p.read_bytes() for p in out.iterdir()}

    proc = run_cli("--out", out, "--h", "0.2", "--overwrite")
    for line in proc.stderr:  # wait until maneuver 1 is done and saved
        if "] maneuver2: " in line:
            proc.send_signal(signal.SIGINT)
            break
    proc.communicate(timeout=120)
    assert proc.returncode != 0
    # the old folder is intact, byte for byte, and still the complete one
    assert {p.name: p.read_bytes() for p in out.iterdir()} == files
    assert read_manifest(out / MANIFEST) == before
    staging = tmp_path / ".results.partial"
    assert not (staging / MANIFEST).exists()  # nothing new passes as complete
    journal = json.loads((staging / ".journal.json").read_text())
    assert list(journal["steps"]) == ["maneuver1"]

    rerun = run_cli("--out", out, "--h", "0.2", "--overwrite")
    _, err = rerun.communicate(timeout=300)
    assert rerun.returncode == 0, err
    assert "maneuver1: done before, kept" in err
    after = read_manifest(out / MANIFEST)
    assert after["configuration"]["h"] == 0.2
    assert not staging.exists()
    assert os.listdir(tmp_path) == ["results"]


def tampered(tmp_path, res, **changes):
    """Save `res` with some of its stored entries replaced."""
    path = res.save(tmp_path / "good.npz")
    with np.load(path) as data:
        stored = {k: data[k] for k in data.files}
    info = json.loads(str(stored["info"]))
    for key, value in changes.items():
        if key in info:
            info[key] = value
        else:
            stored[key] = value
    stored["info"] = np.array(json.dumps(info))
    bad = tmp_path / "bad.npz"
    np.savez(bad, **stored)
    return bad


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"format": "tsfmpc.SimulationResult/99"}, "newer tsfmpc"),
        ({"format": "something else/1"}, "unknown file format"),
        ({"success": "no"}, "success"),
        ({"status": "FINE"}, "malformed"),
        ({"metadata": [1, 2]}, "metadata"),
        ({"u": np.zeros((3, 2))}, r"`u` must have shape"),
        ({"q_ref": np.zeros((5, 3), dtype=np.float32)}, "float64"),
    ],
)
def test_load_checks_what_it_reads(tmp_path, changes, match):
    res = simulate(TaylorMPC(h=0.5), circle(), circle()(0.0).q, t_final=1.0, dt=0.1)
    with pytest.raises(ValueError, match=match):
        SimulationResult.load(tampered(tmp_path, res, **changes))


def test_load_names_a_file_of_another_kind(tmp_path):
    text = tmp_path / "notes.npz"
    text.write_text("not an archive")
    with pytest.raises(ValueError, match="is not a saved SimulationResult"):
        SimulationResult.load(text)
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    with pytest.raises(ValueError, match="is not a saved SimulationResult"):
        SimulationResult.load(other)


def test_a_study_refuses_to_replace_one_made_with_other_settings(tmp_path, capsys):
    from tsfmpc.cli import main

    assert (
        main(["study", "sampling", "--quick", "--quiet", "--out", str(tmp_path)]) == 0
    )
    manifest = read_manifest(tmp_path / "sampling.manifest.json")
    assert manifest is not None
    assert set(manifest["files"]) == {
        f"sampling.{suffix}" for suffix in ("csv", "json", "png", "md")
    }
    before = (tmp_path / "sampling.csv").read_bytes()
    assert main(["study", "sampling", "--quiet", "--out", str(tmp_path)]) == 2
    assert "quick: True -> False" in capsys.readouterr().err
    assert (tmp_path / "sampling.csv").read_bytes() == before


@pytest.mark.parametrize("dies", ["before the commit", "after the commit"])
def test_a_table_and_its_metadata_are_one_unit(tmp_path, monkeypatch, dies):
    import tsfmpc.montecarlo as mc

    old = StudyTable({"x": np.array([1.0, 2.0])}, {"run": "old"})
    new = StudyTable({"x": np.array([3.0, 4.0, 5.0])}, {"run": "new"})
    path = old.to_csv(tmp_path / "t.csv")

    def killed(*args, **kwargs):
        raise KeyboardInterrupt  # the process stops here

    if dies == "before the commit":  # the JSON is never replaced
        monkeypatch.setattr(mc, "write_text", killed)
    else:  # renames: the pending CSV, the JSON (the commit), then the CSV: killed
        replace, calls = mc.os.replace, []

        def third_killed(*args, **kwargs):
            calls.append(args)
            if len(calls) == 3:
                raise KeyboardInterrupt
            return replace(*args, **kwargs)

        monkeypatch.setattr(mc.os, "replace", third_killed)
    with pytest.raises(KeyboardInterrupt):
        new.to_csv(path)
    monkeypatch.undo()
    back = StudyTable.from_csv(path)
    expected = old if dies == "before the commit" else new
    assert back.metadata == expected.metadata
    np.testing.assert_array_equal(back["x"], expected["x"])
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_monte_carlo_resumes_from_its_checkpoint_bit_for_bit(tmp_path):
    from tsfmpc.montecarlo import monte_carlo, random_initial_errors

    e0 = random_initial_errors(30, 4, (0.5, 0.5, 1.0))
    kw = {"t_final": 2.0, "dt": 0.01, "measurement_noise": 1e-3, "seed": 2}
    whole = monte_carlo(TaylorMPC(h=0.5), circle(), e0, chunk_size=7, **kw)
    folder = tmp_path / "chunks"
    first = monte_carlo(
        TaylorMPC(h=0.5), circle(), e0, chunk_size=7, checkpoint=folder, **kw
    )
    for chunk in sorted(folder.glob("*/chunk-*.npz"))[2:]:
        chunk.unlink()  # as if killed after two chunks
    seen = []
    again = monte_carlo(
        TaylorMPC(h=0.5), circle(), e0, chunk_size=7, checkpoint=folder,
        progress=seen.append, **kw,
    )  # fmt: skip
    assert len(seen) == 3  # the three missing chunks only
    for name in whole.columns:
        np.testing.assert_array_equal(first[name], whole[name])
        np.testing.assert_array_equal(again[name], whole[name])
    # another configuration (a controller parameter, the noise) keeps its chunks
    # apart: nothing is reused, nothing is mixed
    for changed, other in (
        ({}, TaylorMPC(h=0.4)),
        ({"measurement_noise": 2e-3}, TaylorMPC(h=0.5)),
    ):
        seen.clear()
        monte_carlo(
            other, circle(), e0, chunk_size=7, checkpoint=folder,
            progress=seen.append, **{**kw, **changed},
        )  # fmt: skip
        assert len(seen) == 5
    assert len(list(folder.iterdir())) == 3


@pytest.mark.slow
def test_a_study_killed_midway_resumes_to_the_same_table(tmp_path):
    def study(out):
        return subprocess.Popen(
            [sys.executable, "-m", "tsfmpc", "study", "basin", "--quick", "--quiet",
             "--out", str(out)],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True,  # the study and its pool's workers: one group
        )  # fmt: skip

    whole = tmp_path / "whole"
    assert study(whole).wait(timeout=300) == 0
    out = tmp_path / "killed"
    proc = study(out)
    partial = out / ".basin.partial"
    deadline = time.monotonic() + 120
    while len(list(partial.glob("*/*/chunk-*.npz"))) < 3:
        assert proc.poll() is None, "the study ended before it was killed"
        assert time.monotonic() < deadline
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)  # the whole job, workers included
    proc.wait(timeout=30)
    assert read_manifest(out / "basin.manifest.json") is None  # not complete
    kept = len(list(partial.glob("*/*/chunk-*.npz")))
    assert kept >= 3
    assert study(out).wait(timeout=300) == 0
    assert (out / "basin.csv").read_bytes() == (whole / "basin.csv").read_bytes()
    assert read_manifest(out / "basin.manifest.json") is not None
    assert not partial.exists()


def test_progress_draws_a_bar_on_a_terminal_and_lines_elsewhere():
    import io

    from tsfmpc._progress import ProgressReporter, format_bar

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    tty = Terminal()
    report = ProgressReporter(tty)
    for k in range(1, 5):
        report(f"chunk {k}/4 done")
    report("writing the report")
    text = tty.getvalue()
    assert "\r" in text
    assert "[########################] 4/4 chunk done" in text
    assert text.rstrip().endswith("[tsfmpc] writing the report")
    log = io.StringIO()
    plain = ProgressReporter(log)
    plain("chunk 1/4 done")
    assert log.getvalue() == "[tsfmpc] chunk 1/4 done\n"
    quiet = io.StringIO()
    ProgressReporter(quiet, enabled=False)("chunk 1/4 done")
    assert quiet.getvalue() == ""
    line = format_bar("chunks", 10, 40, 5.0)
    assert "10/40 chunks, 2/s, 15 s left" in line


def test_outputs_are_readable_as_open_would_make_them(tmp_path):
    import stat

    res = big_result(2)
    path = res.save(tmp_path / "r.npz")
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask
    path.chmod(0o640)  # a replaced file keeps its mode
    res.save(path)
    assert stat.S_IMODE(path.stat().st_mode) == 0o640


@pytest.mark.parametrize("name", ["noise", "sampling", "mismatch"])
def test_a_study_of_plain_runs_resumes_them(tmp_path, monkeypatch, name):
    """Interrupted at its report, the study's runs are kept; the rerun reuses them."""
    import tsfmpc.studies._report as report
    from tsfmpc.studies import STUDIES

    run = STUDIES[name].run
    whole = run(tmp_path / "whole", quick=True)
    out = tmp_path / "interrupted"

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(report, "save_figure", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run(out, quick=True)
    monkeypatch.undo()
    assert read_manifest(out / f"{name}.manifest.json") is None
    kept = list((out / f".{name}.partial" / "runs").glob("*.npz"))
    assert kept
    calls = []
    simulate = report.simulate
    monkeypatch.setattr(
        report, "simulate", lambda *a, **k: calls.append(1) or simulate(*a, **k)
    )
    again = run(out, quick=True)
    assert calls == []  # every run came from the interrupted attempt
    for column in whole.columns:
        np.testing.assert_array_equal(again[column], whole[column])
    assert not (out / f".{name}.partial").exists()


def test_a_swap_killed_between_its_renames_is_finished_or_undone(tmp_path):
    out = tmp_path / "out"
    first = StagedFolder(out, {"a": 1}, overwrite=False)
    first.path("one.txt").write_text("1")
    first.commit(["one.txt"])
    # killed after `out` became `.out.old`, before the new run took its place
    second = StagedFolder(out, {"a": 2}, overwrite=True)
    second.path("one.txt").write_text("2")
    second.commit(["one.txt"])
    out.rename(tmp_path / ".out.partial")
    (tmp_path / ".out.partial" / ".journal.json").write_text("{}")
    first_again = tmp_path / ".out.old"
    first_again.mkdir()
    (first_again / "one.txt").write_text("1")
    # the next run finds the complete new run and finishes the swap
    StagedFolder(out, {"a": 2}, overwrite=False)
    assert read_manifest(out / MANIFEST)["configuration"] == {"a": 2}
    assert not first_again.exists()


def test_overwrite_never_replaces_what_tsfmpc_did_not_write(tmp_path):
    thesis = tmp_path / "thesis"
    thesis.mkdir()
    (thesis / "chapter1.tex").write_text("months of work")
    with pytest.raises(FileExistsError, match="not empty"):
        StagedFolder(thesis, {"a": 1}, overwrite=True)
    out = tmp_path / "out"
    staged = StagedFolder(out, {"a": 1}, overwrite=False)
    staged.path("one.txt").write_text("1")
    staged.commit(["one.txt"])
    (out / "notes.md").write_text("a user's notes")
    with pytest.raises(FileExistsError, match=r"notes\.md"):
        StagedFolder(out, {"a": 1}, overwrite=True)
    assert (out / "notes.md").exists()
    assert (thesis / "chapter1.tex").read_text() == "months of work"
