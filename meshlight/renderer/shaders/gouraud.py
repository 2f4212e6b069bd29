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

from ..interpolate import triangle_run, weight_planes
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
        table, rows = _lit_vertices(inputs, vertex_rows)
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
    colours = corner_planes(planes, table, rows, frags.renderer.empty, run=triangle_run(frags))
    out = frags.evaluate(colours, denominator, np.float32).T
    if inputs.shadow is not None:
        group = 6 if inputs.separate_specular else 3
        # (the groups counted: -1 is ambiguous when no pixel is covered)
        split = out.reshape(len(out), out.shape[1] // group, group)
        return inputs.combine(split.transpose(1, 0, 2))
    np.clip(out, 0.0, 1.0, out=out)  # weights sum to 1 up to rounding
    if inputs.separate_specular:  # the secondary colour added per fragment, then clamped
        out = np.add(out[:, :3], out[:, 3:])
        np.clip(out, 0.0, 1.0, out=out)
    return out


def _lit_vertices(inputs: ShadingInputs, vertex_rows) -> tuple[np.ndarray, np.ndarray]:
    """The vertices the visible faces use lit (per-vertex normals), each once on every side
    it is seen from (under two-sided lighting, back faces' corners with -n and the back
    material): the colour table (channels, U), the transpose of a C-contiguous array,
    and each corner's row of it (3, T). vertex_rows: each vertex's front palette row
    (``_vertex_rows``), or None for one material.

    The table holds only those vertices, front sides first (vertex v seen from the back
    is v + n), so ``corner_planes`` gathers from a table of the vertices in view, not one
    of the mesh; in float64 (the float32 colours widened exactly: the planes' products
    cast nothing as they go). The corners find their rows through a map of the vertices,
    written only where a vertex is used. (At 1.3 M faces, 180 k of them visible: shading
    0.84-0.88x the time of a zeroed table of every vertex, filled by a scatter.)"""
    frags, mesh = inputs.frags, inputs.mesh
    rd = frags.renderer
    n = len(mesh.vertices)
    corners = frags.tri_corners
    two = bool(inputs.light_model.two_side)
    code = corners + n * frags.tri_back if two else corners  # (3, T) a side's vertex
    used = np.zeros(2 * n if two else n, dtype=bool)
    used[code] = True
    idx = used.nonzero()[0]
    slot = rd.empty(len(used), np.int64)  # (read only where written: at the used ones)
    slot[idx] = rd.iota(len(idx))
    rows = slot.take(code, out=rd.empty(code.shape, np.int64), mode="clip")
    front = int(np.searchsorted(idx, n)) if two else len(idx)

    def side(vertices: np.ndarray, back: bool) -> np.ndarray:
        nrm = mesh.normals_at(vertices)
        if back:
            nrm = -nrm
        material = None  # one material; else each vertex's (its back one for -n)
        if vertex_rows is not None:
            material = vertex_rows[vertices] + (len(inputs.materials) if back else 0)
        pts = mesh.points_at(vertices) if inputs.needs_points else None
        return _lit(inputs, pts, nrm, material)

    sides = ((idx[:front], False), (idx[front:] - n, True))
    # (no visible triangle: no vertex lit, the table's channels as ever)
    parts = [side(v, back) for v, back in sides if len(v)] or [side(idx, False)]
    table = parts[0] if len(parts) == 1 else np.concatenate(parts)
    return table.astype(np.float64).T, rows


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
    # (the channels counted: -1 is ambiguous for no point)
    return split.transpose(1, 0, 2).reshape(len(normals), split.shape[0] * split.shape[2])
