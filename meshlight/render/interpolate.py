"""Interpolation of per-vertex attributes over the covered pixels of a ``Fragments`` record.

As in nvdiffrast, attributes are indexed by their own (m, 3) table, independent of the
positions' faces: per-corner normals at creases need no duplicated positions.

Two modes (``render.interpolation``):
- "perspective": OpenGL's perspective-correct interpolation, linear in eye (object) space;
- "screen": linear in window space, the lecture's scanline Gouraud (both agree under an
  orthographic view and at the corners).
"""

from __future__ import annotations

import numpy as np

from ..errors import MeshlightError
from .raster import Fragments

MODES = ("perspective", "screen")


def weights(frags: Fragments, mode: str) -> np.ndarray:
    """The barycentric weights (3, P) float32 of the covered pixels in ``mode``."""
    if mode == "perspective":
        return frags.pixel_bary
    if mode == "screen":
        return frags.pixel_bary_screen
    raise MeshlightError(f"render.interpolation must be one of {MODES}, got {mode!r}")


def corner_rows(frags: Fragments, attribute_faces: np.ndarray) -> list[np.ndarray]:
    """For each corner k, the row (P,) of the attribute table at every covered pixel."""
    af = np.asarray(attribute_faces)
    return [np.take(np.ascontiguousarray(af[:, k]), frags.pixel_face) for k in range(3)]


def blend(w: np.ndarray, table: np.ndarray, rows: list[np.ndarray]) -> np.ndarray:
    """sum_k w[k] * table[rows[k]]: (P, c) in the table's float dtype (float32 at least).

    Computed channel by channel (1-D gathers are much faster than gathers of short rows);
    the result is a column-major (P, c) array.
    """
    dt = np.result_type(table.dtype, np.float32)
    table = table.astype(dt, copy=False)
    out = np.empty((table.shape[1], len(rows[0])), dtype=dt)
    for ch in range(table.shape[1]):
        col, o = table[:, ch], out[ch]
        np.multiply(np.take(col, rows[0]), w[0], out=o)
        for k in (1, 2):
            o += np.take(col, rows[k]) * w[k]
    return out.T


def interpolate(
    frags: Fragments,
    attributes: np.ndarray,
    attribute_faces: np.ndarray,
    mode: str = "perspective",
) -> np.ndarray:
    """Interpolate per-vertex ``attributes`` (n, c) (or (n,)) at the covered pixels.

    attribute_faces (m, 3) int64: for each face of the rasterized mesh, the attribute rows of
    its three corners. Returns (P, c) (or (P,)) float32 or float64 (the attributes' float
    dtype, at least float32), in the order of ``frags.pixels``.
    """
    a = np.asarray(attributes)
    if not np.issubdtype(a.dtype, np.floating):
        a = a.astype(np.float64)
    af = np.asarray(attribute_faces)
    if af.ndim != 2 or af.shape[1] != 3:
        raise MeshlightError(f"attribute_faces must have shape (m, 3), got {af.shape}")
    if af.size and (af.min() < 0 or af.max() >= len(a)):
        raise MeshlightError(f"attribute_faces index rows outside the {len(a)} attributes given")
    flat = a.reshape(len(a), -1)
    out = blend(weights(frags, mode), flat, corner_rows(frags, af))
    return out[:, 0] if a.ndim == 1 else out
