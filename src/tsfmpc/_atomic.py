"""Atomic writes: a file is either the old one or the complete new one.

Every output of the library goes through :func:`atomic_file`: the content is
written to a temporary file in the target's folder, flushed and fsynced, then
renamed over the target (``os.replace``, atomic on POSIX and Windows). A
process killed mid-write leaves the old file intact and, at worst, a hidden
``.NAME.XXXXXXXX.tsfmpc-tmp`` beside it: a name :func:`is_temporary`
recognises, so that the library can clear what it left itself, and nothing
else.

A target is written only if it is absent or a regular file
(:func:`check_regular`): never a folder, a symbolic link (the link would be
replaced by a file, or what it points to changed) or a special file (a
device, a FIFO, a socket): as root, a rename over ``/dev/null`` replaces it.
Whether an existing regular file may be replaced at all is decided above this
module, in :mod:`tsfmpc._outputs`.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import os
import re
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

__all__ = [
    "TEMPORARY",
    "atomic_file",
    "atomic_path",
    "check_regular",
    "clear_temporaries",
    "describe_mode",
    "is_temporary",
    "named_os_error",
    "save_figure",
    "sha256_of",
    "write_text",
]

#: The suffix of every temporary file the library writes.
TEMPORARY = ".tsfmpc-tmp"
# what mkstemp makes: ``.{name}.`` + 8 of [a-z0-9_] + the suffix (+ the format's)
_TEMPORARY_NAME = re.compile(
    r"^\..+\.[a-z0-9_]{8}" + re.escape(TEMPORARY) + r"(\.[A-Za-z0-9]+)?$"
)


def is_temporary(name: str) -> bool:
    """Return whether `name` is that of a temporary file the library writes."""
    return _TEMPORARY_NAME.match(name) is not None


def clear_temporaries(folder: Path) -> list[str]:
    """Remove the library's temporary files directly in `folder`; return their names.

    Only regular files whose name :func:`is_temporary` matches are removed;
    anything else is left as it is.
    """
    removed: list[str] = []
    try:
        entries = list(os.scandir(folder))
    except FileNotFoundError:
        return removed
    for entry in entries:
        if is_temporary(entry.name) and entry.is_file(follow_symlinks=False):
            Path(entry.path).unlink(missing_ok=True)
            removed.append(entry.name)
    return removed


def check_regular(path: Path, name: str = "path") -> bool:
    """Refuse a `path` that is not absent or a regular file; return whether it exists.

    Raises
    ------
    IsADirectoryError
        If `path` is a folder.
    ValueError
        If `path` is a symbolic link or a special file (device, FIFO, socket).
    """
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return False
    if stat.S_ISREG(mode):
        return True
    if stat.S_ISDIR(mode):
        raise IsADirectoryError(f"`{name}` must be a file, got the folder {path}")
    if stat.S_ISLNK(mode):
        raise ValueError(
            f"`{name}` must not be a symbolic link, got {path} (tsfmpc never "
            "replaces a link or writes through one: give the file's own path)"
        )
    raise ValueError(
        f"`{name}` must be a regular file, got {path}, {describe_mode(mode)}: "
        "never replaced"
    )


def describe_mode(mode: int) -> str:
    """Name the kind of file of an ``st_mode`` (``'a FIFO'``, ``'a socket'``...)."""
    kinds = (
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISLNK, "a symbolic link"),
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISREG, "a regular file"),
    )
    return next((text for test, text in kinds if test(mode)), "a special file")


def named_os_error(exc: OSError, path: str | os.PathLike[str]) -> OSError:
    """Return `exc` with `path` as its file name when it names none."""
    if exc.filename is not None:
        return exc
    code = exc.errno if exc.errno is not None else errno.EIO
    return OSError(code, exc.strerror or os.strerror(code), os.fspath(path))


@contextlib.contextmanager
def atomic_file(path: str | Path, mode: str = "wb") -> Iterator[IO[Any]]:
    """Open a temporary file that replaces `path` when the block completes.

    On an exception inside the block the temporary file is removed and
    `path` is left as it was; an ``OSError`` that names no file (a full disk
    met by ``write``) is raised again naming `path`.
    """
    path = Path(path)
    check_regular(path)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{path.name}.", suffix=TEMPORARY, dir=path.parent
    )
    try:
        newline = None if "b" in mode else ""  # text: no newline translation
        with open(fd, mode, newline=newline) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, _file_mode(path))  # mkstemp makes it owner-only
        check_regular(path)  # nothing special appeared there meanwhile
        os.replace(tmp, path)
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise named_os_error(exc, path) from exc
        raise


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path (same folder, same suffix) that replaces `path`.

    For writers that need a file name rather than an open file (matplotlib's
    animation writers choose their format from the suffix). On an exception
    inside the block the temporary file is removed and `path` is left as it was.
    """
    path = Path(path)
    check_regular(path)
    fd, name = tempfile.mkstemp(
        prefix=f".{path.stem}.", suffix=f"{TEMPORARY}{path.suffix}", dir=path.parent
    )
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        with tmp.open("rb+") as f:
            os.fsync(f.fileno())
        os.chmod(tmp, _file_mode(path))
        check_regular(path)
        os.replace(tmp, path)
    except BaseException as exc:
        tmp.unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise named_os_error(exc, path) from exc
        raise


def _read_umask() -> int:
    umask = os.umask(0)  # the only way to read it; done once, at import
    os.umask(umask)
    return umask


_UMASK = _read_umask()


def _file_mode(path: Path) -> int:
    """Return the mode of the file being replaced, else what `open` would give."""
    try:
        return path.stat().st_mode & 0o777
    except FileNotFoundError:
        return 0o666 & ~_UMASK


def write_text(path: str | Path, text: str) -> Path:
    """Write `text` to `path` atomically; return the path."""
    with atomic_file(path, "w") as f:
        f.write(text)
    return Path(path)


def save_figure(figure: Any, path: str | Path, **kwargs: Any) -> Path:
    """``figure.savefig(path, **kwargs)``, atomically (format from the suffix)."""
    path = Path(path)
    with atomic_file(path) as f:
        figure.savefig(f, format=path.suffix.lstrip(".").lower(), **kwargs)
    return path


def sha256_of(path: str | Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with Path(path).open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()
