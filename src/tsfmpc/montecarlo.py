"""Monte Carlo studies over many robots at once, with tidy results.

:func:`monte_carlo` runs one controller on one reference from many initial
errors: the robots are split into chunks, each chunk is one batched
:func:`~tsfmpc.simulate` call (not a Python loop over robots), and the
chunks run in process or through any :class:`concurrent.futures.Executor` the
caller passes (a process pool, a ``dask.distributed`` client's executor, Ray's).
Every robot draws its noise from its own child of one ``SeedSequence`` (robot
``r``: child ``r``), so the same seed gives the same table, bit for bit,
whatever the chunk size and the executor. The result is a
:class:`StudyTable`: one row per robot, a column per parameter and metric,
saved as CSV and loaded again.
"""

from __future__ import annotations

import copy
import csv
import hashlib
import json
import math
import os
import pickle
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, as_completed
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from ._atomic import atomic_file, sha256_of, write_text
from ._typing import FloatArray
from ._validation import as_components, check_positive, check_positive_int
from ._version import __version__
from .protocols import Controller, Reference, Resets
from .simulation import ActuatorLimits, PlantMismatch
from .simulation.run import simulate_options
from .simulation.settings import Options, check_callables, run_length

__all__ = [
    "StudyTable",
    "mean_interval",
    "monte_carlo",
    "poses_from_errors",
    "random_initial_errors",
    "wilson_interval",
]


def wilson_interval(
    successes: int, trials: int, z: float = 1.959964
) -> tuple[float, float]:
    """Return the Wilson score interval of a binomial proportion (95 % default).

    Parameters
    ----------
    successes, trials : int
        Counts, ``0 <= successes <= trials``, ``trials >= 1``.
    z : float, optional
        Normal quantile of the confidence level.

    Returns
    -------
    tuple of float
        ``(low, high)`` in [0, 1].

    Examples
    --------
    >>> [round(v, 4) for v in wilson_interval(8, 10)]
    [0.4902, 0.9433]
    """
    n = check_positive_int(trials, "trials")
    if isinstance(successes, bool) or not isinstance(successes, (int, np.integer)):
        raise TypeError(f"`successes` must be an int, got {successes!r}")
    k = int(successes)
    if not 0 <= k <= n:
        raise ValueError(f"`successes` must be in [0, {n}], got {successes}")
    z = check_positive(z, "z")
    p = k / n
    denominator = 1.0 + z * z / n
    center = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    return max(0.0, center - half), min(1.0, center + half)


def mean_interval(
    values: npt.ArrayLike, level: float = 0.95
) -> tuple[float, float, float]:
    """Return the mean of `values` and its Student-t confidence interval.

    The interval is ``mean +- t_{(1 + level)/2, n-1} s / sqrt(n)`` with ``s``
    the sample standard deviation: the interval over independent runs (seeds)
    of one configuration. A sample with a non-finite value (a diverged run)
    gives ``inf`` or NaN throughout rather than a mean of the rest.

    Parameters
    ----------
    values : array_like, shape (n,)
        At least 2 values.
    level : float, optional
        Confidence level in (0, 1).

    Returns
    -------
    tuple of float
        ``(mean, low, high)``.

    Examples
    --------
    >>> [round(v, 3) for v in mean_interval([1.0, 2.0, 3.0, 4.0])]
    [2.5, 0.446, 4.554]
    """
    from scipy.stats import t as student

    x = np.asarray(values, dtype=np.float64).ravel()
    if x.size < 2:
        raise ValueError(f"`values` must hold at least 2 values, got {x.size}")
    if not 0.0 < level < 1.0:
        raise ValueError(f"`level` must be in (0, 1), got {level}")
    mean = float(x.mean())
    if not np.isfinite(x).all():
        return mean, mean, mean
    half = float(student.ppf(0.5 + 0.5 * level, x.size - 1) * x.std(ddof=1))
    half /= math.sqrt(x.size)
    return mean, mean - half, mean + half


def random_initial_errors(
    n: int,
    rng: np.random.Generator | int,
    bounds: tuple[float, float, float] = (1.0, 1.0, math.pi),
) -> FloatArray:
    """Return `n` uniform initial errors (the basin study's, docs/robustness.md).

    ``|e_x| <= b_x``, ``|e_y| <= b_y`` and ``|e_theta| <= b_theta``.

    Parameters
    ----------
    n : int
        Number of robots.
    rng : numpy.random.Generator or int
        The source (or a seed).
    bounds : tuple of float, optional
        ``(b_x, b_y, b_theta)`` in m, m, rad.

    Returns
    -------
    ndarray, shape (n, 3)
        Robot-frame errors ``(e_x, e_y, e_theta)``.
    """
    n = check_positive_int(n, "n")
    gen = np.random.default_rng(rng)
    b = np.array([check_positive(v, "bounds") for v in bounds])
    return np.asarray((2.0 * gen.random((n, 3)) - 1.0) * b, dtype=np.float64)


def poses_from_errors(
    reference_pose: npt.ArrayLike, errors: npt.ArrayLike
) -> FloatArray:
    """Return the robot poses whose robot-frame tracking errors are `errors`.

    Inverts Eq. (3): ``theta = theta_r - e_theta`` and
    ``p = p_r - R(theta) (e_x, e_y)``.

    Parameters
    ----------
    reference_pose : array_like, shape (3,)
        The reference pose ``(x_r, y_r, theta_r)``.
    errors : array_like, shape (..., 3)
        The wanted errors.

    Returns
    -------
    ndarray, shape (..., 3)
        Poses.
    """
    ref = as_components(reference_pose, "reference_pose", 3, ("x_r", "y_r", "theta_r"))
    e = as_components(errors, "errors", 3, ("e_x", "e_y", "e_theta"))
    th = ref[2] - e[..., 2]
    c, s = np.cos(th), np.sin(th)
    return np.stack(
        [
            ref[0] - (c * e[..., 0] - s * e[..., 1]),
            ref[1] - (s * e[..., 0] + c * e[..., 1]),
            th,
        ],
        -1,
    )


@dataclass(frozen=True)
class StudyTable:
    """A tidy table: one row per run, one column per parameter or metric.

    Parameters
    ----------
    columns : dict of str to ndarray
        Equal-length 1-d columns.
    metadata : dict, optional
        How the table was made (JSON-serializable); saved beside the CSV.
    """

    columns: dict[str, np.ndarray]
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        cols = {str(k): np.asarray(v) for k, v in self.columns.items()}
        lengths = {k: v.shape for k, v in cols.items()}
        if len({v.shape for v in cols.values()}) > 1 or any(
            v.ndim != 1 for v in cols.values()
        ):
            raise ValueError(f"columns must be 1-d and of equal length, got {lengths}")
        object.__setattr__(self, "columns", cols)

    def __len__(self) -> int:
        """Return the number of rows."""
        return len(next(iter(self.columns.values()))) if self.columns else 0

    def __getitem__(self, name: str) -> np.ndarray:
        """Return the column `name`."""
        return self.columns[name]

    def to_csv(self, path: str | Path) -> Path:
        """Write the table as CSV and its metadata as JSON beside it, atomically.

        The pair is one unit: :meth:`from_csv` reads both the old files or
        both the new ones, whenever the writing process is killed. The new
        CSV is written whole beside the old one, the JSON (recording the new
        CSV's SHA-256) replaces the old atomically, which commits the write,
        then the CSV is renamed into place; a read after a kill between the
        last two steps finishes the rename. A CSV edited by hand no longer
        matches its JSON and is refused.

        Parameters
        ----------
        path : str or Path
            The CSV file, suffix ``.csv`` (any case); the metadata goes to the
            same name with ``.json``.

        Returns
        -------
        Path
            The CSV path.

        Raises
        ------
        ValueError
            If the suffix is not ``.csv`` or the metadata is not
            JSON-serializable (checked before anything is written).
        """
        path = _csv_path(path)
        _settle(path)  # a committed write that died before its rename: finish it
        names = list(self.columns)
        dtypes = {n: self.columns[n].dtype.str for n in names}
        try:
            meta_text = json.dumps({"metadata": self.metadata, "dtypes": dtypes})
        except (TypeError, ValueError) as exc:
            raise ValueError(
                f"the table's `metadata` must be JSON-serializable: {exc}"
            ) from None
        # a two-file commit: the new CSV waits beside the old one; writing the
        # JSON (which names the new CSV's hash) is the commit point; the rename
        # after it is redone by `from_csv` if the process died in between
        pending = _pending(path)
        with atomic_file(pending, "w") as f:
            writer = csv.writer(f)
            writer.writerow(names)
            for row in zip(*(self.columns[n].tolist() for n in names), strict=True):
                writer.writerow([repr(v) if isinstance(v, float) else v for v in row])
        meta = {**json.loads(meta_text), "csv_sha256": sha256_of(pending)}
        write_text(path.with_suffix(".json"), json.dumps(meta, indent=2) + "\n")
        os.replace(pending, path)
        return path

    @classmethod
    def from_csv(cls, path: str | Path) -> StudyTable:
        """Read a table written by :meth:`to_csv` (types from its JSON).

        Parameters
        ----------
        path : str or Path
            The CSV file.

        Returns
        -------
        StudyTable
            The table.

        Raises
        ------
        ValueError
            If the files are not such a pair, or the CSV is not the one its
            JSON describes (different writes, or edited).
        """
        path = _csv_path(path)
        meta_path = path.with_suffix(".json")
        try:
            meta = json.loads(meta_path.read_text())
            dtypes = meta["dtypes"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ValueError(
                f"{meta_path} is not the metadata of a StudyTable: {exc}"
            ) from None
        recorded = meta.get("csv_sha256")  # absent in tables from before it
        _settle(path)
        if recorded is not None and recorded != sha256_of(path):
            raise ValueError(
                f"{path} does not match its metadata {meta_path.name} (written by "
                "different runs, or edited): refusing to mix them"
            )
        with path.open(newline="") as f:
            rows = list(csv.reader(f))
        if not rows or set(rows[0]) != set(dtypes):
            raise ValueError(f"{path}: its columns do not match {meta_path.name}")
        names, body = rows[0], rows[1:]
        columns = {}
        for i, name in enumerate(names):
            dtype = np.dtype(dtypes[name])
            values = [r[i] for r in body]
            if dtype.kind == "b":
                columns[name] = np.array([v == "True" for v in values], dtype=bool)
            else:
                columns[name] = np.array(values).astype(dtype)
        return cls(columns, meta["metadata"])

    def summary(self, metric: str, by: Sequence[str] = ()) -> list[dict[str, Any]]:
        """Median and 5-95 % band of `metric`, and the converged fraction, per group.

        Parameters
        ----------
        metric : str
            A numeric column.
        by : sequence of str, optional
            Columns to group by.

        Returns
        -------
        list of dict
            One dict per group: the group keys, ``n``, ``median``, ``p05``,
            ``p95``, ``converged`` (fraction) and its Wilson 95 % interval,
            ``converged_x_theta`` (fraction, if the column exists).
        """
        keys = (
            list(zip(*(self.columns[b].tolist() for b in by), strict=True))
            if by
            else [()] * len(self)
        )
        out = []
        for group in dict.fromkeys(keys):
            mask = np.array([k == group for k in keys])
            values = self.columns[metric][mask].astype(float)
            n = int(mask.sum())
            converged = int(self.columns["converged"][mask].sum())
            low, high = wilson_interval(converged, n)
            partial = self.columns.get("converged_x_theta")
            out.append(
                {
                    **dict(zip(by, group, strict=True)),
                    "n": n,
                    "median": float(np.median(values)),
                    "p05": float(np.percentile(values, 5)),
                    "p95": float(np.percentile(values, 95)),
                    "converged": converged / n,
                    "converged_low": low,
                    "converged_high": high,
                    "converged_x_theta": (
                        float(partial[mask].mean())
                        if partial is not None
                        else float("nan")
                    ),
                }
            )
        return out


class _ChunkStore:
    """Finished chunks of one `monte_carlo` call, one ``.npz`` each.

    The folder is named by a hash of everything that makes the chunks: another
    configuration's chunks live beside, never mixed in.
    """

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        folder.mkdir(parents=True, exist_ok=True)

    def _path(self, k: int) -> Path:
        return self.folder / f"chunk-{k:06d}.npz"

    def load(self, k: int) -> dict[str, FloatArray] | None:
        try:
            with np.load(self._path(k), allow_pickle=False) as data:
                return {name: data[name] for name in data.files}
        except (OSError, ValueError, KeyError):
            return None  # not there, or not whole: computed again

    def save(self, k: int, part: dict[str, FloatArray]) -> None:
        arrays: dict[str, Any] = dict(part)
        with atomic_file(self._path(k)) as f:
            np.savez(f, **arrays)


def _settle(path: Path) -> None:
    """Finish a write whose JSON committed before its CSV's rename; drop others."""
    pending = _pending(path)
    if not pending.exists():
        return
    try:
        recorded = json.loads(path.with_suffix(".json").read_text())["csv_sha256"]
    except (OSError, ValueError, KeyError, TypeError):
        recorded = None
    if recorded is not None and sha256_of(pending) == recorded:
        os.replace(pending, path)
    else:
        pending.unlink()


def _pending(path: Path) -> Path:
    return path.with_name(f".{path.name}.pending")


def _csv_path(path: str | Path) -> Path:
    path = Path(path)
    if path.suffix.lower() != ".csv":
        raise ValueError(f"`path` must end in .csv, got {str(path)!r}")
    return path


def monte_carlo(
    controller: Controller,
    reference: Reference,
    initial_errors: npt.ArrayLike,
    *,
    t_final: float,
    dt: float,
    control_period: float | None = None,
    measurement_noise: npt.ArrayLike = 0.0,
    plant: PlantMismatch | None = None,
    limits: ActuatorLimits | None = None,
    seed: int = 0,
    chunk_size: int = 1000,
    executor: Executor | None = None,
    tolerance: float = 1e-3,
    labels: dict[str, Any] | None = None,
    progress: Callable[[str], None] | None = None,
    checkpoint: str | Path | None = None,
) -> StudyTable:
    """Run `controller` on `reference` from many initial errors; one row each.

    Parameters
    ----------
    controller : Controller
        Any controller; picklable if `executor` runs in other processes.
    reference : callable
        The reference (the built-ins pickle).
    initial_errors : array_like, shape (N, 3)
        Robot-frame errors ``(e_x, e_y, e_theta)`` at ``t = 0``.
    t_final, dt, control_period, measurement_noise, plant, limits
        As for :func:`~tsfmpc.simulate`, validated once into
        :class:`~tsfmpc.simulation.settings.Options` that every chunk receives
        (each chunk is one batched simulation and resets the controller).
    seed : int, optional
        Seeds the noise: robot ``r`` draws from child ``r`` of
        ``SeedSequence(seed)`` (``spawn_key=(r,)``), the nominal robot of
        every chunk from ``SeedSequence(seed)`` itself.
    chunk_size : int, optional
        Robots per batched simulation.
    executor : concurrent.futures.Executor, optional
        Runs the chunks (``executor.map``); default: in this process.
    tolerance : float, optional
        "Converged": over the last 10 % of the horizon, every error component
        within `tolerance` (m, rad) of the error of a robot started on the
        reference (simulated in every chunk). Against that robot rather than
        against zero, so that the law's own sampled-data error (4e-3 m on the
        figure-eight at 200 Hz) does not count as non-convergence; the absolute
        tail error is the column ``tail_max_error``.
    labels : dict, optional
        Constant columns to add (e.g. the controller's and the study's names).
    progress : callable, optional
        Called with a message per finished chunk.
    checkpoint : str or Path, optional
        A folder that keeps every finished chunk (written atomically as it
        completes, with the hash of the configuration): a rerun with the same
        arguments skips the chunks found there, so an interrupted study loses
        at most the chunks that were running, and gives the table an
        uninterrupted run gives, bit for bit (each robot has its own noise
        stream). A folder holding another configuration's chunks is refused.

    Returns
    -------
    StudyTable
        Columns ``robot, e0_x, e0_y, e0_theta, converged, converged_x_theta
        (e_x and e_theta only: what the paper's law achieves on straight lines),
        diverged, tail_max_error, tail_deviation, tail_rmse_position, final_e_x,
        final_e_y, final_e_theta, saturated_fraction`` (of the robot's commands) and
        the labels.
    """
    e0 = as_components(initial_errors, "initial_errors", 3, ("e_x", "e_y", "e_theta"))
    if e0.ndim != 2:
        raise ValueError(f"`initial_errors` must have shape (N, 3), got {e0.shape}")
    if len(e0) == 0:
        raise ValueError("`initial_errors` must hold at least one robot, got none")
    size = check_positive_int(chunk_size, "chunk_size")
    tolerance = check_positive(tolerance, "tolerance")
    check_callables(controller, reference)
    options = Options(
        t_final=t_final,
        dt=dt,
        control_period=control_period,
        measurement_noise=measurement_noise,
        plant=plant,
        limits=limits,
    )
    run_length(options, reference)  # a t_final that is no multiple of dt
    mismatch = getattr(options.plant, "mismatch", None)
    if mismatch is not None and any(np.ndim(g) for g in asdict(mismatch).values()):
        raise ValueError(
            "`plant` must have one gain for every robot of a study (per-robot gains "
            "are a batch of `simulate`, not of `monte_carlo`)"
        )
    reserved = {"robot", "e0_x", "e0_y", "e0_theta", *_METRIC_COLUMNS}
    clash = sorted(reserved & set(labels or {}))
    if clash:
        raise ValueError(f"`labels` must not name the table's own columns, got {clash}")
    starts = range(0, len(e0), size)
    root = int(seed)
    q_start = np.asarray(reference(0.0).q)
    jobs = [
        (
            controller,
            reference,
            # first robot on the reference: the nominal one of the chunk
            poses_from_errors(q_start, np.vstack([np.zeros(3), e0[i : i + size]])),
            [np.random.SeedSequence(root)]
            + [
                np.random.SeedSequence(root, spawn_key=(r,))
                for r in range(i, min(i + size, len(e0)))
            ],
            options,
            tolerance,
        )
        for i in starts
    ]
    store = None
    if checkpoint is not None:
        try:  # everything that makes the chunks what they are
            recipe = pickle.dumps((controller, reference, options, tolerance, size))
        except (pickle.PicklingError, TypeError, AttributeError) as exc:
            raise TypeError(
                "`checkpoint` needs a controller and reference that pickle (the "
                f"built-ins do): {exc}"
            ) from None
        digest = hashlib.sha256(recipe)
        digest.update(e0.tobytes())
        digest.update(f"{int(seed)} {__version__}".encode())
        store = _ChunkStore(Path(checkpoint) / digest.hexdigest()[:24])
    parts: dict[int, dict[str, FloatArray]] = {}
    if store is not None:
        parts = {k: part for k in range(len(jobs)) if (part := store.load(k))}
    todo = [k for k in range(len(jobs)) if k not in parts]

    def finished(k: int, part: dict[str, FloatArray]) -> None:
        parts[k] = part
        if store is not None:
            store.save(k, part)
        if progress is not None:
            progress(f"chunk {len(parts)}/{len(jobs)} done")

    if executor is None:
        for k in todo:
            finished(k, _chunk_job(jobs[k]))
    else:  # as they complete: a killed study keeps every chunk that finished
        futures = {executor.submit(_chunk_job, jobs[k]): k for k in todo}
        for future in as_completed(futures):
            finished(futures[future], future.result())
    ordered = [parts[k] for k in range(len(jobs))]
    metrics = {name: np.concatenate([p[name] for p in ordered]) for name in ordered[0]}
    columns: dict[str, np.ndarray] = {
        "robot": np.arange(len(e0)),
        "e0_x": e0[:, 0],
        "e0_y": e0[:, 1],
        "e0_theta": e0[:, 2],
        **metrics,
    }
    for name, value in (labels or {}).items():
        columns[name] = np.full(len(e0), value)
    metadata = {
        "seed": int(seed),
        "chunk_size": size,
        "tolerance": tolerance,
        "t_final": t_final,
        "dt": dt,
        "control_period": control_period,
        "measurement_noise": options.measurement_noise.tolist(),
        "labels": labels or {},
    }
    return StudyTable(columns, metadata)


_METRIC_COLUMNS = (
    "converged",
    "converged_x_theta",
    "diverged",
    "tail_max_error",
    "tail_deviation",
    "tail_rmse_position",
    "final_e_x",
    "final_e_y",
    "final_e_theta",
    "saturated_fraction",
)


def _chunk_job(job: tuple[Any, ...]) -> dict[str, FloatArray]:
    """Metrics of one chunk's robots ``q0[1:]``; ``q0[0]`` is the nominal robot."""
    controller, reference, q0, seeds, options, tolerance = job
    if isinstance(controller, Resets):  # its own copy: chunks may share a thread
        controller = copy.deepcopy(controller)
    _, n_steps = run_length(options, reference)
    # about 200 records per run: the largest divisor of the steps up to n / 200
    wanted = max(1, n_steps // 200)
    every = next(d for d in range(wanted, 0, -1) if n_steps % d == 0)
    res = simulate_options(
        controller,
        reference,
        q0,
        replace(options, record_every=every),
        rng=seeds,  # one stream per robot: the table does not depend on chunking
        ignore_errors=True,
    )
    # a diverged robot is stopped and its rows are NaN: every metric below is
    # then NaN or False for it, and `diverged` says why
    diverged = ~np.asarray(res.success)[1:]
    tail = res.t >= 0.9 * res.t[-1]
    e = res.e[tail]  # (time, robot, 3); robot 0 is the nominal one
    deviation = np.abs(e[:, 1:] - e[:, :1]).max(axis=0)  # (robot, 3)
    worst = np.abs(e[:, 1:]).max(axis=(0, 2))
    # each robot's mean over its own contiguous row: the summation order (and so
    # the last bit) does not depend on how many robots share the chunk
    squared = np.ascontiguousarray((e[:, 1:, 0] ** 2 + e[:, 1:, 1] ** 2).T)
    rmse = np.sqrt(squared.mean(axis=1))
    n = len(q0) - 1
    inf = np.full(n, np.inf)
    return {
        "converged": ~diverged & (deviation.max(axis=-1) < tolerance),
        "converged_x_theta": ~diverged
        & (np.maximum(deviation[:, 0], deviation[:, 2]) < tolerance),
        "diverged": diverged,
        "tail_max_error": np.where(diverged, inf, worst),
        "tail_deviation": np.where(diverged, inf, deviation.max(axis=-1)),
        "tail_rmse_position": np.where(diverged, inf, rmse),
        "final_e_x": res.e[-1, 1:, 0],
        "final_e_y": res.e[-1, 1:, 1],
        "final_e_theta": res.e[-1, 1:, 2],
        "saturated_fraction": (
            np.zeros(n)
            if res.metadata["saturated_fraction_per_robot"] is None
            else np.asarray(res.metadata["saturated_fraction_per_robot"][1:])
        ),
    }
