"""Nothing lost: atomic saves, output folders complete or recognisably not."""

import json
import os
import re
import shutil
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
        # Ctrl-C's default action, as a terminal's job has it: a suite started as
        # a background job (no job control) inherits SIGINT ignored, and its
        # child would ignore the test's SIGINT and finish (as in test_cli.py)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


@pytest.mark.slow
def test_sigint_during_reproduce_keeps_the_old_folder_and_the_rerun_finishes(
    tmp_path, quick_reproduction
):
    out = tmp_path / "results"
    shutil.copytree(quick_reproduction, out)  # a complete folder, as run_cli("--out")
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


# --- safe outputs: what may be replaced (issue 21, item 4) --------------------

T0 = 1_700_000_000_000_000_000  # ns


def small_bag(out, offset=0.0, **kwargs):
    """Write a bag as tsfmpc does: a 2 s timed path and its odometry."""
    from tsfmpc import bags

    t = np.linspace(0.0, 2.0, 21)
    q = np.column_stack((0.1 * t + offset, 0 * t, 0 * t))
    stamps = T0 + np.round(t * 1e9).astype(np.int64)
    return bags.write_bag(
        out,
        path=bags.StampedPoses(stamps, q, "odom"),
        odometry=bags.StampedPoses(stamps, q, "odom"),
        **kwargs,
    )


def bag_path_x(out):
    from tsfmpc import bags

    return bags.read_bag(out, odom_topic=None, cmd_topic=None).path.poses[0, 0]


def snapshot(folder):
    """Return every entry under `folder`: mode and bytes (no FIFO is read)."""
    import stat

    seen = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            path = os.path.join(root, name)
            mode = os.lstat(path).st_mode
            if stat.S_ISREG(mode):
                with open(path, "rb") as f:
                    value = f.read()
            elif stat.S_ISLNK(mode):
                value = os.readlink(path)
            else:
                value = None
            seen[os.path.relpath(path, folder)] = (mode, value)
    return seen


def make_target(parent, what, name):
    """Make what must survive at `parent/name`: a user's, or special."""
    target = parent / name
    if what == "fifo":  # a stand-in for a device: never the real /dev/null
        os.mkfifo(target)
    elif what == "user folder":
        target.mkdir()
        (target / "thesis.tex").write_text("months of work")
    elif what == "user file":
        target.write_text("a user's notes")
    elif what == "link to a user file":
        outside = parent.parent / "outside.txt"
        outside.write_text("a file the link points to")
        target.symlink_to(outside)
    return target


def cli(*argv):
    from tsfmpc.cli import main

    return main([str(a) for a in argv])


SIMULATE = ("simulate", "--t-final", "0.04", "--dt", "0.01", "--controller", "lqr")
WRITERS = {  # each writer, as asked to replace `target`; its file's suffix
    "write_bag": (".bag", lambda p: small_bag(p, overwrite=True)),
    "reproduce's folder": ("", lambda p: StagedFolder(p, {"a": 1}, overwrite=True)),
    "simulate --out": ("", lambda p: cli(*SIMULATE, "--out", p, "--overwrite")),
    "simulate --animate": (
        ".gif",
        lambda p: cli(*SIMULATE, "--animate", p, "--overwrite"),
    ),
    "SimulationResult.save": (".npz", lambda p: big_result(1).save(p)),
    "StudyTable.to_csv": (
        ".csv",
        lambda p: StudyTable({"x": np.arange(2.0)}, {}).to_csv(p),
    ),
    "animate": (
        ".gif",
        lambda p: __import__("tsfmpc.plotting").plotting.animate(
            big_result(1), p, frames=2
        ),
    ),
}


@pytest.mark.parametrize(
    "what", ["fifo", "user folder", "user file", "link to a user file"]
)
@pytest.mark.parametrize("writer", list(WRITERS))
def test_overwrite_never_replaces_a_users_or_a_special_file(tmp_path, writer, what):
    """As root (this container's user), with --overwrite: refused, nothing changed."""
    parent = tmp_path / "work"
    parent.mkdir()
    suffix, write = WRITERS[writer]
    target = make_target(parent, what, "target" + suffix)
    before = snapshot(tmp_path)
    if writer.startswith("simulate"):  # the command line: a usage error, exit 2
        assert write(target) == 2
    else:
        refused = (ValueError, FileExistsError, IsADirectoryError)
        with pytest.raises(refused, match=re.escape(str(target))):
            write(target)
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("writer", list(WRITERS))
def test_overwrite_replaces_what_tsfmpc_wrote_and_leaves_nothing_else(tmp_path, writer):
    suffix, write = WRITERS[writer]
    target = tmp_path / ("target" + suffix)
    if writer == "reproduce's folder":
        StagedFolder(target, {"a": 0}, overwrite=False).commit([])
        first = StagedFolder(target, {"a": 1}, overwrite=True)
        first.path("one.txt").write_text("1")
        first.commit(["one.txt"])
    else:
        assert write(target) in (target, 0)
        assert write(target) in (target, 0)  # its own output: replaced
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no .old
    expected = {"target" + suffix}
    if writer == "StudyTable.to_csv":
        expected.add("target.json")
    assert {p.name for p in tmp_path.iterdir()} == expected


def test_simulate_refuses_an_existing_out_or_animation_without_overwrite(
    tmp_path, capsys
):
    out, gif = tmp_path / "run1", tmp_path / "run1.gif"
    out.mkdir()  # an empty folder made for it is written into
    assert cli(*SIMULATE, "--out", out, "--animate", gif) == 0
    before = snapshot(tmp_path)
    assert read_manifest(out / MANIFEST) is not None
    assert cli(*SIMULATE, "--out", out) == 2
    assert "pass --overwrite" in capsys.readouterr().err
    assert cli(*SIMULATE, "--animate", gif) == 2
    assert "pass --overwrite" in capsys.readouterr().err
    assert snapshot(tmp_path) == before
    assert cli(*SIMULATE, "--out", out, "--animate", gif, "--overwrite") == 0
    assert sorted(os.listdir(tmp_path)) == ["run1", "run1.gif"]


@pytest.mark.parametrize(
    "what", ["fifo", "user folder", "user file", "link to a user file"]
)
def test_evaluate_out_never_replaces_a_users_or_a_special_file(tmp_path, what, capsys):
    source = small_bag(tmp_path / "recording")
    target = make_target(tmp_path, what, "report")
    before = snapshot(tmp_path)
    assert cli("evaluate", source, "--out", target, "--overwrite") == 2
    assert str(target) in capsys.readouterr().err
    assert snapshot(tmp_path) == before


# the small bag has no /cmd_vel: evaluate warns (a warning, not the test's error)
@pytest.mark.filterwarnings("always::UserWarning")
def test_evaluate_out_replaces_its_own_report_and_never_its_input(tmp_path, capsys):
    source = small_bag(tmp_path / "recording")
    out = tmp_path / "report"
    assert cli("evaluate", source, "--out", out) == 0
    assert read_manifest(out / MANIFEST) is not None
    before = snapshot(tmp_path)
    assert cli("evaluate", source, "--out", out) == 2  # exists: --overwrite asked
    assert "pass --overwrite" in capsys.readouterr().err
    for into in (source, source / "inside"):  # the recording is never the output
        assert cli("evaluate", source, "--out", into, "--overwrite") == 2
        assert str(into) in capsys.readouterr().err
    assert snapshot(tmp_path) == before
    assert cli("evaluate", source, "--out", out, "--overwrite") == 0
    assert sorted(os.listdir(tmp_path)) == ["recording", "report"]  # no .old


def test_track_never_writes_over_its_input_bag(tmp_path, capsys):
    source = small_bag(tmp_path / "recording")
    (tmp_path / "notes.txt").write_text("a user's notes")
    before = snapshot(tmp_path)
    for out in (source, source / "inside", tmp_path / "notes.txt"):
        assert cli("track", source, "--out", out, "--overwrite") == 2
        err = capsys.readouterr().err
        assert str(out) in err
        assert "error" in err
    assert snapshot(tmp_path) == before
    from tsfmpc import TaylorMPC as Law
    from tsfmpc import bags

    with pytest.raises(ValueError, match="is the input"):
        bags.track_bag(source, source, Law(h=0.2, period=0.02), overwrite=True)
    assert snapshot(tmp_path) == before


def test_an_animation_is_marked_as_tsfmpcs_and_still_a_gif(tmp_path):
    from PIL import Image

    from tsfmpc._outputs import written_by_tsfmpc
    from tsfmpc.plotting import animate

    path = animate(big_result(1), tmp_path / "a.gif", frames=3)
    assert written_by_tsfmpc(path, "animation")
    with Image.open(path) as image:  # a GIF89a comment block: readers skip it
        assert image.n_frames == 3
        for k in range(3):
            image.seek(k)
            image.load()
    assert path.read_bytes()[-40:].endswith(b"\x00;")
    (tmp_path / "b.gif").write_bytes(path.read_bytes().replace(b"tsfmpc", b"xxxxxx"))
    assert not written_by_tsfmpc(tmp_path / "b.gif", "animation")


# --- staged folders under faults: a kill at every file operation (issue 23) ---


class Killed(BaseException):
    """The process died here: raised by this and every later file operation."""


FILE_OPERATIONS = [
    (os, "replace"),
    (os, "rename"),
    (os, "unlink"),
    (os, "rmdir"),
    (os, "mkdir"),
    (os, "fsync"),
    (os, "chmod"),
    (__import__("shutil"), "rmtree"),
]


def killed_at(k, action, monkeypatch):
    """Run `action` with its `k`-th file operation and all later ones failing.

    Return True if it completed before its k-th operation. Every operation
    after the fault fails too, so no clean-up handler can tidy the disk: what
    is left is what a SIGKILL at that point would leave.
    """
    calls = [0]

    def failing(original):
        def operation(*args, **kwargs):
            calls[0] += 1
            if calls[0] >= k:
                raise Killed
            return original(*args, **kwargs)

        return operation

    with monkeypatch.context() as patch:
        for module, name in FILE_OPERATIONS:
            patch.setattr(module, name, failing(getattr(module, name)))
        try:
            action()
        except Killed:
            return False
    return True


def every_fault(run_case, limit=400):
    """Call ``run_case(k)`` for k = 1, 2, ... until the action completes."""
    for k in range(1, limit):
        if run_case(k):
            return k
    raise AssertionError(f"still faulted after {limit} operations")


def test_a_bag_swap_killed_at_every_step_recovers(tmp_path, monkeypatch):
    def case(k):
        parent = tmp_path / f"k{k}"
        parent.mkdir()
        out = small_bag(parent / "run", offset=1.0)
        done = killed_at(k, lambda: small_bag(out, offset=2.0, overwrite=True),
                         monkeypatch)  # fmt: skip
        if out.exists():  # whole: the old bag or the new one
            assert bag_path_x(out) in (1.0, 2.0)
        else:  # killed between the two renames: the next writer recovers
            assert (parent / ".run.partial" / "run.old").exists()
        small_bag(out, offset=2.0, overwrite=True)  # the same command again
        assert bag_path_x(out) == 2.0
        assert os.listdir(parent) == ["run"]
        return done

    assert every_fault(case) > 10  # as many file operations were faulted


def staged_run(out, value):
    """Run two resumable steps and a summary, as reproduce does."""
    from tsfmpc._atomic import write_text

    with StagedFolder(out, {"value": value}, overwrite=True) as staged:
        for step in ("a", "b"):
            if staged.finished(step) is None:
                write_text(staged.path(f"{step}.txt"), f"{step}={value}")
                staged.record(step, [f"{step}.txt"], value)
        write_text(staged.path("summary.md"), f"value {value}")
        staged.commit(["a.txt", "b.txt", "summary.md"])


def test_a_staged_folder_killed_at_every_step_reruns_to_a_complete_output(
    tmp_path, monkeypatch
):
    def case(k):
        parent = tmp_path / f"k{k}"
        parent.mkdir()
        out = parent / "results"
        staged_run(out, 1)
        done = killed_at(k, lambda: staged_run(out, 2), monkeypatch)
        manifest = read_manifest(out / MANIFEST)
        if manifest is not None:  # the old run, or the new one: never a mix
            value = manifest["configuration"]["value"]
            assert (out / "a.txt").read_text() == f"a={value}"
        else:
            assert (parent / ".results.partial" / "results.old").exists()
        staged_run(out, 2)  # the same command again: complete
        manifest = read_manifest(out / MANIFEST)
        assert manifest["configuration"] == {"value": 2}
        assert sorted(os.listdir(out)) == sorted(
            [MANIFEST, "a.txt", "b.txt", "summary.md"]
        )
        assert os.listdir(parent) == ["results"]
        return done

    assert every_fault(case) > 10


def test_a_study_report_killed_at_every_step_keeps_its_manifest(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    from tsfmpc.studies._report import write_report

    def report(out, value):
        table = StudyTable({"x": np.arange(3.0) + value}, {"value": value})
        write_report(out, "demo", table, [f"value {value}"], plt.figure(figsize=(1, 1)))

    names = sorted(f"demo.{s}" for s in ("csv", "json", "png", "md", "manifest.json"))

    def case(k):
        out = tmp_path / f"k{k}"
        out.mkdir()
        (out / "notes.md").write_text("a user's file beside the study")
        report(out, 1)
        done = killed_at(k, lambda: report(out, 2), monkeypatch)
        assert (out / "demo.manifest.json").exists()  # replaced, never removed
        report(out, 2)
        manifest = read_manifest(out / "demo.manifest.json")
        assert manifest["configuration"] == {"value": 2}
        assert StudyTable.from_csv(out / "demo.csv")["x"][0] == 2.0
        assert sorted(os.listdir(out)) == sorted([*names, "notes.md"])
        assert (out / "notes.md").read_text() == "a user's file beside the study"
        return done

    assert every_fault(case) > 10


def test_a_study_never_replaces_a_users_file_of_its_name(tmp_path, capsys):
    (tmp_path / "sampling.md").write_text("my own notes on sampling")
    before = snapshot(tmp_path)
    assert cli("study", "sampling", "--quick", "--quiet", "--out", tmp_path) == 2
    assert "sampling.md is not a file tsfmpc wrote" in capsys.readouterr().err
    assert snapshot(tmp_path) == before


def test_temporary_files_of_a_killed_run_never_reach_out(tmp_path):
    out = tmp_path / "results"
    staged = StagedFolder(out, {"value": 1}, overwrite=False)
    staged.path("a.txt").write_text("a")
    staged.record("a", ["a.txt"], "done")
    # what a kill inside a figure's save and inside the journal's leave
    (staged.staging / ".fig1.png.abcd_123.tsfmpc-tmp").write_bytes(b"half a png")
    (staged.holder / "..journal.json.x1y2z3w4.tsfmpc-tmp").write_text("{")
    (staged.staging / ".fig1.png.tmp").write_bytes(b"not the library's name")
    staged.close()  # killed
    again = StagedFolder(out, {"value": 1}, overwrite=False)
    assert again.finished("a") is not None  # resumed
    assert sorted(os.listdir(again.staging)) == [".fig1.png.tmp", "a.txt"]
    with pytest.raises(RuntimeError, match=r"\.fig1\.png\.tmp"):
        again.commit(["a.txt"])  # a file the run did not list never reaches out
    (again.staging / ".fig1.png.tmp").unlink()
    again.commit(["a.txt"])
    assert sorted(os.listdir(out)) == ["a.txt", MANIFEST]
    assert os.listdir(tmp_path) == ["results"]


# --- full disk, locks -------------------------------------------------------


def test_a_full_disk_is_one_line_naming_the_path_and_errno(
    tmp_path, monkeypatch, capsys
):
    import errno

    from rosbags.rosbag2 import Writer

    source = small_bag(tmp_path / "recording")
    before = snapshot(tmp_path)

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    def sqlite_full(*args, **kwargs):  # what SQLite raises on a full disk
        import sqlite3

        raise sqlite3.OperationalError("database or disk is full")

    for fault in (full, sqlite_full):
        with monkeypatch.context() as patch:
            patch.setattr(Writer, "write", fault)
            out = tmp_path / "out"
            assert cli("track", source, "--out", out) == 1
        err = capsys.readouterr().err.strip()
        assert err == f"tsfmpc track: error: {out}: No space left on device (ENOSPC)"
        assert snapshot(tmp_path) == before  # no .out.partial, nothing else

    fsync = os.fsync
    with monkeypatch.context() as patch:  # reproduce: its first write fails
        patch.setattr(os, "fsync", lambda fd: full() if fd > 2 else fsync(fd))
        out = tmp_path / "results"
        assert cli("reproduce", "--quick", "--quiet", "--out", out) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"tsfmpc reproduce: error: {tmp_path / '.results.partial'}")
    assert err.endswith(": No space left on device (ENOSPC)")
    assert "\n" not in err
    assert "unexpected" not in err
    assert snapshot(tmp_path) == before


def hold_lock(out, marker):
    """Another process holding the lock of `out` until killed."""
    code = f"""
        import pathlib, time
        from tsfmpc._outputs import output_lock
        with output_lock(pathlib.Path({str(out)!r})):
            pathlib.Path({str(marker)!r}).touch()
            time.sleep(120)
    """
    import textwrap

    proc = subprocess.Popen([sys.executable, "-c", textwrap.dedent(code)])
    deadline = time.monotonic() + 60
    while not marker.exists():
        assert proc.poll() is None
        assert time.monotonic() < deadline
        time.sleep(0.01)
    return proc


def test_two_writers_of_one_output_the_second_names_the_first(tmp_path, capsys):
    from tsfmpc._outputs import OutputLockedError

    source = small_bag(tmp_path / "recording")
    for command in ("reproduce", "track"):
        out = tmp_path / f"{command}-out"
        holder = hold_lock(out, tmp_path / f"{command}.locked")
        try:
            argv = ["reproduce", "--quick", "--quiet"] if command == "reproduce" else [
                "track", source]  # fmt: skip
            assert cli(*argv, "--out", out) == 1
            err = capsys.readouterr().err
            assert f"is being written by another process (pid {holder.pid}: " in err
            assert "python -c" in err
            with pytest.raises(OutputLockedError, match=f"pid {holder.pid}"):
                StagedFolder(out, {}, overwrite=False)
        finally:
            holder.kill()
            holder.wait()
        assert not out.exists()
    staged_run(tmp_path / "reproduce-out", 1)  # the lock died with its holder
    assert ".reproduce-out.lock" not in os.listdir(tmp_path)


# the basin study's straight line warns about the paper's law (a warning here)
@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::UserWarning")
def test_two_studies_into_one_folder_the_second_names_the_first(tmp_path, capsys):
    out = tmp_path / "studies"
    out.mkdir()
    holder = hold_lock(out / "basin", tmp_path / "basin.locked")
    try:
        assert cli("study", "basin", "--quick", "--quiet", "--out", out) == 1
        err = capsys.readouterr().err
        assert f"is being written by another process (pid {holder.pid}: " in err
    finally:
        holder.kill()
        holder.wait()
    # nothing written by the refused one; the killed holder's lock file stays
    # (its lock died with it: the kernel releases a flock with its process)
    assert os.listdir(out) == [".basin.lock"]
    assert cli("study", "basin", "--quick", "--quiet", "--out", out) == 0
    assert ".basin.lock" not in os.listdir(out)  # taken, then released


# --- workers die with their parent (issue 23) -------------------------------


def session_processes(sid):
    """Return the pids of the live processes of session `sid` (/proc)."""
    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue  # ended meanwhile
        if fields[0] != "Z" and int(fields[3]) == sid:  # state, ..., session
            pids.append(int(entry))
    return pids


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_sigkilled_study_leaves_no_worker_behind(tmp_path):
    proc = subprocess.Popen(
        [sys.executable, "-m", "tsfmpc", "study", "basin", "--quick", "--quiet",
         "--workers", "2", "--out", str(tmp_path)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True,  # its session id is its pid: finds its workers
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while len(session_processes(proc.pid)) < 3:  # the study and two workers
        assert proc.poll() is None, "the study ended before it was killed"
        assert time.monotonic() < deadline, "the workers never started"
        time.sleep(0.05)
    workers = set(session_processes(proc.pid)) - {proc.pid}
    proc.send_signal(signal.SIGKILL)  # the parent only, not its group
    proc.wait(timeout=30)
    deadline = time.monotonic() + 30
    while session_processes(proc.pid):
        assert time.monotonic() < deadline, f"left behind: {workers}"
        time.sleep(0.05)


@pytest.mark.filterwarnings("ignore:bag .* has no topic '/cmd_vel'")
def test_a_damaged_bag_is_named_not_an_unexpected_error(tmp_path, capsys):
    """40 flipped bytes in the db3 (the red team's case), 8 seeds: never raw."""
    bag = small_bag(tmp_path / "b")
    storage = bag / "b.db3"
    good = storage.read_bytes()
    rng = np.random.default_rng(40)
    damaged = 0
    for _ in range(8):
        data = bytearray(good)
        for i in rng.integers(len(data) // 2, len(data), 40):
            data[i] ^= 0xFF
        storage.write_bytes(bytes(data))
        code = cli("evaluate", bag)
        err = capsys.readouterr().err
        assert "unexpected" not in err
        assert code in (0, 1, 2)
        damaged += "is damaged" in err
    assert damaged > 0  # the case the message is for did occur
