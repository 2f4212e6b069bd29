"""Mesh simplification to a face budget, one call for several quadric-collapse backends.

Each backend is a ``Backend`` record in ``BACKENDS`` (keyed by the names of
``vocabulary.SIMPLIFY_METHODS``) that carries what it needs and can do: 32-bit indices, an
edge-manifold or consistently oriented input, pinning borders, the package it imports, and
how close it gets to the target. ``simplify`` checks a mesh against the record before
handing it over, so a backend never sees a mesh it cannot take; a new backend is one record
(and its name in the vocabulary).

- ``"fast"``: fast-simplification (Fast Quadric Mesh Simplification); takes any triangle soup.
- ``"meshlab"``: pymeshlab's quadric edge collapse (topology and normals preserved, optimal
  placement).
- ``"igl"``: libigl's ``qslim`` (Garland-Heckbert quadrics); needs an edge-manifold,
  consistently oriented mesh and cannot pin borders.

Before simplifying, duplicate vertices are welded (within 1e-9 of the bounding-box diagonal)
and zero-area faces (including faces that repeat a vertex) and unreferenced vertices are
dropped: quadric collapse otherwise treats a closed mesh stored with split vertices as a set
of open patches and rips it apart. Afterwards the result gets area-weighted vertex normals,
and the achieved face count, boundary loops and Euler characteristic before and after are
reported. Targets are met within each record's ``slack`` (closed meshes have an even face
count): fast within max(2, 1 %) of the target, meshlab within 2 faces, igl at most the
target and within 2 faces of it.
"""

from __future__ import annotations

import importlib.util
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import MeshlightError
from ..extras import EXTRAS, install_hint, require
from ..mesh import Mesh, as_mesh
from ..vocabulary import SIMPLIFY_METHODS as METHODS
from .normals import vertex_normals
from .topology import (
    edge_census,
    edge_face_counts,
    is_consistently_oriented,
    weld,
)

WELD_TOLERANCE = 1e-9  # of the bounding-box diagonal
ZERO_AREA = 1e-14  # of the squared bounding-box diagonal (twice the area, cross-product norm)
_INT32_MAX = 2**31 - 1


@dataclass(frozen=True)
class SimplifyResult:
    """A simplified mesh and what happened to it.

    ``*_before`` describe the cleaned input (after welding and dropping zero-area faces, as
    the backend saw it); ``welded_vertices`` and ``dropped_faces`` count that clean-up.
    ``seconds`` is the backend's wall time alone.
    """

    mesh: Mesh
    requested_faces: int
    achieved_faces: int
    boundary_loops_before: int
    boundary_loops_after: int
    euler_before: int
    euler_after: int
    seconds: float
    method: str
    input_faces: int
    welded_vertices: int
    dropped_faces: int


def clean(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray, int, int]:
    """Weld duplicates, drop zero-area faces and unreferenced vertices.

    Returns (V (k, 3), F (m', 3), welded vertex count, dropped face count).
    """
    # the extent on contiguous columns (reductions down the strided columns of (n, 3) took
    # 2-3 ms on 41k vertices); max and min are exact either way
    X = np.ascontiguousarray(np.asarray(V, dtype=np.float64).T)
    diag = float(np.linalg.norm(X.max(axis=1) - X.min(axis=1))) if len(V) else 0.0
    Vw, Fw, _ = weld(V, F, WELD_TOLERANCE * diag)
    welded = len(V) - len(Vw)
    # per coordinate on contiguous columns: arithmetic on the strided columns of (m, 3)
    # arrays took 10x as long (18 ms against 1.8 on the bunny), for the same numbers
    X, C = np.ascontiguousarray(Vw.T), np.ascontiguousarray(Fw.T)
    ux, uy, uz = (X[k][C[1]] - X[k][C[0]] for k in range(3))
    wx, wy, wz = (X[k][C[2]] - X[k][C[0]] for k in range(3))
    cx = uy * wz - uz * wy
    cy = uz * wx - ux * wz
    cz = ux * wy - uy * wx
    twice_area = np.sqrt(cx * cx + cy * cy + cz * cz)
    distinct = (C[0] != C[1]) & (C[1] != C[2]) & (C[2] != C[0])
    keep = distinct & (twice_area > ZERO_AREA * diag * diag)
    Fk = Fw if keep.all() else Fw[keep]  # (the usual case: a gather of every face)
    Vc, Fc = compact(Vw, Fk)
    return Vc, Fc, welded, int((~keep).sum())


def compact(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop vertices no face uses; returns (V (k, 3), F renumbered (m, 3) int64)."""
    used = np.zeros(len(V), dtype=bool)
    used[F.ravel()] = True
    if used.all():  # (the usual case: the renumbering would be the identity)
        return V, F.astype(np.int64, copy=False)
    remap = np.cumsum(used) - 1
    return V[used], remap[F].astype(np.int64)


def count_boundary_loops(F: np.ndarray) -> int:
    """Connected components of the boundary edges (the boundary loops of a manifold mesh;
    also defined where non-manifold vertices join loops)."""
    return _loops(edge_census(F)[1])


def _loops(boundary: np.ndarray) -> int:
    """Connected components of the undirected edges ``boundary`` (b, 2)."""
    if len(boundary) == 0:
        return 0
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    verts, inv = np.unique(boundary.ravel(), return_inverse=True)
    k = len(verts)
    inv = inv.reshape(-1, 2)
    graph = sp.csr_matrix((np.ones(len(inv)), (inv[:, 0], inv[:, 1])), shape=(k, k))
    return int(connected_components(graph, directed=False)[0])


def _census(n_vertices: int, F: np.ndarray) -> tuple[int, int]:
    """(boundary loops, Euler characteristic V - E + F) from one sort of the edges."""
    n_edges, boundary = edge_census(F)
    return _loops(boundary), n_vertices - n_edges + len(F)


def _target(m: int, faces, ratio) -> int:
    if (faces is None) == (ratio is None):
        raise MeshlightError("simplify: give exactly one of faces (a count) or ratio (0 < r <= 1)")
    if faces is not None:
        if isinstance(faces, bool) or not float(faces).is_integer() or faces < 1:
            raise MeshlightError(f"simplify: faces must be a positive integer, got {faces!r}")
        target = int(faces)
    else:
        r = float(ratio)
        if not (np.isfinite(r) and 0.0 < r <= 1.0):
            raise MeshlightError(f"simplify: ratio must lie in (0, 1], got {ratio!r}")
        target = max(1, int(round(r * m)))
    if target > m:
        raise MeshlightError(
            f"simplify: faces={target} is more than the mesh's {m} faces (after clean-up); "
            "ask for fewer"
        )
    return target


# ---------------------------------------------------------------------------------------------
# the backends


def _fast(V, F, target, preserve_border):
    fast_simplification = require("fast_simplification", "simplify method 'fast'")

    if target == len(F):
        return V, F
    # (its bindings refuse read-only arrays with a TypeError: a prepared mesh's are,
    # Mesh.frozen, and clean passes them on as they are when it has nothing to drop)
    V, F = (np.require(a, requirements="W") for a in (V, F))
    return fast_simplification.simplify(V, F, target_count=target, preserve_border=preserve_border)


def _meshlab(V, F, target, preserve_border):
    pymeshlab = require("pymeshlab", "simplify method 'meshlab'")

    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(V, F.astype(np.int32)))
    ms.meshing_decimation_quadric_edge_collapse(
        targetfacenum=int(target),
        preserveboundary=bool(preserve_border),
        preservenormal=True,
        preservetopology=True,
        optimalplacement=True,
        autoclean=True,
    )
    out = ms.current_mesh()
    return out.vertex_matrix(), out.face_matrix()


def _igl(V, F, target, preserve_border):
    igl = require("igl", "simplify method 'igl'")

    U, G, _, _ = igl.qslim(V, F.astype(np.int32), int(target))
    return U, G


@dataclass(frozen=True)
class Backend:
    """A simplification backend and what it can take.

    ``run(V (n, 3) float64, F (m, 3) int64, target, preserve_border) -> (V', F')`` reduces a
    cleaned mesh to about ``target`` faces. ``module`` is what it imports (on first use)
    and ``package`` the PyPI distribution providing it. What it needs, checked by
    ``simplify`` before it runs: ``int32_indices``, it takes 32-bit indices (at most
    2**31 - 1 vertices); ``needs_edge_manifold``, no edge shared by more than two faces;
    ``needs_oriented``, neighbouring faces traverse their shared edge in opposite directions
    (libigl's qslim runs away with memory otherwise). ``pins_borders``: it can keep open
    borders in place (``preserve_border``; refused for a mesh with borders otherwise). How
    close it gets: the face count lands within ``slack(target)`` faces of the target, and
    never above it when ``never_above``.
    """

    name: str
    run: Callable[[np.ndarray, np.ndarray, int, bool], tuple[np.ndarray, np.ndarray]]
    summary: str
    module: str
    package: str
    int32_indices: bool
    needs_edge_manifold: bool
    needs_oriented: bool
    pins_borders: bool
    slack: Callable[[int], int]
    never_above: bool = False

    def installed(self) -> bool:
        """Whether its module can be imported here."""
        return importlib.util.find_spec(self.module) is not None


BACKENDS: dict[str, Backend] = {
    b.name: b
    for b in (
        Backend(
            "fast",
            _fast,
            "fast-simplification (Fast Quadric Mesh Simplification); takes any triangle soup",
            module="fast_simplification",
            package="fast-simplification",
            int32_indices=False,
            needs_edge_manifold=False,
            needs_oriented=False,
            pins_borders=True,
            slack=lambda target: max(2, int(0.01 * target)),
        ),
        Backend(
            "meshlab",
            _meshlab,
            "pymeshlab's quadric edge collapse (topology and normals preserved, optimal placement)",
            module="pymeshlab",
            package="pymeshlab",
            int32_indices=True,
            needs_edge_manifold=False,
            needs_oriented=False,
            pins_borders=True,
            slack=lambda target: 2,
        ),
        Backend(
            "igl",
            _igl,
            "libigl's qslim (Garland-Heckbert quadrics)",
            module="igl",
            package="libigl",
            int32_indices=True,
            needs_edge_manifold=True,
            needs_oriented=True,
            pins_borders=False,
            slack=lambda target: 2,
            never_above=True,
        ),
    )
}
"""The backends by name, in the order of ``vocabulary.SIMPLIFY_METHODS`` (a test holds that
they match)."""


def backend(method: str) -> Backend:
    """The backend named ``method``; MeshlightError naming the choices otherwise."""
    if method not in BACKENDS:
        raise MeshlightError(f"simplify: method must be one of {METHODS}, got {method!r}")
    return BACKENDS[method]


def _instead(can: Callable[[Backend], bool]) -> str:
    """``method='fast' or 'meshlab'``: the backends that can do what another cannot."""
    return "method=" + " or ".join(repr(b.name) for b in BACKENDS.values() if can(b))


def check_input(b: Backend, V: np.ndarray, F: np.ndarray, name: str, preserve_border: bool):
    """Refuse (MeshlightError naming ``name`` and what to do) a cleaned mesh ``V`` (n, 3),
    ``F`` (m, 3) that backend ``b`` cannot take, before anything runs."""
    if b.int32_indices and len(V) > _INT32_MAX:
        raise MeshlightError(
            f"simplify: {name} has {len(V)} vertices, too many for method {b.name!r} "
            f"(32-bit indices); use {_instead(lambda o: not o.int32_indices)}"
        )
    if b.needs_edge_manifold:
        bad = int((edge_face_counts(F)[1] > 2).sum())
        if bad:
            raise MeshlightError(
                f"simplify: method {b.name!r} needs an edge-manifold mesh, but {name} has "
                f"{bad} edges shared by more than two faces; repair it or use "
                + _instead(lambda o: not o.needs_edge_manifold)
            )
    if b.needs_oriented and not is_consistently_oriented(F):
        raise MeshlightError(
            f"simplify: method {b.name!r} needs consistently oriented faces, but in {name} "
            "neighbouring faces run through a shared edge in the same direction (or an edge "
            "has more than two faces); orient them consistently or use "
            + _instead(lambda o: not o.needs_oriented)
        )
    if preserve_border and not b.pins_borders:
        loops = count_boundary_loops(F)
        if loops:
            raise MeshlightError(
                f"simplify: method {b.name!r} cannot preserve borders and {name} has {loops} "
                f"boundary loops; use {_instead(lambda o: o.pins_borders)}"
            )
    if not b.installed():
        hint = install_hint(b.module) if b.module in EXTRAS else f"pip install {b.package}"
        raise MeshlightError(
            f"simplify: method {b.name!r} needs the Python package {b.package} ({hint})"
        )


# ---------------------------------------------------------------------------------------------


def simplify(
    mesh: Mesh,
    faces: int | None = None,
    ratio: float | None = None,
    method: str = "fast",
    preserve_border: bool = False,
) -> SimplifyResult:
    """Simplify ``mesh`` (a Mesh or a ``trimesh.Trimesh``) to ``faces`` faces, or to
    ``ratio`` of its (cleaned) face count.

    method: a name of ``BACKENDS`` ("fast" | "meshlab" | "igl"). preserve_border: keep open
    borders in place (where the backend can pin them; one that cannot refuses a mesh with
    borders when asked). Raises MeshlightError for a bad target or a mesh the backend
    cannot take (see ``Backend``: non-manifold or inconsistently oriented for igl, more
    than 2**31 vertices for meshlab and igl).
    """
    mesh = as_mesh(mesh)
    b = backend(method)
    if mesh.n_faces == 0:
        raise MeshlightError(f"simplify: {mesh.name} has no faces")
    V, F, welded, dropped = clean(mesh.vertices, mesh.faces)
    if len(F) == 0:
        raise MeshlightError(
            f"simplify: {mesh.name} has only zero-area faces, nothing to simplify; give a "
            "mesh with faces of some area"
        )
    target = _target(len(F), faces, ratio)
    check_input(b, V, F, mesh.name, preserve_border)
    loops_before, euler_before = _census(len(V), F)
    start = time.perf_counter()
    U, G = b.run(V, F, target, preserve_border)
    seconds = time.perf_counter() - start
    U, G = compact(np.asarray(U, dtype=np.float64), np.asarray(G, dtype=np.int64).reshape(-1, 3))
    if len(G) == 0:
        raise MeshlightError(
            f"simplify: method {method!r} collapsed {mesh.name} to nothing; ask for more faces"
        )
    loops_after, euler_after = _census(len(U), G)
    out = Mesh(
        U,
        G,
        normals=vertex_normals(U, G, "area"),
        surface=mesh.surface,
        name=f"{mesh.name}-{method}-{len(G)}",
    )
    return SimplifyResult(
        mesh=out,
        requested_faces=target,
        achieved_faces=len(G),
        boundary_loops_before=loops_before,
        boundary_loops_after=loops_after,
        euler_before=euler_before,
        euler_after=euler_after,
        seconds=seconds,
        method=method,
        input_faces=mesh.n_faces,
        welded_vertices=welded,
        dropped_faces=dropped,
    )
