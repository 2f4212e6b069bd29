"""Flat, Gouraud and Phong shading: one lighting kernel (``lighting.light``) evaluated at the
face centroids, the vertices or every covered pixel (deferred: each visible pixel once).

- flat: the face's centroid with its geometric normal (the lecture's facet shading);
- Gouraud: the vertices (each corner with its own normal row, so creases work), and the
  colours are interpolated (perspective-correct or screen-linear);
- Phong: the normals (renormalised) and eye-space positions are interpolated and lit per pixel.

Two-sided lighting (``light_model.two_side``): back-facing fragments (clockwise in GL's
window) are lit with the negated normal; for Gouraud every vertex of a visible back face is
lit with -n as well, and each face takes the side it shows. One-sided: back faces use +n.
Only what is visible is lit: faces that won at least one pixel and their vertices.

All functions return (P, 3) colours in [0, 1] for the covered pixels, in the order of
``frags.pixels``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..scene import LightModel, Material
from .interpolate import blend, corner_rows, weights
from .lighting import EyeLights, light
from .raster import Fragments


@dataclass(frozen=True, eq=False)
class EyeMesh:
    """A mesh in eye space: ``points`` (n, 3) float64, ``faces`` (m, 3) int64, unit
    ``normals`` (k, 3) float64 or None, and ``normal_faces`` (m, 3) int64 (for each corner
    its row of ``normals``) or None when the normals are per vertex (k == n)."""

    points: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None = None
    normal_faces: np.ndarray | None = None

    @property
    def corner_normals(self) -> np.ndarray:
        return self.faces if self.normal_faces is None else self.normal_faces


def _needs_points(lights: EyeLights, light_model: LightModel) -> bool:
    """Whether lighting depends on the points at all (local viewer or positional lights)."""
    return bool(light_model.local_viewer) or bool((lights.position[:, 3] != 0.0).any())


def _visible(frags: Fragments, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(faces that won a pixel (q,) ascending, their back-facing flags (q,), and a mask
    (m,) of them)."""
    seen = np.zeros(m, dtype=bool)
    seen[frags.pixel_face] = True
    vis = np.flatnonzero(seen)
    back = np.zeros(m, dtype=bool)
    back[frags.pixel_face[~frags.pixel_front]] = True
    return vis, back[vis], seen


def _local_face(frags: Fragments, seen: np.ndarray) -> np.ndarray:
    """(P,) each covered pixel's face as a row among the visible faces."""
    return (np.cumsum(seen) - 1)[frags.pixel_face]


def _lit(points, normals, lights, material, light_model, reflection, need_points):
    """Vertex colours, lit in float32 (as GL implementations do; colours end in 8 bits)."""
    normals = normals.astype(np.float32)
    if need_points:
        points = points.astype(np.float32)
    else:  # the kernel ignores positions: skip converting them
        points = np.zeros_like(normals)
    return light(points, normals, lights, material, light_model, reflection)


def shade_flat(
    frags: Fragments,
    mesh: EyeMesh,
    lights: EyeLights,
    material: Material,
    light_model: LightModel,
    reflection: str = "blinn-phong",
) -> np.ndarray:
    """Light each visible face once at its centroid with its geometric normal."""
    vis, back, seen = _visible(frags, len(mesh.faces))
    P, F = mesh.points, mesh.faces[vis]
    a, b, c = P[F[:, 0]], P[F[:, 1]], P[F[:, 2]]
    u, v = b - a, c - a
    n = np.stack(
        [
            u[:, 1] * v[:, 2] - u[:, 2] * v[:, 1],
            u[:, 2] * v[:, 0] - u[:, 0] * v[:, 2],
            u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0],
        ],
        axis=1,
    )
    length = np.sqrt((n * n).sum(axis=1))
    n /= np.where(length > 0, length, 1.0)[:, None]
    if light_model.two_side:
        n[back] *= -1.0
    centroid = (a + b + c) / 3.0
    colours = light(centroid, n, lights, material, light_model, reflection)
    return np.take(colours, _local_face(frags, seen), axis=0)


def shade_gouraud(
    frags: Fragments,
    mesh: EyeMesh,
    lights: EyeLights,
    material: Material,
    light_model: LightModel,
    reflection: str = "blinn-phong",
    interpolation: str = "perspective",
) -> np.ndarray:
    """Light the corners of the visible faces and interpolate the colours."""
    w = weights(frags, interpolation)
    m = len(mesh.faces)
    two = bool(light_model.two_side)
    need_p = _needs_points(lights, light_model)
    args = (lights, material, light_model, reflection, need_p)
    vis, back, seen = _visible(frags, m)
    if mesh.normal_faces is None:  # per-vertex normals: light the vertices in use
        n = len(mesh.points)
        sides = [(mesh.faces[vis[~back]] if two else mesh.faces[vis], 1.0, 0)]
        if two:
            sides.append((mesh.faces[vis[back]], -1.0, n))
        table = np.zeros((n * len(sides), 3), dtype=np.float32)
        for faces, sign, offset in sides:
            used = np.zeros(n, dtype=bool)
            used[faces] = True
            idx = np.flatnonzero(used)
            if idx.size:
                table[offset + idx] = _lit(mesh.points[idx], sign * mesh.normals[idx], *args)
        rows = corner_rows(frags, mesh.faces)
        if two:
            shift = n * ~frags.pixel_front
            rows = [r + shift for r in rows]
    else:  # per-corner normals: light each distinct (position, normal) pair in use
        pv, pn = mesh.faces[vis], mesh.normal_faces[vis]
        code = pv * np.int64(len(mesh.normals)) + pn
        uniq, inverse = np.unique(code, return_inverse=True)
        pts = mesh.points[uniq // len(mesh.normals)]
        nrm = mesh.normals[uniq % len(mesh.normals)]
        table = _lit(pts, nrm, *args)
        if two:
            table = np.concatenate([table, _lit(pts, -nrm, *args)])
        local = inverse.reshape(-1, 3)[_local_face(frags, seen)]
        rows = [np.ascontiguousarray(local[:, k]) for k in range(3)]
        if two:
            shift = len(uniq) * ~frags.pixel_front
            rows = [r + shift for r in rows]
    out = blend(w, table, rows)
    return np.clip(out, 0.0, 1.0, out=out)  # weights sum to 1 up to rounding


def shade_phong(
    frags: Fragments,
    mesh: EyeMesh,
    lights: EyeLights,
    material: Material,
    light_model: LightModel,
    reflection: str = "blinn-phong",
    interpolation: str = "perspective",
) -> np.ndarray:
    """Interpolate normals (renormalised) and eye positions, light every covered pixel."""
    w = weights(frags, interpolation)
    nrm = blend(w, mesh.normals.astype(np.float32), corner_rows(frags, mesh.corner_normals))
    length = np.sqrt(np.einsum("ij,ij->i", nrm, nrm))
    nrm /= np.where(length > 0, length, 1.0)[:, None]
    if light_model.two_side:
        nrm[~frags.pixel_front] *= -1.0
    if _needs_points(lights, light_model):
        pts = blend(w, mesh.points.astype(np.float32), corner_rows(frags, mesh.faces))
    else:
        pts = np.zeros_like(nrm)
    return light(pts, nrm, lights, material, light_model, reflection)


def eye_distance(frags: Fragments, mesh: EyeMesh) -> np.ndarray:
    """|z_eye| (P,) float64 at the covered pixels (perspective-correct: the true distance to
    the eye plane, as OpenGL's fog coordinate)."""
    z = np.abs(mesh.points[:, 2:3])
    return blend(frags.pixel_bary, z, corner_rows(frags, mesh.faces))[:, 0]
