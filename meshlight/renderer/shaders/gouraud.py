"""Gouraud shading: the corners of the visible faces lit (each corner with its own normal
row, so creases work) and the colours interpolated, perspective-correct or screen-linear
(``render.interpolation``).

Two-sided lighting: every vertex of a visible back face is lit with -n (and the back
material) as well, and each face takes the side it shows (OpenGL computes a front and a
back colour per vertex and picks by the facing of the primitive). One-sided: back faces
use +n. Only what is visible is lit: the corners of faces that won at least one pixel.

A separate specular colour (``light_model.color_control``, GL_SEPARATE_SPECULAR_COLOR): the
corners' primary and specular colours are clamped and interpolated apart and added per
pixel, then clamped; where the primary colour saturates at a corner, the highlight is kept.

Shadows: the corners' ambient-only colours and each light's lit increments are interpolated
as the colour is and combined per pixel with its visibility (see ``inputs``).
"""

from __future__ import annotations

import numpy as np

from ..interpolate import weight_planes
from ..planes import corner_planes
from .inputs import ShadingInputs


def shade(inputs: ShadingInputs) -> np.ndarray:
    """Light the corners of the visible faces and interpolate the colours: (P, 3).

    Each visible triangle's colours become three planes in the pixel coordinates (the
    interpolation weights are planes, see ``Fragments``), evaluated once per pixel.
    """
    frags, mesh = inputs.frags, inputs.mesh
    planes, denominator = weight_planes(frags, inputs.render.interpolation)
    two = bool(inputs.light_model.two_side)
    need_p = inputs.needs_points
    back = frags.tri_back
    one = not inputs.per_point_material
    vertex_rows = None
    if not one and mesh.normal_faces is None and inputs.vertex_colors is None:
        vertex_rows = _vertex_rows(inputs)
    if not one and vertex_rows is None:  # materials meet at vertices, vertex colours, creases
        table, rows = _lit_corners(inputs)
    elif mesh.normal_faces is None:  # per-vertex normals: light the vertices in use
        n = len(mesh.vertices)
        corners = frags.tri_corners  # (3, T)
        channels = 3 * (len(inputs.lights) + 1) if inputs.shadow is not None else 3
        channels *= 2 if inputs.separate_specular else 1
        table = np.zeros((channels, 2 * n if two else n), dtype=np.float32)
        sides = [(back, -1.0, n), (~back, 1.0, 0)] if two else [(None, 1.0, 0)]
        for side, sign, offset in sides:
            c = corners if side is None else corners[:, side]
            if c.size == 0:
                continue
            used = np.zeros(n, dtype=bool)
            used[c] = True
            idx = used.nonzero()[0]
            nrm = mesh.normals_at(idx)
            if sign < 0:
                nrm = -nrm
            material = None  # one material; else each vertex's (its back one for -n)
            if vertex_rows is not None:
                material = vertex_rows[idx] + (len(inputs.materials) if sign < 0 else 0)
            pts = mesh.points_at(idx) if need_p else None
            table[:, offset + idx] = _lit(inputs, pts, nrm, material).T
        rows = corners + n * back if two else corners
    else:  # per-corner normals: light each distinct (position, normal) pair in use
        pv, pn = frags.tri_corners, mesh.normal_faces[frags.tri_face].T
        k = len(mesh.world_normals)
        code = pv * np.int64(k) + pn
        uniq, inverse = np.unique(code, return_inverse=True)
        pts = mesh.points_at(uniq // k) if need_p else None
        nrm = mesh.normals_at(uniq % k)
        table = _lit(inputs, pts, nrm)
        if two:
            table = np.concatenate([table, _lit(inputs, pts, -nrm)])
        table = np.ascontiguousarray(table.T)
        rows = inverse.reshape(pv.shape)
        if two:
            rows = rows + len(uniq) * back
    colours = corner_planes(planes, table, rows, frags.renderer.empty)
    out = frags.evaluate(colours, denominator, np.float32).T
    if inputs.shadow is not None:
        group = 6 if inputs.separate_specular else 3
        return inputs.combine(out.reshape(len(out), -1, group).transpose(1, 0, 2))
    np.clip(out, 0.0, 1.0, out=out)  # weights sum to 1 up to rounding
    if inputs.separate_specular:  # the secondary colour added per fragment, then clamped
        out = np.add(out[:, :3], out[:, 3:])
        np.clip(out, 0.0, 1.0, out=out)
    return out


def _vertex_rows(inputs: ShadingInputs) -> np.ndarray | None:
    """(n,) the front palette row of every vertex the visible faces use, or None when a
    vertex is shared by faces of different materials (the objects of a world never share
    vertices: each is lit once, as in the one-material case; the world says so,
    ``ShadingInputs.vertex_material``)."""
    if inputs.vertex_material is not None:
        return inputs.vertex_material
    frags = inputs.frags
    face_rows = inputs.palette_rows(frags.tri_face)  # front rows (T,)
    rows = np.zeros(len(inputs.mesh.vertices), dtype=np.int64)
    rows[frags.tri_corners] = face_rows
    return rows if (rows[frags.tri_corners] == face_rows).all() else None


def _lit_corners(inputs: ShadingInputs) -> tuple[np.ndarray, np.ndarray]:
    """The corners of the visible triangles lit, each distinct (vertex, normal row, palette
    row) once: the colour table (channels, U) float32 and each corner's row of it (3, T).
    The palette row says the material and the side (``ShadingInputs.palette_rows``): a back
    face under two-sided lighting is lit with -n and its back material."""
    frags, mesh = inputs.frags, inputs.mesh
    pv = frags.tri_corners
    per_corner = mesh.normal_faces is not None
    k = len(mesh.world_normals) if per_corner else 1
    sides = np.int64(2 * len(inputs.materials))
    pal = inputs.palette_rows(frags.tri_face, frags.tri_back)
    code = pv * np.int64(k)
    if per_corner:
        code += mesh.normal_faces[frags.tri_face].T
    code *= sides
    code += pal
    uniq, inverse = np.unique(code, return_inverse=True)
    pal_u, vertex_normal = np.divmod(uniq, sides)[::-1]
    vertex, normal_row = np.divmod(vertex_normal, k) if per_corner else (vertex_normal, None)
    nrm = mesh.normals_at(vertex if normal_row is None else normal_row)
    nrm[pal_u >= len(inputs.materials)] *= -1.0
    pts = mesh.points_at(vertex) if inputs.needs_points else None
    colours = None if inputs.vertex_colors is None else inputs.vertex_colors[vertex]
    table = _lit(inputs, pts, nrm, inputs.point_material(pal_u, colours))
    return np.ascontiguousarray(table.T), inverse.reshape(pv.shape)


def _lit(inputs: ShadingInputs, points, normals, material=None) -> np.ndarray:
    """Vertex colours (k, 3), lit in float32 (as GL implementations do; colours end in 8
    bits) in ``material`` (None: the uniform one); points None where lighting ignores them
    (``needs_points``). With shadows, the split colours side by side: (k, 3 (L + 1)),
    ``ShadingInputs.light_split``."""
    normals = normals.astype(np.float32)
    if points is not None:
        points = points.astype(np.float32)
    else:  # the kernel ignores positions: none given
        points = np.zeros_like(normals)
    if inputs.shadow is None:
        return inputs.light(
            points, normals, material=material, separate_specular=inputs.separate_specular
        )
    split = inputs.light_split(points, normals, material, inputs.separate_specular)
    return split.transpose(1, 0, 2).reshape(len(normals), -1)
