"""Phong shading: the normals (renormalised) and eye-space positions interpolated and lit at
every covered pixel (deferred: each visible pixel once). Two-sided lighting lights a
back-facing pixel with the negated normal and the back material. Shadows: each pixel lit
with its own visibility, looked up only where a light can reach it (its normal facing the
light: ``ShadingInputs.lit_pixel_visibility``)."""

from __future__ import annotations

import numpy as np

from ..interpolate import at_pixels, triangle_run, weight_planes
from ..planes import corner_planes
from .inputs import ShadingInputs


def shade(inputs: ShadingInputs) -> np.ndarray:
    """Interpolate normals (renormalised) and eye positions, light every covered pixel."""
    frags, mesh = inputs.frags, inputs.mesh
    interpolation = inputs.render.interpolation
    planes, denominator = weight_planes(frags, interpolation)
    if mesh.normal_faces is None:
        rows = frags.tri_corners
    else:
        rows = np.ascontiguousarray(mesh.normal_faces[frags.tri_face].T)
    # the normal's direction needs no division by the weights' sum (positive); the planes
    # of the world-space normals are turned into eye space (T of them, not every vertex)
    eye = corner_planes(
        planes,
        mesh.world_normals.T,
        rows,
        frags.renderer.empty,
        rotation=mesh.rotation,
        run=triangle_run(frags),
    )
    nrm = frags.evaluate(eye, dtype=np.float32)
    _normalise(nrm, frags.renderer.empty)
    if inputs.light_model.two_side:
        nrm *= np.where(frags.pixel_front, np.float32(1.0), np.float32(-1.0))
    if inputs.needs_points:
        table = np.ascontiguousarray(mesh.points.T)
        pts = at_pixels(frags, table, frags.tri_corners, interpolation, np.float32)
    else:
        # ignored by the kernel: a view of one zero point (a (P, 3) array of zeros would
        # fault its pages in when the kernel checks them)
        pts = np.broadcast_to(np.zeros(3, dtype=np.float32), nrm.shape[::-1])
    material = inputs.pixel_runs  # the pixels in runs of one material
    if material is None and inputs.per_point_material:
        colours = None
        if inputs.vertex_colors is not None:  # interpolated as the normals are
            table = np.ascontiguousarray(inputs.vertex_colors.T)
            colours = at_pixels(frags, table, frags.tri_corners, interpolation, np.float64)
        rows = np.take(inputs.palette_rows(frags.tri_face, frags.tri_back), frags.pixel_tri)
        material = inputs.point_material(rows, colours)
    return inputs.light(pts, nrm.T, inputs.lit_pixel_visibility(nrm), material)


def _normalise(nrm: np.ndarray, empty) -> None:
    """Divide the vectors (3, P) float32 by their lengths, in place (a zero vector stays
    zero): the length's sums and root into two pooled rows (``empty``), no temporaries of
    the pixels' size (0.76x the time of the expression at 191 k pixels)."""
    length, square = empty(nrm.shape[1], nrm.dtype), empty(nrm.shape[1], nrm.dtype)
    np.multiply(nrm[0], nrm[0], out=length)
    for k in (1, 2):
        np.multiply(nrm[k], nrm[k], out=square)
        length += square
    np.sqrt(length, out=length)
    np.copyto(length, 1.0, where=~(length > 0))
    nrm /= length
