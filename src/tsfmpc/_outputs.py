"""Output folders that are complete or recognisably not.

A run that writes a folder (``tsfmpc reproduce``) writes into a staging folder
beside it, ``.NAME.partial``, and records each finished step there in a
journal. When every step is done it writes ``manifest.json`` (every file with
its SHA-256, the configuration, the library version, ``complete: true``) and
moves the staging folder into place; the folder it replaces is removed only
then. So:

* an interrupted run leaves the previous folder untouched, and nothing without
  a complete manifest;
* the same command again resumes from the journal (finished steps are not
  redone); another configuration starts the staging afresh;
* a complete folder made with another configuration is replaced only when the
  caller says so (``overwrite=True``); a folder that is not such an output, or
  that holds files the run did not write, is never replaced;
* a process killed between the two renames of the swap is finished (or undone)
  by the next run.

A folder of outputs (``tsfmpc study``) whose files are written one by one gets
:func:`write_manifest` per unit instead.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

from ._atomic import sha256_of, write_text
from ._version import __version__

__all__ = ["MANIFEST", "StagedFolder", "read_manifest", "write_manifest"]

MANIFEST = "manifest.json"
_JOURNAL = ".journal.json"


def write_manifest(path: Path, files: list[str], configuration: dict[str, Any]) -> Path:
    """Write a manifest of `files` (relative to ``path.parent``) at `path`."""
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
    try:
        manifest = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(manifest, dict) or manifest.get("complete") is not True:
        return None
    return manifest if _intact(path.parent, manifest.get("files")) else None


def _intact(folder: Path, files: Any) -> bool:
    """Return whether every ``name: sha256`` of `files` matches in `folder`."""
    try:
        return all(sha256_of(folder / name) == digest for name, digest in files.items())
    except (OSError, TypeError, AttributeError):
        return False


class StagedFolder:
    """Write into ``.NAME.partial`` beside `out`; move it into place when done.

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
        if self.out.is_symlink():
            raise ValueError(f"`out` must not be a symbolic link, got {self.out}")
        here = Path.cwd().resolve()
        if self.out.resolve() in (here, *here.parents):
            raise ValueError(
                f"`out` must be a folder of its own, not {self.out} (the current "
                "folder or one above it)"
            )
        self.configuration = json.loads(json.dumps(configuration))
        self.staging = self.out.parent / f".{self.out.name}.partial"
        self.old = self.out.parent / f".{self.out.name}.old"
        self._recover()
        self._check_target(overwrite)
        self.steps: dict[str, Any] = {}
        journal = self.staging / _JOURNAL
        if journal.exists():
            try:
                state = json.loads(journal.read_text())
            except ValueError:
                state = {}
            if state.get("configuration") == self.configuration:
                self.steps = {
                    step: data
                    for step, data in state.get("steps", {}).items()
                    if isinstance(data, dict)
                    and _intact(self.staging, data.get("files"))
                }
            else:  # another configuration's leftovers: start afresh
                shutil.rmtree(self.staging)
        elif self.staging.exists():
            shutil.rmtree(self.staging)  # no journal: nothing to resume
        self.staging.mkdir(parents=True, exist_ok=True)
        self._save_journal()

    def _recover(self) -> None:
        """Finish, or undo, a swap that a killed process left half done."""
        if self.out.exists() or not self.old.exists():
            return
        if read_manifest(self.staging / MANIFEST) is not None:
            self.staging.rename(self.out)  # the new run was complete: finish it
            (self.out / _JOURNAL).unlink(missing_ok=True)
            shutil.rmtree(self.old)
        else:
            self.old.rename(self.out)  # put the previous folder back

    def _check_target(self, overwrite: bool) -> None:
        if not self.out.exists():
            return
        if not self.out.is_dir():
            raise ValueError(f"`out` must be a folder, got the file {self.out}")
        manifest = read_manifest(self.out / MANIFEST)
        if manifest is None:
            if any(self.out.iterdir()):  # never replaced, even with overwrite
                raise FileExistsError(
                    f"{self.out} is not empty and holds no complete tsfmpc output: "
                    "choose an empty or new folder"
                )
            return
        extra = sorted(
            p.name
            for p in self.out.iterdir()
            if p.name not in manifest["files"] and p.name != MANIFEST
        )
        if extra:
            raise FileExistsError(
                f"{self.out} holds files the run did not write ({', '.join(extra)}): "
                "move them out first, or choose another folder"
            )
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
        write_text(self.staging / _JOURNAL, json.dumps(state, indent=2) + "\n")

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
        """Write the manifest of `files` and move the staging folder into place."""
        write_manifest(self.staging / MANIFEST, files, self.configuration)
        if self.old.exists():
            shutil.rmtree(self.old)
        # killed between the two renames, the next run finishes the swap
        if self.out.exists():
            self.out.rename(self.old)
        self.staging.rename(self.out)
        (self.out / _JOURNAL).unlink()
        if self.old.exists():
            shutil.rmtree(self.old)
        return self.out
