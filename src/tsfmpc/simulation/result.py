"""The record of a closed-loop run, per robot, and its persistence."""

from __future__ import annotations

import enum
import json
from dataclasses import dataclass, field
from dataclasses import fields as dataclass_fields
from pathlib import Path
from typing import Any

import numpy as np

from .._atomic import atomic_file
from .._kernels import error_components, split
from .._ops import ARRAY
from .._typing import BoolArray, FloatArray
from ..protocols import ReferenceSample

__all__ = ["Failure", "SimulationError", "SimulationResult", "Status", "describe"]


class Status(str, enum.Enum):
    """How a simulation ended (for each robot)."""

    SUCCESS = "SUCCESS"
    DIVERGED = "DIVERGED"
    #: The plant reported the robot failed (tipped over, left the floor...).
    PLANT_FAILED = "PLANT_FAILED"

    def __str__(self) -> str:
        """Return the value, so that numpy compares arrays of statuses elementwise."""
        return self.value


@dataclass(frozen=True)
class Failure:
    """Why and when one robot of a run was stopped.

    Parameters
    ----------
    robot : int
        Its index in the batch (0 for a single robot).
    t : float
        The control sample at which it was stopped, s.
    reason : str
        What happened.
    """

    robot: int
    t: float
    reason: str


@dataclass(frozen=True)
class SimulationResult:
    """The record of a closed-loop run.

    ``...`` below is empty for one robot and ``(N,)`` for a batch. A robot
    that diverged is stopped at the control sample where that was detected
    and its rows after that time are NaN; the others run to the end. The
    record ends at ``t_final``, or where the last robot was stopped.

    Attributes
    ----------
    t : ndarray, shape (n+1,)
        Recorded times in s.
    q : ndarray, shape (n+1, ..., 3)
        True robot pose.
    q_ref : ndarray, shape (n+1, 3)
        Reference pose.
    v_ref, omega_ref : ndarray, shape (n+1,)
        Reference speed and turn rate.
    e : ndarray, shape (n+1, ..., 3)
        True tracking error, Eq. (3), ``e_theta`` wrapped.
    u : ndarray, shape (n, ..., 2)
        Commanded input held over ``[t[k], t[k] + dt)`` (recorded at ``t[k]``):
        one sample fewer than `t`, as nothing is commanded at the last time
        (pair ``u`` with ``t[:-1]``, or draw it as steps).
    q_measured : ndarray, shape (n, ..., 3)
        The pose the controller last saw at ``t[k]`` (true pose plus noise).
    success : bool or ndarray of bool, shape (N,)
        Per robot: False when it was stopped (with ``ignore_errors=True``).
    status : Status or ndarray of Status, shape (N,)
        Per robot: ``SUCCESS``, ``DIVERGED`` (non-finite or beyond the
        divergence bound) or ``PLANT_FAILED`` (the plant reported a failure,
        named in its :class:`Failure`).
    message : str
        What happened, naming the failed robots with time and reason.
    failures : tuple of Failure
        One entry per stopped robot, in robot order.
    metadata : dict
        Parameters, seed and library version (JSON-serializable).
    q_odometry : ndarray, shape (n+1, ..., 3), or None
        The pose the plant's wheel odometry reported, when it reports one.
    """

    t: FloatArray
    q: FloatArray
    q_ref: FloatArray
    v_ref: FloatArray
    omega_ref: FloatArray
    e: FloatArray
    u: FloatArray
    q_measured: FloatArray
    success: bool | BoolArray = True
    status: Any = Status.SUCCESS
    message: str = ""
    failures: tuple[Failure, ...] = ()
    metadata: dict[str, Any] = field(default_factory=dict)
    q_odometry: FloatArray | None = None

    _ARRAYS = ("t", "q", "q_ref", "v_ref", "omega_ref", "e", "u", "q_measured")
    #: Written into every file; :meth:`load` refuses other formats.
    FORMAT = "tsfmpc.SimulationResult/2"

    @property
    def all_succeeded(self) -> bool:
        """True when every robot ran to the end."""
        return bool(np.all(self.success))

    @property
    def failed_robots(self) -> list[int]:
        """Indices of the robots that were stopped."""
        return [f.robot for f in self.failures]

    def select(self, robots: Any) -> SimulationResult:
        """Return the record of some robots of a batch (e.g. ``result.success``).

        Parameters
        ----------
        robots : array_like of int or bool
            Indices, or a mask of shape ``(N,)``.

        Returns
        -------
        SimulationResult
            The same run restricted to those robots, their failures renumbered.

        Examples
        --------
        The metrics of the robots that ran to the end:
        ``summarize(result.select(result.success))``.
        """
        if np.ndim(self.success) != 1:
            raise ValueError("`select` needs a batch result (q of shape (n, N, 3))")
        index = np.arange(np.size(self.success))[np.asarray(robots)]
        index = np.atleast_1d(index)
        renumber = {int(old): new for new, old in enumerate(index.tolist())}
        return SimulationResult(
            t=self.t,
            q=self.q[:, index],
            q_ref=self.q_ref,
            v_ref=self.v_ref,
            omega_ref=self.omega_ref,
            e=self.e[:, index],
            u=self.u[:, index],
            q_measured=self.q_measured[:, index],
            success=np.asarray(self.success)[index],
            status=self.status[index],
            message=self.message,
            failures=tuple(
                Failure(renumber[f.robot], f.t, f.reason)
                for f in self.failures
                if f.robot in renumber
            ),
            metadata=self.metadata,
            q_odometry=None if self.q_odometry is None else self.q_odometry[:, index],
        )

    @classmethod
    def from_poses(
        cls,
        t: FloatArray,
        q: FloatArray,
        u: FloatArray,
        reference: Any,
        *,
        message: str = "",
        metadata: dict[str, Any] | None = None,
    ) -> SimulationResult:
        """Return the record of measured poses (a robot's log, a recording).

        The reference and the tracking error are evaluated at `t`; the poses
        are both ``q`` and ``q_measured`` (what was measured is all there is).

        Parameters
        ----------
        t : ndarray, shape (n,)
            Times of the poses in the reference's time, s.
        q : ndarray, shape (n, 3)
            The poses.
        u : ndarray, shape (n - 1, 2)
            The command issued at each pose but the last.
        reference : callable
            ``reference(t) -> ReferenceSample``.
        message : str, optional
            What the record is.
        metadata : dict, optional
            JSON-serializable metadata.

        Returns
        -------
        SimulationResult
            The record, for the metrics and the plots.
        """
        ref = reference(t)
        e = np.stack(error_components(*split(q), *split(ref.q), ARRAY), -1)
        return cls(
            t=t,
            q=q,
            q_ref=ref.q,
            v_ref=ref.v,
            omega_ref=ref.omega,
            e=e,
            u=u,
            q_measured=q[:-1],
            message=message,
            metadata={} if metadata is None else metadata,
        )

    def save(self, path: str | Path) -> Path:
        """Save the arrays and the JSON metadata to an ``.npz`` file, atomically.

        The file is written beside the target and renamed over it once
        complete, so an interrupted save leaves any earlier file intact.

        Parameters
        ----------
        path : str or Path
            Target file; ``.npz`` is appended if missing.

        Returns
        -------
        Path
            The file written.
        """
        path = Path(path)
        if path.suffix.lower() != ".npz":
            path = path.with_suffix(path.suffix + ".npz")
        batch = np.ndim(self.success) == 1
        info = {
            "format": self.FORMAT,
            "success": np.asarray(self.success).tolist(),
            "status": (
                [Status(s).value for s in self.status]
                if batch
                else Status(self.status).value
            ),
            "message": self.message,
            "failures": [
                {"robot": f.robot, "t": f.t, "reason": f.reason} for f in self.failures
            ],
            "metadata": self.metadata,
        }
        arrays = {name: getattr(self, name) for name in self._ARRAYS}
        if self.q_odometry is not None:
            arrays["q_odometry"] = self.q_odometry
        with atomic_file(path) as f:
            np.savez(f, info=np.array(json.dumps(info)), **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> SimulationResult:
        """Load a result written by :meth:`save`, checking what it reads.

        Parameters
        ----------
        path : str or Path
            The ``.npz`` file.

        Returns
        -------
        SimulationResult
            Equal, array for array, to the saved one.

        Raises
        ------
        ValueError
            If the file is not a saved result (another kind of file, a newer
            format, arrays whose shapes or types do not fit together, or
            malformed metadata); the message says which.
        """
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                info = json.loads(str(data["info"]))
                arrays = {name: data[name] for name in cls._ARRAYS}
                odometry = data["q_odometry"] if "q_odometry" in data.files else None
        except FileNotFoundError:
            raise
        except (OSError, ValueError, KeyError) as exc:
            raise ValueError(
                f"{path} is not a saved SimulationResult (.npz written by "
                f"SimulationResult.save): {exc}"
            ) from None
        if not isinstance(info, dict):
            raise ValueError(f"{path}: its `info` record is not a JSON object")
        fmt = str(info.get("format", "tsfmpc.SimulationResult/1"))
        kind, _, major = fmt.partition("/")
        if kind != "tsfmpc.SimulationResult" or not major.isdigit():
            raise ValueError(f"{path}: unknown file format {fmt!r}")
        if int(major) > int(cls.FORMAT.rsplit("/", 1)[1]):
            raise ValueError(
                f"{path} was written by a newer tsfmpc (format {fmt}); this version "
                f"reads up to {cls.FORMAT}: upgrade tsfmpc"
            )
        _check_record(path, arrays)
        if odometry is not None and (
            odometry.dtype != np.float64 or odometry.shape != arrays["q"].shape
        ):
            raise ValueError(
                f"{path}: `q_odometry` must be float64 of shape {arrays['q'].shape}, "
                f"got {odometry.dtype} {odometry.shape}"
            )
        batch = arrays["q"].ndim == 3
        try:
            success, status = _outcome(info, len(arrays["q"][0]) if batch else None)
            failures = tuple(
                Failure(int(f["robot"]), float(f["t"]), str(f["reason"]))
                for f in info.get("failures", ())
            )
            message, metadata = info["message"], info["metadata"]
            if not isinstance(message, str) or not isinstance(metadata, dict):
                raise TypeError("`message` must be a str and `metadata` a dict")
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{path}: malformed result record: {exc}") from None
        return cls(
            **arrays,
            success=success,
            status=status,
            message=message,
            failures=failures,
            metadata=metadata,
            q_odometry=odometry,
        )

    @property
    def saturated_fraction(self) -> float:
        """Fraction of (robot, control sample) commands an actuator limit changed."""
        return float(self.metadata.get("saturated_fraction", 0.0))

    @property
    def reference(self) -> ReferenceSample:
        """The recorded reference as one :class:`ReferenceSample` over time."""
        return ReferenceSample.trusted(self.t, self.q_ref, self.v_ref, self.omega_ref)


class SimulationError(RuntimeError):
    """A run in which robots diverged; ``result`` holds the whole record.

    Parameters
    ----------
    message : str
        What happened, naming the robots.
    result : SimulationResult
        The record (as with ``ignore_errors=True``).
    """

    def __init__(self, message: str, result: SimulationResult) -> None:
        super().__init__(message)
        self.result = result


def _check_record(path: Path, arrays: dict[str, Any]) -> None:
    """Raise unless the arrays are float64 with shapes that fit one run."""
    for name, arr in arrays.items():
        if arr.dtype != np.float64:
            raise ValueError(f"{path}: `{name}` must be float64, got {arr.dtype}")
    t, q = arrays["t"], arrays["q"]
    n = len(t)
    if t.ndim != 1 or n < 1 or q.ndim not in (2, 3) or q.shape[-1] != 3:
        raise ValueError(f"{path}: `t` {t.shape} and `q` {q.shape} are not a record")
    batch = q.shape[1:-1]
    expected = {
        "q": (n, *batch, 3),
        "q_ref": (n, 3),
        "v_ref": (n,),
        "omega_ref": (n,),
        "e": (n, *batch, 3),
        "u": (n - 1, *batch, 2),
        "q_measured": (n - 1, *batch, 3),
    }
    for name, shape in expected.items():
        if arrays[name].shape != shape:
            raise ValueError(
                f"{path}: `{name}` must have shape {shape} for {n} records, "
                f"got {arrays[name].shape}"
            )


def _outcome(info: dict[str, Any], n_robots: int | None) -> tuple[Any, Any]:
    """Return the per-robot (batch) or single success and status of a record."""
    success = info["success"]
    if n_robots is None:
        if not isinstance(success, bool):
            raise TypeError(f"`success` must be a bool, got {success!r}")
        return success, Status(info["status"])
    if not (
        isinstance(success, list)
        and len(success) == n_robots
        and all(isinstance(v, bool) for v in success)
    ):
        raise TypeError(f"`success` must be {n_robots} bools, got {success!r}")
    status = info["status"]
    if not isinstance(status, list) or len(status) != n_robots:
        raise TypeError(f"`status` must list {n_robots} values, got {status!r}")
    return np.array(success), status_array([Status(v) for v in status])


def status_array(values: list[Status]) -> Any:
    """Return a 1-d object array of :class:`Status` (``==`` compares per robot)."""
    out = np.empty(len(values), dtype=object)
    out[:] = values
    return out


def describe(obj: object) -> Any:
    """Describe a controller or reference as JSON-serializable data."""
    name = type(obj).__name__
    if hasattr(obj, "__dataclass_fields__"):
        fields: dict[str, Any] = {}
        for key in (f.name for f in dataclass_fields(obj)):  # type: ignore[arg-type]
            if key.startswith("_"):
                continue  # private, derived state (compiled rule bases...)
            value = getattr(obj, key)
            if isinstance(value, (int, float, str, bool, type(None), list)):
                fields[key] = value
            elif isinstance(value, dict):
                fields[key] = json.loads(json.dumps(value, default=str))
            elif hasattr(value, "__dataclass_fields__"):
                fields[key] = describe(value)
        if name == "ReferenceTrajectory":
            return {"type": getattr(obj, "name", name), **fields.get("params", {})}
        return {"type": name, **fields}
    return {"type": name}
