"""Subdivision of triangle meshes: midpoint (1 -> 4, optionally pushed onto a surface) and Loop.

Both schemes share libigl's topology (``igl::upsample`` / ``igl::loop``): the old vertices
keep their ids, the new vertex of each edge is appended in order of the edge's first
appearance (faces in order, each face's edges v0v1, v1v2, v2v0), and face f becomes faces
4f .. 4f + 3 = (v0, m0, m2), (v1, m1, m0), (m0, m1, m2), (m1, v2, m2), m_j the new vertex
on edge j. So the results match ``igl.upsample`` / ``igl.loop`` vertex for vertex and face
for face.

A level is a sparse (n', n) matrix S (libigl style), so one S refines positions and any
per-vertex attribute alike: ``S, F2 = subdivision_matrix(F, n, levels, scheme)``,
``colours2 = S @ colours``.

Return types are fixed per input type: given arrays ``(V, F)`` the functions return arrays
``(V2 (n', 3) float64, F2 (m', 3) int64)``; given a :class:`~meshlight.mesh.Mesh` (and no F)
they return a Mesh (without normals: recompute them on the finer mesh).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.sparse as sp

from ..errors import MeshlightError
from ..memory import MAX_ELEMENTS, format_bytes, refuse_if_it_does_not_fit, show_int
from ..mesh import Mesh, as_mesh, is_mesh
from ..shapes import SURFACE_TYPES, Ellipsoid, Sphere, Torus
from ..vocabulary import SUBDIVISION_SCHEMES as SCHEMES
from .topology import edge_map

DEFAULT_MAX_FACES = 2**25


# peak bytes per output face, measured (tracemalloc) with a margin: midpoint levels hold the
# positions, faces and one edge map; Loop also the sparse operator and its products
_BYTES_PER_FACE = {"midpoint": 128, "loop": 320}


def _check_levels(levels, n_faces: int, max_faces: int, scheme: str) -> int:
    """``levels`` validated; refuses (stating the prediction) past ``max_faces`` faces or the
    available memory."""
    if isinstance(levels, bool) or not isinstance(levels, (int, np.integer)):
        raise MeshlightError(f"subdivide: levels must be an integer >= 0, got {levels!r}")
    if levels < 0:
        raise MeshlightError(
            f"subdivide: levels must be an integer >= 0, got {show_int(int(levels))}"
        )
    levels = int(levels)
    # bit lengths first: 4**levels for an absurd level would never finish
    if n_faces and (
        n_faces.bit_length() + 2 * levels > MAX_ELEMENTS.bit_length()
        or n_faces * 4**levels > MAX_ELEMENTS
    ):
        raise MeshlightError(
            f"subdivide: {show_int(levels)} {scheme} levels of {n_faces:,} faces would make "
            f"more than 2**62 = {MAX_ELEMENTS:,} faces, more than any machine can hold; ask "
            "for fewer levels"
        )
    faces = n_faces * 4**levels
    nbytes = _BYTES_PER_FACE[scheme] * faces
    what = (
        f"subdivide: {levels} {scheme} levels of {n_faces:,} faces would make {faces:,} faces "
        f"(about {format_bytes(nbytes)} of memory)"
    )
    if faces > max_faces:
        raise MeshlightError(
            f"{what}: more than max_faces = {max_faces:,}; pass a larger max_faces= if you "
            "really want it (meshlight subdivide --max-faces)"
        )
    refuse_if_it_does_not_fit(nbytes, what)
    return levels


def _unpack(V, F) -> tuple[np.ndarray, np.ndarray, Mesh | None]:
    """(V (n, 3) float64, F (m, 3) int64, the input Mesh or None), validated; a trimesh as V
    becomes a Mesh (``as_mesh``)."""
    if is_mesh(V):
        V = as_mesh(V)
    if isinstance(V, Mesh):
        if F is not None:
            raise MeshlightError(
                "subdivide: given a Mesh, do not pass faces; give levels= by keyword"
            )
        return V.vertices, V.faces, V
    if F is None:
        raise MeshlightError("subdivide: give a Mesh, or vertices V and faces F")
    mesh = Mesh(vertices=V, faces=F, name="subdivide input")  # validates shapes, range, NaN
    return mesh.vertices, mesh.faces, None


def _midpoint_level(
    F: np.ndarray, n: int
) -> tuple[sp.csr_matrix, np.ndarray, np.ndarray, np.ndarray]:
    """One midpoint level: (S (n + e, n), F2 (4m, 3), edges (e, 2), face_edges (m, 3)),
    edges numbered by first appearance (libigl's order)."""
    E, FE = edge_map(F, order="first")
    ne = len(E)
    rows = np.concatenate([np.arange(n), np.repeat(np.arange(n, n + ne), 2)])
    cols = np.concatenate([np.arange(n), E.ravel()])
    vals = np.concatenate([np.ones(n), np.full(2 * ne, 0.5)])
    S = sp.csr_matrix((vals, (rows, cols)), shape=(n + ne, n))
    mid = FE + n
    F2 = np.stack(
        [
            np.stack([F[:, 0], mid[:, 0], mid[:, 2]], axis=1),
            np.stack([F[:, 1], mid[:, 1], mid[:, 0]], axis=1),
            mid,
            np.stack([mid[:, 1], F[:, 2], mid[:, 2]], axis=1),
        ],
        axis=1,
    ).reshape(-1, 3)
    return S, F2, E, FE


def _loop_level(F: np.ndarray, n: int) -> tuple[sp.csr_matrix, np.ndarray]:
    """One Loop level (libigl's weights): S (n + e, n) and F2 (4m, 3).

    Old interior vertex of valence k: (1 - k beta) itself + beta each neighbour, beta = 3/16
    for k = 3, else 3 / (8 k). Old boundary vertex: 3/4 itself + 1/8 each boundary neighbour.
    New vertex on an interior edge: 3/8 each end + 1/8 each opposite vertex; on a boundary
    edge: the midpoint. Vertices used by no face stay where they are.
    """
    _, F2, E, FE = _midpoint_level(F, n)
    ne = len(E)
    uses = np.bincount(FE.ravel(), minlength=ne)
    if uses.max(initial=0) > 2:
        bad = E[np.argmax(uses > 2)]
        raise MeshlightError(
            f"subdivide_loop: edge {bad[0]}-{bad[1]} is shared by {uses.max()} faces; Loop "
            "subdivision needs an edge-manifold mesh (at most two faces per edge)"
        )
    interior_edge = uses == 2
    # new (odd) vertices
    opposite = np.roll(F, -2, axis=1).ravel()  # vertex opposite half-edge 3f + j
    he_edge = FE.ravel()
    he_keep = interior_edge[he_edge]
    end_w = np.where(interior_edge, 3 / 8, 1 / 2)
    rows = [n + np.repeat(np.arange(ne), 2), n + he_edge[he_keep]]
    cols = [E.ravel(), opposite[he_keep]]
    vals = [np.repeat(end_w, 2), np.full(int(he_keep.sum()), 1 / 8)]
    # old (even) vertices
    valence = np.bincount(E.ravel(), minlength=n)
    boundary_degree = np.bincount(E[~interior_edge].ravel(), minlength=n)
    if boundary_degree.max(initial=0) > 2:
        v = int(np.argmax(boundary_degree > 2))
        raise MeshlightError(
            f"subdivide_loop: vertex {v} lies on {boundary_degree[v]} boundary edges; Loop "
            "subdivision needs a manifold boundary (two boundary edges per boundary vertex)"
        )
    on_boundary = boundary_degree > 0
    k = np.maximum(valence, 1)
    beta = np.where(valence == 3, 3 / 16, 3 / (8 * k))
    beta[valence == 0] = 0.0
    a, b = np.concatenate([E[:, 0], E[:, 1]]), np.concatenate([E[:, 1], E[:, 0]])
    edge_boundary = np.tile(~interior_edge, 2)
    w = np.where(on_boundary[a], np.where(edge_boundary, 1 / 8, 0.0), beta[a])
    keep = w != 0
    rows += [a[keep], np.arange(n)]
    cols += [b[keep], np.arange(n)]
    vals += [w[keep], np.where(on_boundary, 3 / 4, 1 - valence * beta)]
    S = sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n + ne, n)
    )
    return S, F2


def subdivision_matrix(
    F, n_vertices: int, levels: int = 1, scheme: str = "loop", max_faces: int = DEFAULT_MAX_FACES
) -> tuple[sp.csr_matrix, np.ndarray]:
    """The subdivision operator of ``levels`` levels of ``scheme`` ("loop" | "midpoint").

    Returns ``(S, F2)``: S a (n', n_vertices) float64 CSR matrix with ``V2 = S @ V`` (and
    likewise any (n_vertices, k) attribute), F2 (m 4^levels, 3) int64 the refined faces.
    """
    if scheme not in SCHEMES:
        raise MeshlightError(
            f"subdivide: scheme must be one of {', '.join(SCHEMES)}, got {scheme!r}"
        )
    F = np.asarray(F)
    mesh = Mesh(vertices=np.zeros((n_vertices, 3)), faces=F, name="subdivide input")
    F = mesh.faces
    levels = _check_levels(levels, len(F), max_faces, scheme)
    S = sp.identity(n_vertices, format="csr")
    for _ in range(levels):
        step, F = (_loop_level if scheme == "loop" else _midpoint_level)(F, S.shape[0])[:2]
        S = (step @ S).tocsr()
    return S, F


def subdivide_midpoint(
    V,
    F=None,
    levels: int = 1,
    project: Sphere | Ellipsoid | Torus | Callable[[np.ndarray], np.ndarray] | None = None,
    max_faces: int = DEFAULT_MAX_FACES,
):
    """Split every triangle into four at its edge midpoints, ``levels`` times.

    ``V`` (n, 3) float64 and ``F`` (m, 3) int64, or a Mesh (or ``trimesh.Trimesh``) as ``V``
    (then no ``F``). Each
    edge's midpoint is made once and shared by its faces; open meshes keep their boundary
    (each boundary edge is split in two). ``project``: a surface record (``Sphere``,
    ``Ellipsoid``, ``Torus``: its closest points), or a callable mapping
    (k, 3) points to (k, 3) points on a surface, applied to the new vertices after every
    level (the lecture's computeHalfVertex when it is a sphere); old vertices never move.
    Without ``project`` the result equals ``igl.upsample`` exactly.

    Returns ``(V2 (n', 3), F2 (m 4^levels, 3))`` for arrays; a Mesh for a Mesh (its surface
    the ``project`` record if given, else the input's surface; no normals).
    """
    V, F, mesh = _unpack(V, F)
    levels = _check_levels(levels, len(F), max_faces, "midpoint")
    if isinstance(project, SURFACE_TYPES):
        surface, project_fn = project, project.project
    elif project is None or callable(project):
        surface, project_fn = (mesh.surface if mesh else None), project
    else:
        raise MeshlightError(
            "subdivide_midpoint: project must be a Sphere, Ellipsoid or Torus, or a callable; "
            f"got {project!r}"
        )
    for _ in range(levels):
        n = len(V)
        S, F = _midpoint_level(F, n)[:2]
        V = S @ V
        if project_fn is not None:
            moved = np.asarray(project_fn(V[n:]), dtype=np.float64)
            if moved.shape != (len(V) - n, 3) or not np.isfinite(moved).all():
                raise MeshlightError(
                    "subdivide_midpoint: project must return finite points of shape (k, 3) "
                    f"for (k, 3) input; got shape {moved.shape}"
                )
            V[n:] = moved
    if mesh is None:
        return V, F
    return Mesh(vertices=V, faces=F, surface=surface, name=f"{mesh.name}-mid{levels}")


def subdivide_loop(V, F=None, levels: int = 1, max_faces: int = DEFAULT_MAX_FACES):
    """Loop subdivision, ``levels`` times, of a closed or open edge-manifold triangle mesh.

    ``V`` (n, 3) float64 and ``F`` (m, 3) int64, or a Mesh (or ``trimesh.Trimesh``) as ``V``
    (then no ``F``). Weights
    and boundary rules are libigl's (``igl.loop``), whose output this matches vertex for
    vertex and face for face.

    Returns ``(V2 (n', 3), F2 (m 4^levels, 3))`` for arrays; a Mesh for a Mesh (with no
    surface: Loop moves vertices off any exact surface; no normals).
    """
    V, F, mesh = _unpack(V, F)
    S, F = subdivision_matrix(F, len(V), levels, "loop", max_faces)
    V = S @ V
    if mesh is None:
        return V, F
    return Mesh(vertices=V, faces=F, name=f"{mesh.name}-loop{levels}")
