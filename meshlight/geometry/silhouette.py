"""View-dependent silhouettes: silhouette edges, silhouette-crossing triangles, refinement.

For a perspective eye e, a point p with normal n faces the eye when n . (e - p) > 0.
- A *silhouette edge* is an interior edge whose two faces face opposite ways (face normals).
- The smooth surface's silhouette crosses a triangle when n_i . (e - p_i) changes sign over
  its three vertices (vertex normals n_i).

``refine_silhouette`` splits only the edges near the silhouette whose projected sagitta -- the
image distance in pixels between the edge's chord midpoint and the point of the smooth
surface it stands for -- exceeds ``max_error_px``, pass by pass (each pass vectorised over
all edges) until none does. The faces near the silhouette are those it crosses, those on a
silhouette or boundary edge, and, for edges the silhouette crosses between two same-side
vertices, their edge neighbours. Only the outline the image shows counts: an edge whose chord
midpoint and surface point both lie outside the view volume (``VIEW_MARGIN`` beyond the image
sides, or before the near plane, where the projection magnifies without bound) is left alone.
Splits use longest-edge bisection with per-edge decisions:
an edge is split for both of its faces at once (one new vertex per edge, so no T-junction
can arise), and a face with any split edge also splits its longest edge (repeated to a fixed
point), so every face falls into one of the bisection patterns below and angles stay
bounded (Rivara):

    longest edge ab split at m:  (a m c) (m b c)
    + bc split at q:             (a m c) (m b q) (m q c)
    + ca split at r:             (a m r) (m c r) (m b c)
    + both:                      (a m r) (m c r) (m b q) (m q c)

New vertices go onto the smooth surface the mesh stands for: an exact sphere
(``mesh.surface``), the original fine mesh (closest point, its interpolated normals), or PN
triangles built from the coarse mesh's positions and normals (:mod:`.pn_triangles`). Old
vertices of the faces near the silhouette that lie more than the bound (projected) off that
surface (a simplified mesh's optimally placed vertices can) are first moved onto it too,
since the outline runs through them; the rest of the mesh is left as it is. Sagittas fall
about 4x per split, so the outline ends between a quarter of the bound and the bound.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..camera import CameraMatrices
from ..errors import MeshlightError
from ..extras import require
from ..memory import format_bytes, refuse_if_it_does_not_fit
from ..mesh import Mesh, Sphere, as_mesh, is_mesh
from ..shapes import SURFACE_TYPES
from .normals import face_normals, vertex_normals
from .topology import edge_map


def _as_vf(mesh_or_vf) -> tuple[np.ndarray, np.ndarray]:
    if is_mesh(mesh_or_vf):
        mesh = as_mesh(mesh_or_vf)
        return mesh.vertices, mesh.faces
    V, F = mesh_or_vf
    return np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64)


def _edge_faces(face_edges: np.ndarray, n_edges: int) -> tuple[np.ndarray, np.ndarray]:
    """(E, 2) the first two faces of every edge (-1 where missing) and (E,) face counts."""
    flat = face_edges.ravel()
    order = np.argsort(flat, kind="stable")
    count = np.bincount(flat, minlength=n_edges)
    start = np.concatenate([[0], np.cumsum(count)[:-1]])
    ef = np.full((n_edges, 2), -1, dtype=np.int64)
    has = count > 0
    ef[has, 0] = order[start[has]] // 3
    two = count > 1
    ef[two, 1] = order[start[two] + 1] // 3
    return ef, count


def facing(points: np.ndarray, normals: np.ndarray, eye: np.ndarray) -> np.ndarray:
    """(k,) n . (e - p) for points (k, 3) with normals (k, 3) seen from eye (3,): > 0 faces it."""
    return np.einsum("ij,ij->i", normals, np.asarray(eye, dtype=np.float64) - points)


def silhouette_edges(mesh_or_vf, eye) -> np.ndarray:
    """(s, 2) int64 silhouette edges (sorted vertex pairs) of a mesh seen from ``eye`` (3,).

    An interior edge (exactly two faces) is a silhouette edge when one face faces the eye and
    the other faces away (face normals, tested at each face's first vertex).
    """
    V, F = _as_vf(mesh_or_vf)
    E, FE = edge_map(F)
    ef, count = _edge_faces(FE, len(E))
    side = facing(V[F[:, 0]], face_normals(V, F), eye) > 0
    two = count == 2
    sil = two & (side[ef[:, 0]] != side[np.where(two, ef[:, 1], 0)])
    return E[sil]


def crossing_faces(vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray, eye) -> np.ndarray:
    """(m,) bool: faces over whose vertices n_i . (e - p_i) changes sign (or vanishes).

    vertices (n, 3), faces (m, 3), per-vertex unit normals (n, 3), eye (3,).
    """
    g = facing(vertices, normals, eye)[faces]
    return (g.min(axis=1) <= 0.0) & (g.max(axis=1) >= 0.0)


# ----------------------------------------------------------------------------- surfaces


@dataclass(frozen=True)
class _Surface:
    """The smooth surface new vertices go onto.

    ``midpoint(pa, na, pb, nb) -> (points, normals)`` for edges (k, 3) with end normals;
    ``snap(points) -> (points, normals)`` the closest surface points, or None when the mesh's
    own vertices define the surface (PN triangles); ``off(points) -> (k,) bool`` which points
    still need snapping; ``exact_normals(points)`` when the surface has analytic normals.
    """

    midpoint: Callable
    snap: Callable | None
    off: Callable
    exact_normals: Callable | None = None


def _sphere_surface(sphere: Sphere) -> _Surface:
    def snap(points):
        p = sphere.project(points)
        return p, sphere.normals_at(p)

    def off(points):
        r = np.linalg.norm(points - np.asarray(sphere.center), axis=1)
        return np.abs(r - sphere.radius) > 1e-12 * sphere.radius

    return _Surface(lambda pa, na, pb, nb: snap(0.5 * (pa + pb)), snap, off, sphere.normals_at)


def _exact_surface(record) -> _Surface:
    """An ellipsoid or torus record: its closest points and exact normals."""
    if isinstance(record, Sphere):
        return _sphere_surface(record)

    def snap(points):
        p = record.project(points)
        return p, record.normals_at(p)

    def off(points):
        return record.distance(points) > 1e-12 * record.bounding_radius

    return _Surface(lambda pa, na, pb, nb: snap(0.5 * (pa + pb)), snap, off, record.normals_at)


def _pn_surface() -> _Surface:
    from .pn_triangles import pn_edge_point

    return _Surface(
        lambda pa, na, pb, nb: pn_edge_point(pa, na, pb, nb, 0.5),
        None,
        lambda points: np.zeros(len(points), dtype=bool),
    )


def _mesh_surface(fine: Mesh) -> _Surface:
    """Closest point on the fine mesh; normal = the fine mesh's normals interpolated there."""
    igl = require("igl", "refining the silhouette of a mesh against its original")

    Vf, Ff = fine.vertices, fine.faces
    if fine.normals is None:
        Nf, NFf = vertex_normals(Vf, Ff, "area"), Ff
    else:
        Nf, NFf = fine.normals, fine.corner_normal_index()

    tree = igl.AABB()
    tree.init(Vf, Ff)

    def snap(points):
        _, face, p = tree.squared_distance(Vf, Ff, np.ascontiguousarray(points))
        a, b, c = Vf[Ff[face, 0]], Vf[Ff[face, 1]], Vf[Ff[face, 2]]
        bary = _barycentric(p, a, b, c)
        n = np.einsum("kj,kjd->kd", bary, Nf[NFf[face]])
        length = np.linalg.norm(n, axis=1, keepdims=True)
        fallback = face_normals(Vf, Ff[face])
        return p, np.where(length > 1e-12, n / np.maximum(length, 1e-300), fallback)

    return _Surface(
        lambda pa, na, pb, nb: snap(0.5 * (pa + pb)),
        snap,
        lambda points: np.ones(len(points), dtype=bool),
    )


def _barycentric(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(k, 3) barycentric coordinates of points p (k, 3) in triangles (a, b, c), clipped >= 0."""
    v0, v1, v2 = b - a, c - a, p - a
    d00 = np.einsum("ij,ij->i", v0, v0)
    d01 = np.einsum("ij,ij->i", v0, v1)
    d11 = np.einsum("ij,ij->i", v1, v1)
    d20 = np.einsum("ij,ij->i", v2, v0)
    d21 = np.einsum("ij,ij->i", v2, v1)
    den = d00 * d11 - d01 * d01
    ok = np.abs(den) > 0
    safe = np.where(ok, den, 1.0)
    v = np.where(ok, (d11 * d20 - d01 * d21) / safe, 0.0)
    w = np.where(ok, (d00 * d21 - d01 * d20) / safe, 0.0)
    bary = np.clip(np.stack([1.0 - v - w, v, w], axis=1), 0.0, None)
    return bary / bary.sum(axis=1, keepdims=True)


def _resolve_surface(mesh: Mesh, surface) -> _Surface:
    if surface is None:
        if mesh.surface is not None:
            return _exact_surface(mesh.surface)
        surface = "pn"
    if isinstance(surface, SURFACE_TYPES):
        return _exact_surface(surface)
    if is_mesh(surface):
        surface = as_mesh(surface)
        if surface.n_faces == 0:
            raise MeshlightError(f"refine_silhouette: surface mesh {surface.name} has no faces")
        return _mesh_surface(surface)
    if isinstance(surface, str) and surface == "pn":
        return _pn_surface()
    raise MeshlightError(
        "refine_silhouette: surface must be None (the mesh's own surface, else PN triangles), "
        f"'pn', a Sphere, Ellipsoid or Torus, or the original fine Mesh; got {surface!r}"
    )


# ----------------------------------------------------------------------------- refinement


#: how far outside the image (fraction of its half-size) a point still counts as in view
VIEW_MARGIN = 0.1


def projected_distance_px(camera, p: np.ndarray, q: np.ndarray, hidden: float) -> np.ndarray:
    """(k,) image distance in pixels between world points p and q (k, 3); ``hidden`` where
    either lies behind the eye (w <= 0) or neither lies in the view volume (between the near
    and far planes, within ``VIEW_MARGIN`` of the image): the image cannot show the
    difference there, and a point just past the eye would magnify it without bound."""
    clip = camera.eye_to_clip(camera.to_eye(np.concatenate([p, q])))
    k = len(p)
    w = clip[:, 3]
    reach = (1.0 + VIEW_MARGIN) * w
    inside = (
        (np.abs(clip[:, 0]) <= reach) & (np.abs(clip[:, 1]) <= reach) & (np.abs(clip[:, 2]) <= w)
    )
    ok = (w > 0).reshape(2, k).all(axis=0) & inside.reshape(2, k).any(axis=0)
    out = np.full(k, float(hidden))
    if ok.any():
        win = camera.clip_to_window(clip[np.tile(ok, 2)])[:, :2].reshape(2, -1, 2)
        out[ok] = np.hypot(*(win[1] - win[0]).T)
    return out


def _near_silhouette_faces(V, F, N, FE, ef, count, eye) -> tuple[np.ndarray, np.ndarray]:
    """(near (m,) bool, ring (m,) bool): faces the smooth silhouette crosses or that lie on a
    silhouette or boundary edge, and the faces sharing an edge with those."""
    near = crossing_faces(V, F, N, eye)
    side = facing(V[F[:, 0]], face_normals(V, F), eye) > 0
    two = count == 2
    outline = (count == 1) | (two & (side[ef[:, 0]] != side[np.where(two, ef[:, 1], 0)]))
    near |= outline[FE].any(axis=1)
    touched = np.zeros(len(count), dtype=bool)
    touched[FE[near].ravel()] = True
    return near, touched[FE].any(axis=1) & ~near


def _split_faces(F: np.ndarray, FE: np.ndarray, new_id: np.ndarray, longest: np.ndarray):
    """Apply the bisection patterns. new_id (E,) = new vertex of each split edge, else -1;
    longest (m,) = local index (0, 1, 2) of each face's longest edge (split if any is)."""
    rows = np.arange(len(F))
    rot = (longest[:, None] + np.arange(3)[None, :]) % 3
    a, b, c = (F[rows, rot[:, k]] for k in range(3))
    m_ab, q_bc, r_ca = (new_id[FE[rows, rot[:, k]]] for k in range(3))
    split = m_ab >= 0
    bc, ca = split & (q_bc >= 0), split & (r_ca >= 0)
    parts = [
        np.stack([a, b, c], axis=1)[~split],
        np.stack([a, m_ab, c], axis=1)[split & ~ca],
        np.stack([a, m_ab, r_ca], axis=1)[ca],
        np.stack([m_ab, c, r_ca], axis=1)[ca],
        np.stack([m_ab, b, c], axis=1)[split & ~bc],
        np.stack([m_ab, b, q_bc], axis=1)[bc],
        np.stack([m_ab, q_bc, c], axis=1)[bc],
    ]
    return np.concatenate(parts)


BYTES_PER_REFINED_FACE = 600
"""Peak bytes per face of the refined mesh while refining: 445-476 measured with tracemalloc
(spheres of 320 to 82k faces refined to 24k-100k), with a margin."""


def _refuse_runaway(name, faces, added, over, err_px, done, max_passes, max_faces) -> None:
    """Refuse, before pass ``done`` allocates anything, a refinement predicted to need more
    than ``max_faces`` faces, more memory than there is, or more passes than ``max_passes``.

    ``over``: the deviations (px) of the edges this pass splits because they exceed
    ``err_px``; ``added``: the faces this pass adds (its splits with their longest-edge
    closure). A split halves an edge and its sagitta falls about 4x, so an edge d px off
    ends as about sqrt(d / err_px) pieces, sqrt(d / err_px) - 1 splits (at least the one of
    this pass); each split adds as many faces as this pass's splits did on average. Pieces
    that leave the silhouette stop splitting, so this undercounts: measured on 400
    refinements (tetra-, octa-, icosahedra and UV spheres of 5 finenesses, images of
    128-2048 px, bounds 0.5-0.001 px), the prediction in every pass was 0.12-1.0x the
    outcome (median 0.73), so nothing that fits is refused, while a bound far too small
    is refused in its first passes. The passes: each cuts the worst deviation at most
    about 4x (4.3x seen), so at least log5(worst / err_px) more are needed.
    """
    worst = float(over.max())
    p = math.ceil(math.log(worst / err_px, 5))
    if p > max_passes - done:
        raise MeshlightError(
            f"refine_silhouette: {name}'s silhouette is {worst:.3g} px off in pass {done + 1} "
            f"and needs at least {p} more passes to fall within {err_px:g} px, more than "
            f"max_passes = {max_passes}; raise max_error_px (command line: --max-error-px) or "
            "max_passes"
        )
    splits = np.maximum(1.0, np.sqrt(over / err_px) - 1.0)
    predicted = faces + int(min(added * float(splits.mean()), 2.0**80))
    what = (
        f"refine_silhouette: {name} would grow to about {predicted:,} faces (about "
        f"{format_bytes(BYTES_PER_REFINED_FACE * predicted)} of memory) before its silhouette is "
        f"within {err_px:g} px (predicted in pass {done + 1})"
    )
    if predicted > max_faces:
        raise MeshlightError(
            f"{what}: more than max_faces = {max_faces:,}; raise max_error_px (command line: "
            "--max-error-px) or max_faces (--max-faces)"
        )
    refuse_if_it_does_not_fit(BYTES_PER_REFINED_FACE * predicted, what)


def refine_silhouette(
    mesh: Mesh,
    camera,
    max_error_px: float = 0.5,
    surface=None,
    max_passes: int = 40,
    max_faces: int = 2**24,
    progress: Callable[[int, int], None] | None = None,
) -> Mesh:
    """Refine the triangles near the silhouette until its projected deviation is below
    ``max_error_px`` pixels.

    mesh: a triangle mesh (Mesh or ``trimesh.Trimesh``) with per-vertex normals or none
    (crease normals, ``normal_faces``, are refused: refine before creasing). camera: a
    ``CameraMatrices`` (view, projection, width, height). surface: None (``mesh.surface``
    if set, else "pn"), "pn", a ``Sphere``, ``Ellipsoid`` or ``Torus``
    (:mod:`meshlight.shapes`), or the original fine mesh (Mesh or trimesh) the coarse one
    was simplified from. The result has per-vertex normals: the input's own (or the
    surface's exact ones for a sphere, or area-weighted ones) at the old vertices, the
    surface's at the new ones and at the old ones moved onto the surface (see the module
    docstring); it keeps ``mesh.surface``. ``progress(pass, max_passes)`` is called before
    every pass. Raises MeshlightError when the error does not fall below the bound in
    ``max_passes`` passes or the mesh would exceed ``max_faces`` or the memory available,
    predicted before each pass allocates anything (``_refuse_runaway``: a bound far too
    small is refused in the first passes, in well under a second).
    """

    mesh = as_mesh(mesh)
    if not isinstance(camera, CameraMatrices):
        raise MeshlightError(
            "refine_silhouette: camera must be a CameraMatrices (it needs the image size): "
            f"CameraMatrices.from_camera(scene.camera, width, height); got {type(camera).__name__}"
        )
    err_px = float(max_error_px)
    if not (np.isfinite(err_px) and err_px > 0):
        raise MeshlightError(f"refine_silhouette: max_error_px must be > 0, got {max_error_px}")
    if mesh.normal_faces is not None:
        raise MeshlightError(
            f"refine_silhouette: {mesh.name} has crease (per-corner) normals; refine the "
            "silhouette first, or use crease_angle = 180 with refine_silhouette"
        )
    surf = _resolve_surface(mesh, surface)
    V, F = mesh.vertices.copy(), mesh.faces
    if mesh.normals is not None:
        N = mesh.normals.copy()
    elif surf.exact_normals is not None:
        N = surf.exact_normals(V)
    else:
        N = vertex_normals(V, F, "area")
    # vertices not yet checked against the surface; those near the silhouette whose
    # projected distance from it exceeds the bound are moved onto it
    off_surface = surf.off(V)
    eye = camera.eye_position
    for done in range(max_passes + 1):
        if progress is not None:
            progress(done, max_passes)
        E, FE = edge_map(F)
        ef, count = _edge_faces(FE, len(E))
        facing_normals = surf.exact_normals(V) if surf.exact_normals is not None else N
        near, ring = _near_silhouette_faces(V, F, facing_normals, FE, ef, count, eye)
        check = np.zeros(len(V), dtype=bool)
        check[F[near].ravel()] = True
        check &= off_surface
        if check.any():
            idx = np.flatnonzero(check)
            off_surface[idx] = False
            p_snap, n_snap = surf.snap(V[idx])
            move = projected_distance_px(camera, V[idx], p_snap, np.inf) > err_px
            if move.any():
                V[idx[move]], N[idx[move]] = p_snap[move], n_snap[move]
                continue
        on_near = np.zeros(len(E), dtype=bool)
        on_near[FE[near].ravel()] = True
        cand = on_near.copy()
        cand[FE[ring].ravel()] = True
        ci = np.flatnonzero(cand)
        ea, eb = E[ci, 0], E[ci, 1]
        p_mid, n_mid = surf.midpoint(V[ea], N[ea], V[eb], N[eb])
        deviation = projected_distance_px(camera, 0.5 * (V[ea] + V[eb]), p_mid, 0.0)
        # an edge off the near faces counts when the silhouette crosses it between two
        # vertices on the same side (the surface midpoint faces the other way)
        g_mid = facing(p_mid, n_mid, eye)
        g_a = facing(V[ea], facing_normals[ea], eye)
        crossed = (np.sign(g_mid) != np.sign(g_a)) & (np.sign(g_mid) != 0)
        over = (deviation > err_px) & (on_near[ci] | crossed)
        marked = np.zeros(len(E), dtype=bool)
        marked[ci[over]] = True
        if not marked.any():
            return Mesh(V, F, normals=N, surface=mesh.surface, name=mesh.name)
        if done == max_passes:
            break
        # longest-edge closure: a face with any split edge splits its longest edge too
        length = np.linalg.norm(V[E[:, 0]] - V[E[:, 1]], axis=1)
        longest = np.argmax(length[FE], axis=1)
        longest_edge = FE[np.arange(len(F)), longest]
        while True:
            need = marked[FE].any(axis=1) & ~marked[longest_edge]
            if not need.any():
                break
            marked[longest_edge[need]] = True
        # a face with k split edges becomes k + 1 faces
        added = int(np.count_nonzero(marked[FE]))
        _refuse_runaway(
            mesh.name, len(F), added, deviation[over], err_px, done, max_passes, max_faces
        )
        split = np.flatnonzero(marked)
        sa, sb = E[split, 0], E[split, 1]
        p_new, n_new = surf.midpoint(V[sa], N[sa], V[sb], N[sb])
        if not (np.isfinite(p_new).all() and np.isfinite(n_new).all()):
            raise MeshlightError(
                f"refine_silhouette: the surface of {mesh.name} is undefined at some edge "
                "midpoints (an edge of zero length, or opposite normals at an edge's "
                "ends?); check the mesh and its normals"
            )
        new_id = np.full(len(E), -1, dtype=np.int64)
        new_id[split] = len(V) + np.arange(len(split))
        F = _split_faces(F, FE, new_id, longest)
        V = np.concatenate([V, p_new])
        N = np.concatenate([N, n_new])
        off_surface = np.concatenate([off_surface, np.zeros(len(split), dtype=bool)])
    raise MeshlightError(
        f"refine_silhouette: {mesh.name}'s silhouette is still above {err_px} px after "
        f"{max_passes} passes; raise max_error_px or max_passes"
    )
