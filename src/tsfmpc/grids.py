"""The mismatch study's radius x track grid, read by the study and its figure.

Below both :mod:`tsfmpc.studies.mismatch` (its Markdown) and
:mod:`tsfmpc.plotting.studies` (its figure), so that neither imports the
other and both report the same boxes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ._typing import BoolArray, FloatArray

if TYPE_CHECKING:
    from .montecarlo import StudyTable

__all__ = ["RadiusTrackGrid", "radius_track_grids"]


@dataclass(frozen=True)
class RadiusTrackGrid:
    """One case of panel (a): the steady-state RMSE over the plant grid.

    The study's Markdown and :func:`tsfmpc.plotting.studies.plot_mismatch`
    read the panel through this class, so that they report the same boxes.

    Parameters
    ----------
    case : str
        The reference and the controller, e.g. ``"figure-eight, TS-FMPC"``.
    ratios : ndarray, shape (m,)
        The grid of ``r / r_hat``, which is also that of ``l / l_hat``.
    rmse : ndarray, shape (m, m)
        The RMSE [m] at ``r / r_hat = ratios[i]``, ``l / l_hat = ratios[j]``;
        not finite where the robot diverged.
    """

    case: str
    ratios: FloatArray
    rmse: FloatArray

    @property
    def nominal(self) -> float:
        """The RMSE [m] of the nominal plant (the cell nearest 1, 1)."""
        i = np.argmin(np.abs(self.ratios - 1.0))
        return float(self.rmse[i][i])

    @property
    def converged_rmse(self) -> FloatArray:
        """The RMSE [m], NaN where the robot diverged."""
        return np.where(np.isfinite(self.rmse), self.rmse, np.nan)

    @property
    def diverged(self) -> BoolArray:
        """The cells where the robot diverged."""
        return ~np.isfinite(self.rmse)

    def within(self, limit: float) -> BoolArray:
        """Return the cells that converged to an RMSE of at most `limit`.

        Parameters
        ----------
        limit : float
            RMSE [m].

        Returns
        -------
        ndarray of bool, shape (m, m)
            The cells.
        """
        return np.isfinite(self.rmse) & (self.rmse <= limit)

    def box(self, limit: float) -> float:
        """Return the largest ``d`` with every cell in ``[1 - d, 1 + d]^2`` within.

        Parameters
        ----------
        limit : float
            RMSE [m] (see :meth:`within`).

        Returns
        -------
        float
            The half-width ``d`` of the box (0 if the nominal cell fails).
        """
        return _tolerated_box(self.ratios, self.within(limit))

    def describe_box(self, half: float) -> str:
        """Return a box's half-width as text, e.g. ``"+-15%"``.

        Parameters
        ----------
        half : float
            The half-width (from :meth:`box`).

        Returns
        -------
        str
            ``"+-15%"``, or ``"< +-5% (grid step)"`` for 0.
        """
        step = float(np.diff(self.ratios).min())
        return f"+-{half:.0%}" if half > 0 else f"< +-{step:.0%} (grid step)"


def radius_track_grids(table: StudyTable) -> list[RadiusTrackGrid]:
    """Return panel (a) of a mismatch table: one grid per reference and controller.

    Parameters
    ----------
    table : StudyTable
        A table of :func:`tsfmpc.studies.mismatch.mismatch`.

    Returns
    -------
    list of RadiusTrackGrid
        In the table's order.
    """
    panel = table["panel"] == "radius-track"
    grids = []
    for case in dict.fromkeys(table["reference"][panel].tolist()):
        m = panel & (table["reference"] == case)
        r, ell = table["radius_ratio"][m], table["track_ratio"][m]
        ratios = np.unique(r)
        z = np.full((len(ratios), len(ratios)), np.nan)
        for a, b, v in zip(r, ell, table["value"][m], strict=True):
            z[np.searchsorted(ratios, a), np.searchsorted(ratios, b)] = v
        grids.append(RadiusTrackGrid(case, ratios, z))
    return grids


def _tolerated_box(ratios: FloatArray, ok: BoolArray) -> float:
    """Largest half-width d with every grid cell in [1 - d, 1 + d]^2 ok."""
    best = 0.0
    for d in sorted({abs(float(v) - 1.0) for v in ratios}):
        inside = (np.abs(ratios[:, None] - 1.0) <= d + 1e-12) & (
            np.abs(ratios[None, :] - 1.0) <= d + 1e-12
        )
        if np.all(ok[inside]):
            best = d
        else:
            break
    return best
