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
from ..vocabulary import INTERPOLATIONS
from .fragments import Fragments
from .planes import corner_planes


def weight_planes(frags: Fragments, mode: str):
    """The barycentric planes (3, 3, T) of ``mode`` (see ``Fragments``) and the plane to
    divide by (3, T), or None (screen-linear weights sum to one)."""
    if mode == "perspective":
        return frags.tri_persp, frags.persp_denominator
    if mode == "screen":
        return frags.tri_screen, None
    raise MeshlightError(f"render.interpolation must be one of {INTERPOLATIONS}, got {mode!r}")


def triangle_run(frags: Fragments):
    """For ``planes.corner_planes``'s run: the renderer's threads (``Renderer.map``) when the
    visible triangles are a big job (at least ``Tuning.threaded_triangles``), else None."""
    rd = frags.renderer
    if len(frags.tri_face) < rd.tuning.threaded_triangles:
        return None
    return lambda work, items: rd.map(work, items, big=True)


def at_pixels(
    frags: Fragments, table: np.ndarray, rows: np.ndarray, mode: str, dtype, big=None
) -> np.ndarray:
    """Per-corner values interpolated at the covered pixels: (P, c) in ``dtype``,
    column-major (contiguous channels). table (c, n) channel-major, rows (3, T) (see
    ``corner_planes``); mode "perspective" or "screen"; big: in threads (as
    ``Fragments.evaluate``)."""
    planes, denominator = weight_planes(frags, mode)
    values = corner_planes(planes, table, rows, frags.renderer.empty, run=triangle_run(frags))
    return frags.evaluate(values, denominator, dtype, big).T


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
    if frags.tri_face.size and frags.tri_face.max() >= len(af):
        raise MeshlightError(
            f"attribute_faces has {len(af)} rows but the fragments come from face "
            f"{int(frags.tri_face.max())}: give one row per face of the rasterized mesh"
        )
    weight_planes(frags, mode)  # a bad mode is an error even with nothing to interpolate
    channels = int(np.prod(a.shape[1:]))  # explicit: reshape(-1) fails on 0 attributes
    table = np.ascontiguousarray(a.reshape(len(a), channels).T)
    rows = np.ascontiguousarray(np.take(af, frags.tri_face, axis=0).T)
    out = at_pixels(frags, table, rows, mode, np.result_type(a.dtype, np.float32))
    return out[:, 0] if a.ndim == 1 else out
