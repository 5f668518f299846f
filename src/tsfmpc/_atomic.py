"""Atomic writes: a file is either the old one or the complete new one.

Every output of the library goes through :func:`atomic_file`: the content is
written to a temporary file in the target's folder, flushed and fsynced, then
renamed over the target (``os.replace``, atomic on POSIX and Windows). A
process killed mid-write leaves the old file intact and, at worst, a hidden
``.NAME.*.tmp`` beside it.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

__all__ = ["atomic_file", "atomic_path", "save_figure", "sha256_of", "write_text"]


@contextlib.contextmanager
def atomic_file(path: str | Path, mode: str = "wb") -> Iterator[IO[Any]]:
    """Open a temporary file that replaces `path` when the block completes.

    On an exception inside the block the temporary file is removed and
    `path` is left as it was.
    """
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"`path` must be a file, got the folder {path}")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        newline = None if "b" in mode else ""  # text: no newline translation
        with open(fd, mode, newline=newline) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, _file_mode(path))  # mkstemp makes it owner-only
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path (same folder, same suffix) that replaces `path`.

    For writers that need a file name rather than an open file (matplotlib's
    animation writers choose their format from the suffix). On an exception
    inside the block the temporary file is removed and `path` is left as it was.
    """
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"`path` must be a file, got the folder {path}")
    fd, name = tempfile.mkstemp(
        prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent
    )
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        with tmp.open("rb+") as f:
            os.fsync(f.fileno())
        os.chmod(tmp, _file_mode(path))
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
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
