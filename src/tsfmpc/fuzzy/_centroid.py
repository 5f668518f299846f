"""Exact centroids of Mamdani aggregates of clipped trapezoids.

The aggregate ``f(x) = max_k min(cut_k, T_k(x))`` of trapezoidal sets
``T_k = (a_k, b_k, c_k, d_k)`` (triangles have ``b == c``) on a universe
``[lo, hi]`` is piecewise linear, so its centroid has a closed form. Two
algorithms compute it:

* `chain_centroid` (and `chain_centroid_one` on Python floats): for the usual
  partitions, where each set overlaps only its neighbours, the falling side of
  one over the rising side of the next. Then ``max(f_k, f_k+1) = f_k + f_k+1
  - min(f_k, f_k+1)`` with ``min`` a clipped triangle on the overlap, and the
  area and moment are sums of polygon integrals: O(K) work, no sorting.
* `breakpoint_centroid`: any trapezoids. The breakpoints of ``f`` are each
  clipped set's corners ``a, a + cut (b - a), d - cut (d - c), d`` and the
  crossings of the lines carrying the pieces (rise, plateau, fall) of two
  sets. Between sorted breakpoints ``f`` is linear, so with the midpoint
  value ``f(m)`` and slope ``g`` of an interval of width ``w``::

      int f dx = w f(m),        int x f dx = w m f(m) + g w^3 / 12

  exactly; a vertical side (``a == b``) is a jump at a breakpoint and needs no
  special case, and extra breakpoints only split a linear piece. O(M^2)
  breakpoints for the M sets that fire.

Tests check both against each other, against closed forms and a fine grid,
and against the sampled (scikit-fuzzy) centroid as its resolution grows.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from .._typing import BoolArray, FloatArray

__all__ = [
    "Chain",
    "breakpoint_centroid",
    "chain_centroid",
    "chain_centroid_one",
    "chain_of",
]


class Chain(NamedTuple):
    """Terms sorted by position, in the layout the chain centroid needs."""

    order: tuple[int, ...]  # term indices, left to right
    params: FloatArray  # (K, 4) trapezoids in that order
    overlapping: npt.NDArray[np.intp]  # (P,): term k (in order) overlaps term k + 1
    triangles: FloatArray  # (P, 4): the overlap triangle (a, apex, d, height)
    rows: tuple[tuple[float, float, float, float], ...]  # params as floats
    triangle_of: tuple[tuple[float, float, float, float] | None, ...]  # by k + 1
    # area and moment as polynomials in the cut: see _polygon_coefficients
    term_polynomials: FloatArray  # (3K, 2)
    overlap_polynomials: FloatArray  # (3P, 2)


def chain_of(params: FloatArray, lo: float, hi: float) -> Chain | None:
    """Return the chain layout of the terms, or None if they do not form one.

    A chain: supports inside ``[lo, hi]``; sorted by their left foot, each set
    overlaps at most the next one, on its own falling side and the next one's
    rising side (``c_k <= a_k+1`` and ``d_k <= b_k+1``); no point is in three
    supports.
    """
    order = tuple(int(k) for k in np.lexsort((params[:, 3], params[:, 0])))
    p = params[list(order)]
    a, b, c, d = p.T
    if a.min() < lo or d.max() > hi:
        return None
    overlaps = d[:-1] > a[1:]
    fits = (c[:-1] <= a[1:]) & (d[:-1] <= b[1:])
    if np.any(overlaps & ~fits) or np.any(d[:-2] > a[2:]):
        return None
    k = np.flatnonzero(overlaps)
    # min of the falling side of k and the rising side of k + 1: a triangle
    # on the overlap (a_k+1, d_k) whose apex is where the two lines cross
    fall_w, rise_w = d[k] - c[k], b[k + 1] - a[k + 1]
    apex = (d[k] * rise_w + a[k + 1] * fall_w) / (rise_w + fall_w)
    height = (d[k] - a[k + 1]) / (rise_w + fall_w)
    triangles = np.stack([a[k + 1], apex, d[k], height], -1)
    rows = tuple((float(r[0]), float(r[1]), float(r[2]), float(r[3])) for r in p)
    triangle_of: list[tuple[float, float, float, float] | None] = [None] * len(p)
    for n, (lo_t, apex_t, hi_t, height_t) in zip(k, triangles.tolist(), strict=True):
        triangle_of[n + 1] = (lo_t, apex_t, hi_t, height_t)
    return Chain(
        order,
        p,
        k,
        triangles,
        rows,
        tuple(triangle_of),
        _polygon_coefficients(a, b, c, d, np.ones_like(a)),
        _polygon_coefficients(
            triangles[:, 0],
            triangles[:, 1],
            triangles[:, 1],
            triangles[:, 2],
            triangles[:, 3],
        ),
    )


def _polygon_coefficients(
    a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray, height: FloatArray
) -> FloatArray:
    """Coefficients of `_polygon` as polynomials in the cut ``z`` (rows, per set).

    With ``A = b - a``, ``D = d - c``, ``W = d - a`` and ``t = z / H``, the
    clipped polygon has ``area = z W - z t (A + D) / 2`` and ``moment = z (m0 +
    m1 t + m2 t^2)`` where ``m0 = W (a + d) / 2``, ``m1 = (a A + d D + W (A - D)
    - (A + D)(a + d)) / 2`` and ``m2 = -(A^2 - D^2) / 6``. Returned as the
    coefficients of ``z, z^2, z^3`` for (area, moment), so that a batch needs a
    single matrix product.
    """
    rise, fall, width = b - a, d - c, d - a
    m0 = width * (a + d) / 2.0
    m1 = (a * rise + d * fall + width * (rise - fall) - (rise + fall) * (a + d)) / 2.0
    m2 = -(rise**2 - fall**2) / 6.0
    area = np.concatenate([width, -(rise + fall) / (2.0 * height), 0.0 * width])
    moment = np.concatenate([m0, m1 / height, m2 / height**2])
    return np.stack([area, moment], -1)  # (3K, 2): rows for z, z^2, z^3


def _polygon(a: Any, b: Any, c: Any, d: Any, z: Any, height: Any = 1.0) -> Any:
    """Area and moment of ``min(z, height * T)`` for a trapezoid ``T``.

    With ``t = z / height <= 1`` the polygon is ``(a, 0), (l, z), (r, z),
    (d, 0)`` where ``l = a + t (b - a)`` and ``r = d - t (d - c)``: a rising
    triangle, a rectangle and a falling triangle.
    """
    t = z / height
    left = a + t * (b - a)
    right = d - t * (d - c)
    rise, top, fall = left - a, right - left, d - right
    area = z * (0.5 * (rise + fall) + top)
    moment = z * (
        rise * (a + 2.0 * left) / 6.0
        + top * (left + right) / 2.0
        + fall * (2.0 * right + d) / 6.0
    )
    return area, moment


def chain_centroid(chain: Chain, cut: FloatArray) -> tuple[FloatArray, BoolArray]:
    """Exact centroid for a chain of terms, vectorized over ``cut (..., K)``.

    Returns the centroid (0 where nothing fired) and the empty mask.
    """
    lead = cut.shape[:-1]
    # 2-d so that the products below are single BLAS calls (a stacked matmul
    # over several leading axes is several times slower)
    z = np.clip(cut.reshape(-1, cut.shape[-1])[:, list(chain.order)], 0.0, 1.0)
    area, moment = _polynomial_integrals(z, chain.term_polynomials)
    k = chain.overlapping
    if len(k):
        height = chain.triangles[:, 3]
        gamma = np.minimum(np.minimum(z[:, k], z[:, k + 1]), height)
        area_o, moment_o = _polynomial_integrals(gamma, chain.overlap_polynomials)
        area = area - area_o
        moment = moment - moment_o
    # every set has a positive width, so the area is positive iff a set fired
    empty = area <= 0.0
    value = moment / (area + empty) * ~empty
    return value.reshape(lead), empty.reshape(lead)


def _polynomial_integrals(
    z: FloatArray, coefficients: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Return the summed area and moment of clipped polygons at cuts ``z``."""
    k = z.shape[-1]
    z2 = z * z
    # three (N, K) @ (K, 2) products: faster than one on concatenated powers
    integrals = (
        z @ coefficients[:k]
        + z2 @ coefficients[k : 2 * k]
        + (z2 * z) @ coefficients[2 * k :]
    )
    return integrals[:, 0], integrals[:, 1]


def chain_centroid_one(chain: Chain, cut: list[float]) -> float | None:
    """`chain_centroid` for one sample on Python floats; None if nothing fired."""
    area = moment = previous = 0.0
    for k, row, triangle in zip(
        chain.order, chain.rows, chain.triangle_of, strict=True
    ):
        z = cut[k]
        if z > 0.0:
            z = min(z, 1.0)
            da, dm = _polygon(*row, z)
            area += da
            moment += dm
            if previous > 0.0 and triangle is not None:
                low, apex, high, height = triangle
                gamma = min(previous, z, height)
                da, dm = _polygon(low, apex, apex, high, gamma, height)
                area -= da
                moment -= dm
        previous = z
    return moment / area if area > 0.0 else None


def breakpoint_centroid(
    params: FloatArray, lo: float, hi: float, cut: FloatArray
) -> tuple[FloatArray, BoolArray]:
    """Exact centroid of the aggregate for any trapezoids, by breakpoints.

    Parameters
    ----------
    params : ndarray, shape (K, 4)
        Trapezoids ``(a, b, c, d)`` of the output terms.
    lo, hi : float
        The output universe.
    cut : ndarray, shape (..., K)
        Cut level of each term (0 where no rule concludes it).

    Returns
    -------
    value : ndarray, shape (...)
        The centroid (0 where the aggregate is empty).
    empty : ndarray of bool, shape (...)
        Where no set fired.
    """
    lead = cut.shape[:-1]
    cut = np.clip(cut.reshape(-1, cut.shape[-1]), 0.0, 1.0)
    # chunks keep the (breakpoints, chunk) temporaries in cache: 2x faster
    parts = [
        _breakpoint_chunk(params, lo, hi, cut[i : i + _CHUNK])
        for i in range(0, max(len(cut), 1), _CHUNK)
    ]
    value, empty = (np.concatenate(v) for v in zip(*parts, strict=True))
    return value.reshape(lead), empty.reshape(lead)


_CHUNK = 2048


def _breakpoint_chunk(
    params: FloatArray, lo: float, hi: float, cut: FloatArray
) -> tuple[FloatArray, BoolArray]:
    """`breakpoint_centroid` on a 2-d batch ``(N, K)``."""
    n_active = int(np.count_nonzero(cut > 0.0, axis=-1).max(initial=0))
    if n_active == 0:
        return np.zeros(len(cut)), np.ones(len(cut), dtype=bool)
    # Keep the M strongest terms of each sample (the others do not fire), laid
    # out (M, N) so that every array below has the batch as its last axis:
    # numpy broadcasts rows much faster than columns.
    order = np.argsort(-cut, axis=-1, kind="stable")[:, :n_active].T
    alpha = np.take_along_axis(cut.T, order, 0)  # (M, N)
    a, b, c, d = (params[order, i] for i in range(4))
    rise_vertical, fall_vertical = b <= a, d <= c
    inv_rise = np.where(rise_vertical, 0.0, 1.0 / np.where(rise_vertical, 1.0, b - a))
    inv_fall = np.where(fall_vertical, 0.0, 1.0 / np.where(fall_vertical, 1.0, d - c))
    points = [np.full((2, len(cut)), [[lo], [hi]]), a, d]
    points += [a + alpha * (b - a), d - alpha * (d - c)]
    if n_active > 1:
        # lines mu = p x + q of the rise, plateau and fall of each set, (M, 3, N)
        p = np.stack([inv_rise, np.zeros_like(alpha), -inv_fall], 1)
        q = np.stack([-a * inv_rise, alpha, d * inv_fall], 1)
        i, j = np.triu_indices(n_active, 1)
        dp = (p[i, :, None] - p[j, None, :]).reshape(len(i), 9, -1)
        dq = (q[j, None, :] - q[i, :, None]).reshape(len(i), 9, -1)
        keep = [0, 1, 2, 3, 5, 6, 7, 8]  # plateau x plateau never crosses
        dp, dq = dp[:, keep], dq[:, keep]
        parallel = dp == 0.0
        x = np.where(parallel, lo, dq / (dp + parallel))  # (pairs, 8, N)
        points.append(x.reshape(-1, len(cut)))
    x = np.sort(np.clip(np.concatenate(points, 0), lo, hi), axis=0)
    m = 0.5 * (x[:-1] + x[1:])  # (B, N) interval midpoints
    w = x[1:] - x[:-1]
    value = np.zeros(m.shape)
    slope = np.zeros(m.shape)
    vertical = bool(np.any(rise_vertical) or np.any(fall_vertical))
    for k in range(n_active):
        # min(alpha, T(m)) and its slope, with masks as arithmetic (np.where is
        # several times slower than a multiply); a vertical side's line is the
        # constant 1 and the support is then enforced by the mask `inside`
        rise = (m - a[k]) * inv_rise[k] + rise_vertical[k]
        fall = (d[k] - m) * inv_fall[k] + fall_vertical[k]
        on_rise = rise < fall
        mu = np.minimum(np.minimum(rise, fall), alpha[k])
        g = (on_rise * (inv_rise[k] + inv_fall[k]) - inv_fall[k]) * (mu < alpha[k])
        inside = ((m > a[k]) & (m < d[k])) if vertical else mu > 0.0
        mu = mu * inside
        higher = mu > value
        value = np.maximum(value, mu)
        slope += (g * inside - slope) * higher
    area = (w * value).sum(0)
    moment = (w * (m * value + slope * w * w / 12.0)).sum(0)
    empty = area <= 0.0
    return moment / (area + empty) * ~empty, empty
