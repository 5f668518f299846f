"""What several studies share: settings, references, table building and output files.

Every study writes the same four files into its output folder with
:func:`write_report`: ``NAME.csv`` and ``NAME.json`` (the table and its
metadata), ``NAME.png`` (the figure, drawn by :mod:`tsfmpc.plotting.studies`)
and ``NAME.md`` (the Markdown summary that ``tsfmpc study NAME`` prints).
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import warnings
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import asdict, is_dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._atomic import save_figure, write_text
from .._outputs import FileSet
from .._version import __version__
from ..montecarlo import StudyTable, monte_carlo
from ..references import ReferenceTrajectory, circle, figure_eight, line
from ..simulation import ActuatorLimits, SimulationResult, simulate
from ..simulation.result import describe

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .._typing import FloatArray
    from ..protocols import Controller

__all__ = [
    "DT",
    "REFERENCES",
    "H",
    "Rows",
    "Runs",
    "check_study_folder",
    "feed_forward_peaks",
    "partial_folder",
    "quiet",
    "references",
    "run_case",
    "stack",
    "write_report",
]

#: Prediction time [s] of the studies' TaylorMPC and TS-FMPC.
H = 0.1
#: Integration and control step [s] of the Monte Carlo studies (200 Hz).
DT = 5e-3

#: The studies' references, by the name their tables use.
REFERENCES: dict[str, Callable[[], ReferenceTrajectory]] = {
    "circle, omega_r h = 0.1": lambda: circle(radius=1.0, speed=1.0),
    "circle, omega_r h = 0.5": lambda: circle(radius=0.2, speed=1.0),
    "figure-eight": figure_eight,
    "straight line": lambda: line(speed=1.0),
}


def references(*names: str) -> dict[str, ReferenceTrajectory]:
    """Build the references `names` of :data:`REFERENCES`, in that order.

    Parameters
    ----------
    *names : str
        Keys of :data:`REFERENCES`.

    Returns
    -------
    dict of str to ReferenceTrajectory
        The references by name.
    """
    return {name: REFERENCES[name]() for name in names}


def feed_forward_peaks(
    reference: ReferenceTrajectory, t_final: float
) -> tuple[float, float]:
    """Return the largest ``|v_r|`` and ``|omega_r|`` over ``[0, t_final]``.

    The turn rate is at least 0.5 rad/s, so that limits scaled from it leave a
    straight line room to steer.

    Parameters
    ----------
    reference : ReferenceTrajectory
        The reference, sampled at 2001 instants.
    t_final : float
        End of the horizon [s].

    Returns
    -------
    tuple of float
        ``(v_max, omega_max)`` in m/s and rad/s.
    """
    sample = reference(np.linspace(0.0, t_final, 2001))
    return (
        float(np.abs(sample.v).max()),
        max(float(np.abs(sample.omega).max()), 0.5),
    )


def run_case(
    controller: Controller,
    reference: ReferenceTrajectory,
    initial_errors: FloatArray,
    *,
    t_final: float,
    limits: ActuatorLimits | None,
    seed: int,
    executor: Executor | None,
    labels: dict[str, Any],
    checkpoint: Path | None = None,
) -> StudyTable:
    """Run one case of a Monte Carlo study at 200 Hz (:data:`DT`).

    The simulator's warnings (straight line, saturation) are silenced: what
    they warn about is what the studies measure.

    Parameters
    ----------
    controller : Controller
        The controller of every robot.
    reference : ReferenceTrajectory
        The reference.
    initial_errors : ndarray, shape (N, 3)
        One robot-frame initial error per robot.
    t_final : float
        Horizon [s].
    limits : ActuatorLimits or None
        Actuator limits, if any.
    seed : int
        Seed of the noise.
    executor : concurrent.futures.Executor or None
        Runs the chunks.
    labels : dict
        Constant columns naming the case.
    checkpoint : Path, optional
        Where the case keeps its finished chunks (:func:`partial_folder`), so
        that a rerun of an interrupted study resumes them; :func:`write_report`
        removes them with the report.

    Returns
    -------
    StudyTable
        One row per robot.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return monte_carlo(
            controller,
            reference,
            initial_errors,
            t_final=t_final,
            dt=DT,
            limits=limits,
            seed=seed,
            executor=executor,
            labels=labels,
            checkpoint=checkpoint,
        )


class Runs:
    """The simulations of one study, kept until its report: a rerun resumes them.

    ``runs.simulate(...)`` is :func:`~tsfmpc.simulate`, its result saved under
    ``out/.NAME.partial/runs/`` by a hash of every argument (content-addressed:
    another configuration's runs have other names and are never mixed in), and
    loaded instead of run again when an interrupted study is rerun.
    :func:`write_report` removes them with the report.

    Parameters
    ----------
    out : Path
        The study's output folder.
    name : str
        The study's name.
    """

    def __init__(self, out: Path, name: str) -> None:
        self.folder = out / f".{name}.partial" / "runs"

    def simulate(self, *args: Any, **kwargs: Any) -> SimulationResult:
        """Run (or load, when this very run was saved before) :func:`simulate`."""
        text = json.dumps(
            [__version__, args, sorted(kwargs.items())], default=_canonical
        )
        path = self.folder / f"{hashlib.sha256(text.encode()).hexdigest()[:32]}.npz"
        try:
            return SimulationResult.load(path)
        except FileNotFoundError:
            pass  # not run yet
        except (OSError, ValueError):
            path.unlink()  # not whole (the study's own file): run again
        result = simulate(*args, **kwargs)
        self.folder.mkdir(parents=True, exist_ok=True)
        result.save(path)
        return result


def _canonical(value: Any) -> Any:
    """JSON for any argument of a run: arrays by content, objects by fields."""
    if isinstance(value, np.ndarray):
        digest = hashlib.sha256(value.tobytes()).hexdigest()
        return [value.dtype.str, value.shape, digest]
    if isinstance(value, np.random.Generator):
        return {"type": "Generator", "state": value.bit_generator.state}
    if isinstance(value, np.random.SeedSequence):
        return {"entropy": value.entropy, "spawn_key": value.spawn_key}
    if isinstance(value, np.generic):
        return value.item()
    if is_dataclass(value) and not isinstance(value, type):
        return {"type": type(value).__name__, **asdict(value)}
    return {"type": type(value).__name__, **describe(value)}


def partial_folder(out: Path, study: str, labels: dict[str, Any]) -> Path:
    """Where one case of a study keeps its finished chunks until the report."""
    case = "-".join(
        re.sub(r"[^A-Za-z0-9.]+", "_", f"{k}={v}") for k, v in sorted(labels.items())
    )
    return out / f".{study}.partial" / case


def stack(tables: list[StudyTable], metadata: dict[str, Any]) -> StudyTable:
    """Stack tables with the same columns into one.

    Parameters
    ----------
    tables : list of StudyTable
        The cases, in order.
    metadata : dict
        The study's metadata; the cases' metadata goes under ``cases``.

    Returns
    -------
    StudyTable
        All rows.
    """
    names = list(tables[0].columns)
    columns = {k: np.concatenate([t.columns[k] for t in tables]) for k in names}
    return StudyTable(columns, {**metadata, "cases": [t.metadata for t in tables]})


class Rows:
    """A table filled one row at a time, then turned into a :class:`StudyTable`.

    Parameters
    ----------
    *names : str
        The columns, in order.
    """

    def __init__(self, *names: str) -> None:
        self.columns: dict[str, list[Any]] = {name: [] for name in names}

    def add(self, **values: Any) -> None:
        """Append one row.

        Parameters
        ----------
        **values
            One value per column, by name.

        Raises
        ------
        ValueError
            If the names are not the columns.
        """
        if values.keys() != self.columns.keys():
            raise ValueError(
                f"`values` must name the columns {list(self.columns)}, "
                f"got {list(values)}"
            )
        for name, value in values.items():
            self.columns[name].append(value)

    def table(self, metadata: dict[str, Any]) -> StudyTable:
        """Return the rows as a table.

        Parameters
        ----------
        metadata : dict
            How the table was made.

        Returns
        -------
        StudyTable
            One array per column.
        """
        return StudyTable(
            {name: np.asarray(values) for name, values in self.columns.items()},
            metadata,
        )


def quiet(message: str) -> None:
    """Drop a progress message (the studies' default `progress`).

    Parameters
    ----------
    message : str
        Ignored.
    """


def check_study_folder(out: Path, name: str) -> None:
    """Finish a study's report that a killed run committed; refuse a user's files.

    Parameters
    ----------
    out : Path
        The output folder.
    name : str
        The study's name.

    Raises
    ------
    FileExistsError
        If a file the study writes is in `out` and tsfmpc did not write it
        (see :func:`write_report`).
    """
    FileSet(out, name, _report_files(name))


def _report_files(name: str) -> list[str]:
    return [f"{name}.{suffix}" for suffix in ("csv", "json", "png", "md")]


def write_report(
    out: Path, name: str, table: StudyTable, markdown: list[str], figure: Figure
) -> None:
    """Write a study's table, figure and Markdown summary into `out`.

    The four files are one :class:`~tsfmpc._outputs.FileSet`: written into
    ``out/.NAME.partial/files/``, committed by their manifest there, then
    moved into `out` and ``name.manifest.json`` (the four files with their
    SHA-256, the table's metadata, the version) replaced last, never removed
    first. Killed at any point, `out` holds the previous complete study or
    the new one once the next run has finished the moves; the files of the
    study already in `out` are replaced only if that manifest lists them
    (never a user's file of the same name).

    Parameters
    ----------
    out : Path
        The output folder (existing).
    name : str
        The study's name: the files are ``name.csv``, ``name.json``,
        ``name.png`` and ``name.md``.
    table : StudyTable
        The study's table (CSV, metadata as JSON).
    markdown : list of str
        The summary's lines.
    figure : matplotlib.figure.Figure
        The study's figure; saved at 110 dpi and closed.
    """
    import matplotlib.pyplot as plt

    try:
        report = FileSet(out, name, _report_files(name))
        table.to_csv(report.path(f"{name}.csv"))
        save_figure(figure, report.path(f"{name}.png"), dpi=110)
    finally:
        plt.close(figure)
    write_text(report.path(f"{name}.md"), "\n".join(markdown) + "\n")
    report.commit(table.metadata)
    # the finished chunks kept for a resume are not needed once the report is out
    shutil.rmtree(out / f".{name}.partial", ignore_errors=True)
