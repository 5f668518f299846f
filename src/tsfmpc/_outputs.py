"""Which paths the library may replace, and outputs written whole or not at all.

The one place that decides whether a writer may put its output at a path
(:func:`check_target`); every writer of the library asks it:

* an absent path is written;
* a symbolic link, a device, a FIFO, a socket or any other special file is
  never replaced (as root, a rename over ``/dev/null`` replaces the device);
* the input of the same command (a bag that ``track`` reads) is never its
  output, nor a folder inside it or around it;
* an empty folder is written into (replaced by the output folder);
* an existing regular file or other folder is replaced only when the caller says
  so (``overwrite=True``, ``--overwrite``) and only when tsfmpc wrote it:
  a folder by its complete ``manifest.json`` (every file listed with its
  SHA-256, nothing else in it), a bag by the ``custom_data`` tsfmpc writes
  in its ``metadata.yaml``, a saved result by its format record, a table by
  the JSON beside it, an animation by the comment tsfmpc writes into it. A
  file replaced by a folder, or a folder by a file, never.

A folder (a bag, ``tsfmpc reproduce``'s outputs, ``tsfmpc simulate --out``)
is written into ``.NAME.partial/NAME`` beside it and swapped into place when
complete: ``NAME`` is renamed to ``.NAME.partial/NAME.old``, the new folder
to ``NAME``, then ``.NAME.partial`` is removed. Everything the library leaves
while it works is inside ``.NAME.partial`` (marked as its own by a file
``.tsfmpc-staging``), so a process killed at any point leaves ``NAME`` either
as it was or complete, and the next run finishes or undoes the swap
(:func:`recover_swap`) and clears the rest; nothing it did not leave itself
(:func:`~tsfmpc._atomic.is_temporary` names) is ever removed. A writer holds
an advisory lock per output (:func:`output_lock`, a ``fcntl.flock`` on
``.NAME.lock`` beside it), so that a second process writing the same output
is refused with the first one's pid and command.

A run that resumes (``tsfmpc reproduce``) is a :class:`StagedFolder`: the
same layout, with a journal ``.NAME.partial/.journal.json`` of the finished
steps. Files written one by one into a shared folder (``tsfmpc study``) are
a :class:`FileSet`: staged in a hidden folder, committed by their manifest,
moved into place and the manifest replaced last, never removed first.
"""

from __future__ import annotations

import contextlib
import json
import os
import shlex
import shutil
import stat
import sys
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from ._atomic import (
    check_regular,
    clear_temporaries,
    describe_mode,
    is_temporary,
    named_os_error,
    sha256_of,
    write_text,
)
from ._version import __version__

try:
    import fcntl
except ImportError:  # Windows: no advisory lock (documented in output_lock)
    fcntl = None  # type: ignore[assignment]

__all__ = [
    "BAG_MARK",
    "MANIFEST",
    "MARK",
    "FileSet",
    "OutputLockedError",
    "StagedFolder",
    "check_target",
    "mark_gif",
    "output_lock",
    "read_manifest",
    "recover_swap",
    "replacing_folder",
    "write_manifest",
    "written_by_tsfmpc",
]

MANIFEST = "manifest.json"
#: The text by which tsfmpc recognises a file it wrote (GIF comment, MP4 tag).
MARK = f"written by tsfmpc {__version__}"
#: The key and value tsfmpc writes into a bag's ``custom_data``.
BAG_MARK = ("tsfmpc", MARK)
_JOURNAL = ".journal.json"
_STAGING_MARK = ".tsfmpc-staging"
_LOCK_SIGNATURE = "tsfmpc output lock"
_FOLDERS = {"folder": "a tsfmpc output folder", "bag": "a bag"}
_FILES = {
    "result": "a SimulationResult",
    "table": "a table (with its JSON)",
    "animation": "an animation",
}


class OutputLockedError(RuntimeError):
    """Another process is writing the same output (its pid and command named)."""


def check_target(
    path: str | os.PathLike[str],
    *,
    kind: str,
    overwrite: bool,
    inputs: Iterable[str | os.PathLike[str]] = (),
    name: str = "out",
) -> bool:
    """Refuse a `path` the writer of a `kind` of output may not write.

    Parameters
    ----------
    path : path
        Where the output goes.
    kind : {'folder', 'bag', 'result', 'table', 'animation'}
        What is written there (a folder kind or a file kind).
    overwrite : bool
        Whether an existing output of tsfmpc may be replaced.
    inputs : iterable of path, optional
        What the same command reads: never replaced, nor anything inside or
        around it.
    name : str, optional
        The argument's name in messages.

    Returns
    -------
    bool
        Whether `path` exists (and will be replaced).

    Raises
    ------
    ValueError
        If `path` is a symbolic link, a special file or an input.
    FileExistsError
        If `path` exists and may not be replaced (not `overwrite`, not written
        by tsfmpc, or a file where a folder goes).
    IsADirectoryError
        If `path` is a folder where a file goes.
    """
    path = Path(path)
    if kind not in _FOLDERS and kind not in _FILES:
        raise ValueError(f"`kind` must be one of {[*_FOLDERS, *_FILES]}, got {kind!r}")
    for source in inputs:
        _refuse_input(path, Path(source), name)
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return False
    if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
        check_regular(path, name)  # raises: a link or a special file
    what = _FOLDERS.get(kind) or _FILES[kind]
    if kind in _FOLDERS and not stat.S_ISDIR(mode):
        raise FileExistsError(
            f"`{name}` {path} is a file, not {what}: tsfmpc never replaces a file "
            "with a folder; choose another path"
        )
    if kind in _FILES and stat.S_ISDIR(mode):
        raise IsADirectoryError(f"`{name}` must be a file, got the folder {path}")
    if kind in _FOLDERS and not any(path.iterdir()):
        return True  # an empty folder (made for the output): nothing is lost
    if not overwrite:
        raise FileExistsError(
            f"`{name}` {path} exists; pass --overwrite (overwrite=True) to replace it"
        )
    if not written_by_tsfmpc(path, kind):
        raise FileExistsError(
            f"`{name}` {path} is not {what} written by tsfmpc: never replaced, "
            "even with --overwrite; move it or choose another path"
        )
    return True


def written_by_tsfmpc(path: str | os.PathLike[str], kind: str) -> bool:
    """Return whether `path` is an output of `kind` that tsfmpc wrote, whole.

    Parameters
    ----------
    path : path
        An existing file or folder.
    kind : {'folder', 'bag', 'result', 'table', 'animation'}
        What it should be.

    Returns
    -------
    bool
        False for anything else (a user's file or folder, a file of another
        kind, one changed since, a folder holding more than tsfmpc wrote).
    """
    path = Path(path)
    try:
        if kind == "folder":
            manifest = read_manifest(path / MANIFEST)
            return manifest is not None and _only(path, {MANIFEST, *manifest["files"]})
        if kind == "bag":
            return _is_bag(path)
        if kind == "result":
            return _is_result(path)
        if kind == "table":
            meta = json.loads(path.with_suffix(".json").read_text())
            return isinstance(meta, dict) and {"dtypes", "csv_sha256"} <= meta.keys()
        if kind == "animation":
            return _is_marked(path)
    except (OSError, ValueError, TypeError, KeyError, AttributeError):
        return False
    raise ValueError(f"`kind` must be one of {[*_FOLDERS, *_FILES]}, got {kind!r}")


def _only(folder: Path, names: set[str]) -> bool:
    """Return whether `folder` holds nothing but `names` (and the library's temps)."""
    return all(p.name in names or is_temporary(p.name) for p in folder.iterdir())


def _is_bag(path: Path) -> bool:
    try:
        from ruamel.yaml import YAML  # with rosbags, the only writer of bags
    except ImportError:  # pragma: no cover - without rosbags no bag was written
        return False
    text = (path / "metadata.yaml").read_text()
    info = YAML(typ="safe").load(text)["rosbag2_bagfile_information"]
    mark = (info.get("custom_data") or {}).get(BAG_MARK[0], "")
    files = {"metadata.yaml", *info.get("relative_file_paths", [])}
    return str(mark).startswith("written by tsfmpc") and _only(path, files)


def _is_result(path: Path) -> bool:
    import numpy as np

    with np.load(path, allow_pickle=False) as data:
        info = json.loads(str(data["info"]))
    return str(info.get("format", "")).startswith("tsfmpc.SimulationResult/")


def _is_marked(path: Path) -> bool:
    """Whether `path` carries :data:`MARK` (a GIF's last block, an MP4's tags)."""
    mark = b"written by tsfmpc"
    size = path.stat().st_size
    with path.open("rb") as f:
        head = f.read(1 << 20)
        f.seek(max(0, size - (1 << 20)))
        tail = f.read()
    return mark in head or mark in tail


def mark_gif(path: Path) -> None:
    """Write :data:`MARK` into the GIF at `path` as a comment block before its end.

    A GIF89a comment extension (``0x21 0xFE``, one sub-block, terminator),
    inserted before the trailer byte ``;``: every reader skips it.
    """
    text = MARK.encode()[:255]
    with path.open("rb+") as f:
        f.seek(-1, os.SEEK_END)
        if f.read(1) != b";":
            raise ValueError(f"{path} does not end as a GIF does (no trailer)")
        f.seek(-1, os.SEEK_END)
        f.write(b"\x21\xfe" + bytes([len(text)]) + text + b"\x00;")


def _refuse_input(path: Path, source: Path, name: str) -> None:
    out, given = path.resolve(), source.resolve()
    same = out == given
    if not same and path.exists() and source.exists():
        same = os.path.samefile(path, source)
    if same or given in out.parents or out in given.parents:
        where = "is" if same else ("is inside" if given in out.parents else "holds")
        raise ValueError(
            f"`{name}` {path} {where} the input {source}: a command never writes "
            "over what it reads; choose another path"
        )


# --- the lock --------------------------------------------------------------


@contextlib.contextmanager
def output_lock(out: str | os.PathLike[str]) -> Iterator[None]:
    """Hold the advisory lock of the output `out` for the block.

    The lock is ``fcntl.flock`` on ``.NAME.lock`` beside `out` (created, and
    removed when released); it records this process's pid and command, which
    a second writer's refusal names. The kernel releases it when the process
    dies, however. Without ``fcntl`` (Windows) there is no lock.

    Raises
    ------
    OutputLockedError
        If another process holds it.
    """
    out = Path(out)
    if fcntl is None:  # pragma: no cover - Windows
        yield
        return
    lock = out.parent / f".{out.name}.lock"
    fd = _acquire(lock, out)
    try:
        yield
    finally:
        try:  # removed while held: a writer waiting on it sees another inode
            with contextlib.suppress(FileNotFoundError):
                lock.unlink()
        finally:
            os.close(fd)


def _acquire(lock: Path, out: Path) -> int:
    for _ in range(100):  # each retry: the holder removed the file meanwhile
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        except OSError as exc:
            if os.path.islink(lock):
                check_regular(lock, "lock")
            raise named_os_error(exc, lock) from exc
        try:
            info = os.fstat(fd)
            if not stat.S_ISREG(info.st_mode):
                raise ValueError(
                    f"the lock {lock} of `out` {out} is {describe_mode(info.st_mode)}"
                )
            text = os.pread(fd, 4096, 0).decode(errors="replace")
            if text and not text.startswith(_LOCK_SIGNATURE):
                raise FileExistsError(
                    f"{lock} is in the way of the lock of `out` {out} and is not "
                    "tsfmpc's: move it"
                )
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                who = text[len(_LOCK_SIGNATURE) :].strip(": \n") or "no pid yet"
                raise OutputLockedError(
                    f"`out` {out} is being written by another process ({who}); "
                    "wait for it to end, or choose another path"
                ) from None
            try:
                now = os.stat(lock)
                same = (now.st_ino, now.st_dev) == (info.st_ino, info.st_dev)
            except FileNotFoundError:
                same = False
            if same:
                record = f"{_LOCK_SIGNATURE}: pid {os.getpid()}: {_command()}\n"
                os.ftruncate(fd, 0)
                os.pwrite(fd, record.encode(), 0)
                return fd
        except BaseException:
            os.close(fd)
            raise
        os.close(fd)
    raise OutputLockedError(f"`out` {out}: its lock {lock} keeps changing")


def _command() -> str:
    """Return this process's command line, as a user would have typed it."""
    argv = list(sys.argv) or ["python"]
    program = Path(argv[0]).name
    if program == "__main__.py":
        program = f"python -m {Path(argv[0]).parent.name}"
    elif program in ("-c", ""):
        program = "python -c"
    return " ".join([program, *(shlex.quote(a) for a in argv[1:])])[:500]


# --- folders swapped into place --------------------------------------------


def _holder(out: Path) -> Path:
    return out.parent / f".{out.name}.partial"


def _old(out: Path) -> Path:
    return _holder(out) / f"{out.name}.old"


def _open_holder(holder: Path, out: Path) -> None:
    """Create the staging folder `holder` (marked as the library's) if missing."""
    _check_holder(holder, out)
    holder.mkdir(exist_ok=True)
    (holder / _STAGING_MARK).touch()


def _check_holder(holder: Path, out: Path) -> bool:
    """Return whether `holder` exists; refuse one the library did not leave."""
    try:
        mode = os.lstat(holder).st_mode
    except FileNotFoundError:
        return False
    if stat.S_ISDIR(mode) and (
        (holder / _STAGING_MARK).exists() or not any(holder.iterdir())
    ):
        return True
    raise FileExistsError(
        f"{holder} is in the way of `out` {out} and was not left by tsfmpc "
        "(no .tsfmpc-staging in it): move it"
    )


def _remove_holder(holder: Path) -> None:
    """Remove the staging folder, its mark last (a kill leaves it recognisable)."""
    if not holder.exists():
        return
    for child in holder.iterdir():
        if child.name == _STAGING_MARK:
            continue
        if child.is_dir() and not child.is_symlink():
            shutil.rmtree(child)
        else:
            child.unlink()
    (holder / _STAGING_MARK).unlink(missing_ok=True)
    holder.rmdir()


def recover_swap(out: str | os.PathLike[str], kind: str) -> None:
    """Finish, or undo, the swap of a folder that a killed process left half done.

    Killed after `out` became ``.NAME.partial/NAME.old`` and before the new
    folder took its place, the new folder is moved into place if it is a
    complete `kind` (:func:`written_by_tsfmpc`), else the old one is put
    back. The old folder is then removed; the rest of ``.NAME.partial`` is
    left to the caller (a :class:`StagedFolder` resumes from it).

    Parameters
    ----------
    out : path
        The output folder.
    kind : {'folder', 'bag'}
        What it is.
    """
    out = Path(out)
    holder = _holder(out)
    if not _check_holder(holder, out):
        return
    new, old = holder / out.name, _old(out)
    if not os.path.lexists(old):
        return
    if not os.path.lexists(out):
        if new.is_dir() and written_by_tsfmpc(new, kind):
            os.rename(new, out)  # the new one was complete: the swap is finished
        else:
            os.rename(old, out)  # put the previous one back
    if os.path.lexists(old):
        shutil.rmtree(old)


def _swap(out: Path) -> None:
    """Move ``.NAME.partial/NAME`` into place of `out`; remove the staging."""
    holder = _holder(out)
    if os.path.lexists(out):
        os.rename(out, _old(out))
    # killed here, recover_swap finishes the swap
    os.rename(holder / out.name, out)
    _remove_holder(holder)


@contextlib.contextmanager
def replacing_folder(
    out: str | os.PathLike[str],
    *,
    kind: str,
    overwrite: bool,
    inputs: Iterable[str | os.PathLike[str]] = (),
    name: str = "out",
) -> Iterator[Path]:
    """Yield where to write a folder that replaces `out` when the block completes.

    Under the lock of `out`: a swap a killed run left is finished or undone,
    the staging it left removed, `out` checked (:func:`check_target`). The
    yielded folder ``.NAME.partial/NAME`` does not exist yet (a bag writer
    creates it). When the block completes it must hold a complete `kind`
    (for a ``'folder'``, write its manifest with :func:`write_manifest`); it
    is swapped into place. On an exception the staging is removed and `out`
    is as it was; an ``OSError`` naming no file (a full disk) and SQLite's
    "database or disk is full" are raised again as ``OSError`` naming `out`.

    Parameters
    ----------
    out : path
        The output folder.
    kind : {'folder', 'bag'}
        What is written.
    overwrite : bool
        Replace an existing `out` that tsfmpc wrote.
    inputs : iterable of path, optional
        What the command reads (never written over).
    name : str, optional
        The argument's name in messages.

    Yields
    ------
    Path
        The folder to write (absent).
    """
    out = Path(out)
    if kind not in _FOLDERS:
        raise ValueError(f"`kind` must be one of {list(_FOLDERS)}, got {kind!r}")
    with output_lock(out):
        recover_swap(out, kind)
        if _check_holder(_holder(out), out):
            _remove_holder(_holder(out))  # a killed writer's: nothing resumes
        check_target(out, kind=kind, overwrite=overwrite, inputs=inputs, name=name)
        holder = _holder(out)
        _open_holder(holder, out)
        staging = holder / out.name
        try:
            yield staging
            if not (staging.is_dir() and written_by_tsfmpc(staging, kind)):
                raise RuntimeError(
                    f"the writer of `{name}` {out} did not leave a complete "
                    f"{_FOLDERS[kind]} in {staging}"
                )
        except BaseException as exc:
            _remove_holder(holder)
            raise _disk_error(exc, out) from exc
        _swap(out)


def _disk_error(exc: BaseException, out: Path) -> BaseException:
    """Return `exc` as an OSError that names `out` (SQLite's full disk: ENOSPC)."""
    if isinstance(exc, OSError):
        return named_os_error(exc, out)
    if type(exc).__module__ == "sqlite3" and "full" in str(exc):
        import errno

        return OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), os.fspath(out))
    return exc


# --- manifests ---------------------------------------------------------------


def write_manifest(path: Path, files: list[str], configuration: dict[str, Any]) -> Path:
    """Write a manifest of `files` (relative to ``path.parent``) at `path`.

    The manifest replaces any previous one atomically (never removed first).
    """
    folder = path.parent
    manifest = {
        "complete": True,
        "version": __version__,
        "configuration": configuration,
        "files": {name: sha256_of(folder / name) for name in sorted(files)},
    }
    return write_text(path, json.dumps(manifest, indent=2) + "\n")


def read_manifest(path: Path) -> dict[str, Any] | None:
    """Return the manifest at `path` if it is a complete one whose files match."""
    manifest = _load_manifest(path)
    if manifest is None:
        return None
    return manifest if _intact(path.parent, manifest.get("files")) else None


def _load_manifest(path: Path) -> dict[str, Any] | None:
    try:
        manifest = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(manifest, dict) or manifest.get("complete") is not True:
        return None
    if not isinstance(manifest.get("files"), dict):
        return None
    return manifest


def _intact(folder: Path, files: Any) -> bool:
    """Return whether every ``name: sha256`` of `files` matches in `folder`."""
    try:
        return all(sha256_of(folder / name) == digest for name, digest in files.items())
    except (OSError, TypeError, AttributeError):
        return False


# --- a resumable folder ------------------------------------------------------


class StagedFolder:
    """Write into ``.NAME.partial/NAME`` beside `out`; move it into place when done.

    A context manager: the lock of `out` is held from construction to
    :meth:`commit` or the end of the ``with`` block. Interrupted, the
    staging is kept with its journal; the same configuration resumes from
    it (the library's temporary files cleared), another starts afresh.

    Parameters
    ----------
    out : Path
        The folder the outputs are for.
    configuration : dict
        What makes two runs the same (JSON-serializable).
    overwrite : bool
        Replace a complete folder made with another configuration.
    """

    def __init__(
        self, out: Path, configuration: dict[str, Any], *, overwrite: bool
    ) -> None:
        self.out = Path(out)
        here = Path.cwd().resolve()
        if self.out.resolve() in (here, *here.parents):
            raise ValueError(
                f"`out` must be a folder of its own, not {self.out} (the current "
                "folder or one above it)"
            )
        self.configuration = json.loads(json.dumps(configuration))
        self.holder = _holder(self.out)
        self.staging = self.holder / self.out.name
        self._journal = self.holder / _JOURNAL
        self._lock: contextlib.ExitStack | None = contextlib.ExitStack()
        self._lock.enter_context(output_lock(self.out))
        try:
            recover_swap(self.out, "folder")
            self._check_target(overwrite)
            self.steps = self._resume()
        except BaseException:
            self.close()
            raise
        try:
            _open_holder(self.holder, self.out)
            self.staging.mkdir(exist_ok=True)
            self._save_journal()
        except BaseException:  # e.g. a full disk: no staging left unless it resumes
            try:
                if not self.steps:
                    with contextlib.suppress(OSError):
                        _remove_holder(self.holder)
            finally:
                self.close()
            raise

    def __enter__(self) -> StagedFolder:
        """Return the folder (its lock held)."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Release the lock (the staging is kept for a resume)."""
        self.close()

    def close(self) -> None:
        """Release the lock of `out`."""
        if self._lock is not None:
            lock, self._lock = self._lock, None
            lock.close()

    def _resume(self) -> dict[str, Any]:
        """Return the intact steps of an interrupted run of this configuration."""
        if not _check_holder(self.holder, self.out):
            return {}
        try:
            state = json.loads(self._journal.read_text())
        except (OSError, ValueError):
            state = {}
        if not isinstance(state, dict) or state.get("configuration") != (
            self.configuration
        ):
            _remove_holder(self.holder)  # nothing to resume, or another run's
            return {}
        clear_temporaries(self.holder)
        clear_temporaries(self.staging)
        return {
            step: data
            for step, data in state.get("steps", {}).items()
            if isinstance(data, dict) and _intact(self.staging, data.get("files"))
        }

    def _check_target(self, overwrite: bool) -> None:
        try:
            check_target(self.out, kind="folder", overwrite=True)
        except FileExistsError:
            if not self.out.is_dir():
                raise
            manifest = read_manifest(self.out / MANIFEST)
            if manifest is None:  # never replaced, even with overwrite
                raise FileExistsError(
                    f"{self.out} is not empty and holds no complete tsfmpc output: "
                    "choose an empty or new folder"
                ) from None
            extra = sorted(
                p.name
                for p in self.out.iterdir()
                if p.name not in manifest["files"] and p.name != MANIFEST
            )
            raise FileExistsError(
                f"{self.out} holds files the run did not write ({', '.join(extra)}): "
                "move them out first, or choose another folder"
            ) from None
        manifest = read_manifest(self.out / MANIFEST)
        if manifest is None:
            return  # absent, or an empty folder
        old = manifest["configuration"]
        if old != self.configuration and not overwrite:
            changed = ", ".join(
                f"{key}: {old.get(key)!r} -> {self.configuration.get(key)!r}"
                for key in sorted({*old, *self.configuration})
                if old.get(key) != self.configuration.get(key)
            )
            raise FileExistsError(
                f"{self.out} holds a complete run with another configuration "
                f"({changed}); pass --overwrite to replace it, or choose another "
                "folder"
            )

    def _save_journal(self) -> None:
        state = {"configuration": self.configuration, "steps": self.steps}
        write_text(self._journal, json.dumps(state, indent=2) + "\n")

    def path(self, name: str) -> Path:
        """Where to write the output `name` (inside the staging folder)."""
        return self.staging / name

    def finished(self, step: str) -> Any:
        """Return the data recorded for `step` if done (files intact), else None."""
        entry = self.steps.get(step)
        return None if entry is None else entry["data"]

    def record(self, step: str, files: list[str], data: Any = None) -> None:
        """Record `step` as done: its files (in the staging folder) and data."""
        digests = {name: sha256_of(self.staging / name) for name in files}
        self.steps[step] = {"files": digests, "data": json.loads(json.dumps(data))}
        self._save_journal()

    def commit(self, files: list[str]) -> Path:
        """Write the manifest of `files` and move the staging folder into place.

        Raises
        ------
        RuntimeError
            If the staging folder holds a file not in `files` (a writer's
            bug: it would reach `out` unlisted).
        """
        clear_temporaries(self.staging)
        extra = sorted(
            p.name for p in self.staging.iterdir() if p.name not in {*files, MANIFEST}
        )
        if extra:
            raise RuntimeError(f"{self.staging} holds files not listed: {extra}")
        write_manifest(self.staging / MANIFEST, files, self.configuration)
        _swap(self.out)
        self.close()
        return self.out


# --- files committed together into a shared folder ---------------------------


class FileSet:
    """Files that go together into a folder others share, by their manifest.

    The files are written into ``folder/.NAME.partial/files/`` (:meth:`path`);
    :meth:`commit` writes their manifest there (the commit point), moves each
    file into place and then the manifest over ``folder/NAME.manifest.json``:
    replaced, never removed first. A run killed before the commit point
    leaves the previous files and manifest as they were; killed after it,
    the next :class:`FileSet` of that name finishes the moves. An existing
    file of the set is replaced only when the current manifest lists it with
    its SHA-256 (tsfmpc wrote it and nobody changed it since).

    Parameters
    ----------
    folder : Path
        The shared folder.
    name : str
        The set's name: its manifest is ``NAME.manifest.json``.
    files : list of str
        The files of the set (names in `folder`).
    """

    def __init__(self, folder: Path, name: str, files: list[str]) -> None:
        self.folder, self.name, self.files = Path(folder), name, list(files)
        self.manifest = self.folder / f"{name}.manifest.json"
        self.staging = self.folder / f".{name}.partial" / "files"
        self.settle()
        self.check()

    def path(self, name: str) -> Path:
        """Where to write the file `name` of the set (its staging)."""
        self.staging.mkdir(parents=True, exist_ok=True)
        return self.staging / name

    def settle(self) -> None:
        """Finish moving a committed set into place; drop an uncommitted one."""
        staged = _load_manifest(self.staging / self.manifest.name)
        if staged is None:
            if self.staging.exists():
                shutil.rmtree(self.staging)
            return
        for name, digest in staged["files"].items():
            source = self.staging / name
            if source.exists() and sha256_of(source) == digest:
                check_regular(self.folder / name, name)
                os.replace(source, self.folder / name)
        os.replace(self.staging / self.manifest.name, self.manifest)
        shutil.rmtree(self.staging)

    def check(self) -> None:
        """Refuse if a file of the set in `folder` is not the one tsfmpc wrote.

        Raises
        ------
        FileExistsError
            Naming the file, if it is not listed in the manifest with its
            SHA-256, or it is not a regular file.
        """
        manifest = _load_manifest(self.manifest)
        if self.manifest.exists() and manifest is None:
            raise FileExistsError(
                f"{self.manifest} is not a manifest tsfmpc wrote: never replaced; "
                "move it or choose another folder"
            )
        listed = {} if manifest is None else manifest["files"]
        for name in self.files:
            path = self.folder / name
            if not check_regular(path, name):
                continue
            if listed.get(name) != sha256_of(path):
                raise FileExistsError(
                    f"{path} is not a file tsfmpc wrote (or changed since: not in "
                    f"{self.manifest.name} with its SHA-256): never replaced; move "
                    "it or choose another folder"
                )

    def commit(self, configuration: dict[str, Any]) -> None:
        """Write the manifest of the staged files, then move them into place."""
        self.check()  # nothing changed in the folder while the set was written
        clear_temporaries(self.staging)
        write_manifest(self.staging / self.manifest.name, self.files, configuration)
        self.settle()
