"""The plain-array triangle mesh every stage passes along.

Conventions (written once, here):
- ``vertices`` V: (n, 3) float64 positions; ``faces`` F: (m, 3) int64, counter-clockwise seen
  from outside (right-handed, so the face normal (b - a) x (c - a) points out).
- ``normals``: (k, 3) float64 unit vectors, or None. With ``normal_faces`` None they are per
  vertex (k == n) and indexed by ``faces``; otherwise ``normal_faces`` (m, 3) indexes them per
  corner, the way nvdiffrast keeps attribute indices apart from position indices: a crease
  splits a vertex's normal without splitting its position, so topology stays welded.
- ``colors``: (n, 4) float64 RGBA per vertex in [0, 1] (PLY ``red green blue [alpha]``, OBJ
  ``v x y z r g b``), or None. (n, 3) is accepted and gets alpha 1. Lighting uses them only
  through the scene's ``[color_material]`` (GL_COLOR_MATERIAL).
- ``surface``: the smooth surface the mesh stands for, when one is known exactly (a sphere,
  ellipsoid or torus record of :mod:`meshlight.shapes`): exact normals, the deviation from
  the surface, silhouette refinement and the exact reference use it.

trimesh: every public function that takes a mesh also takes a ``trimesh.Trimesh`` (or a
``trimesh.Scene``, its geometry joined with its transforms applied), converted by
:func:`as_mesh` on the way in (``Mesh.from_trimesh``); ``Mesh.to_trimesh`` gives one back.
trimesh is imported only when one is converted to (recognised by its class's module).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .errors import MeshlightError
from .shapes import Ellipsoid, Sphere, Torus

__all__ = [
    "Ellipsoid",
    "Mesh",
    "Sphere",
    "Torus",
    "as_array",
    "as_mesh",
    "colors_8bit",
    "frozen",
    "is_mesh",
    "trimesh_colors",
    "unsigned_max",
]


def frozen(a: np.ndarray) -> bool:
    """Whether ``a`` is read-only and so is every array it views, down to the one owning
    the memory: its values then change only if someone makes that owner writeable again
    (NumPy lets no view of a read-only base become writeable). Memory of another kind of
    object (a buffer, a memory map) does not count as frozen."""
    while a is not None:
        if not isinstance(a, np.ndarray) or a.flags.writeable:
            return False
        a = a.base
    return True


def _frozen_array(a: np.ndarray | None) -> np.ndarray | None:
    """``a`` if it is ``frozen``, else a read-only copy: never ``a`` made read-only in place,
    as a view of it made before (a caller's) would stay writeable and could change it."""
    if a is None or frozen(a):
        return a
    a = a.copy()
    a.flags.writeable = False
    return a


def unsigned_max(indices: np.ndarray) -> int:
    """The largest of the integer array ``indices`` read as unsigned, in one pass: a negative
    index is then huge, so ``unsigned_max(a) < n`` says that every index lies in [0, n).
    -1 for an empty array (within any range)."""
    if indices.size == 0:
        return -1
    return int(indices.view(_UNSIGNED[indices.dtype.itemsize]).max())


_UNSIGNED = {1: np.uint8, 2: np.uint16, 4: np.uint32, 8: np.uint64}  # by the item's bytes


def as_array(value, integer: bool, what: str) -> np.ndarray:
    """``value`` as a contiguous int64 (``integer``) or float64 array, refusing what would be
    coerced silently: floats, booleans or strings as indices (NumPy truncates 1.6 to 1),
    booleans, strings or complex numbers as coordinates, ragged lists. An empty array of any
    numeric type is accepted (``np.empty((0, 3))`` is float64)."""
    try:
        a = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nesting and the like
        raise MeshlightError(f"{what} must be a rectangular array of numbers ({exc})") from None
    allowed = "iu" if integer else "iuf"
    if a.dtype.kind not in allowed and not (a.size == 0 and a.dtype.kind in "iuf"):
        if a.dtype.kind == "O":  # mixed Python objects: accept only if they are all numbers
            kinds = {np.asarray(x).dtype.kind for x in a.ravel()}
            # (coordinates may also be objects that convert: Fraction, Decimal; booleans,
            # strings and complex numbers have kinds of their own)
            if kinds <= set(allowed) or (not integer and kinds <= set("iufO")):
                try:
                    return np.ascontiguousarray(a, dtype=np.int64 if integer else np.float64)
                except (TypeError, ValueError):
                    pass
        wanted = "integer vertex indices" if integer else "real numbers"
        hint = (
            "; convert with np.rint(...).astype(int) if they are whole"
            if a.dtype.kind == "f"
            else ""
        )
        raise MeshlightError(f"{what} must be {wanted}, got dtype {a.dtype}{hint}")
    return np.ascontiguousarray(a, dtype=np.int64 if integer else np.float64)


@dataclass(frozen=True, eq=False)
class Mesh:
    """A triangle mesh: V (n, 3) float64, F (m, 3) int64, optional normals (see module doc)."""

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None = None
    normal_faces: np.ndarray | None = None
    surface: Sphere | Ellipsoid | Torus | None = None
    name: str = "mesh"
    colors: np.ndarray | None = None

    def __post_init__(self) -> None:
        V = as_array(self.vertices, False, f"{self.name}: vertices")
        F = as_array(self.faces, True, f"{self.name}: faces")
        if V.ndim != 2 or V.shape[1] != 3:
            raise MeshlightError(f"{self.name}: vertices must have shape (n, 3), got {V.shape}")
        if F.ndim != 2 or F.shape[1] != 3:
            raise MeshlightError(f"{self.name}: faces must have shape (m, 3), got {F.shape}")
        N = None
        if self.normals is not None:
            N = as_array(self.normals, False, f"{self.name}: normals")
            if N.ndim != 2 or N.shape[1] != 3:
                raise MeshlightError(f"{self.name}: normals must have shape (k, 3), got {N.shape}")
        _check_values(self.name, V, F, N)
        object.__setattr__(self, "vertices", V)
        object.__setattr__(self, "faces", F)
        if N is not None:
            object.__setattr__(self, "normals", N)
            if self.normal_faces is None:
                if len(N) != len(V):
                    raise MeshlightError(
                        f"{self.name}: {len(N)} per-vertex normals for {len(V)} vertices"
                    )
            else:
                NF = as_array(self.normal_faces, True, f"{self.name}: normal_faces")
                if NF.shape != F.shape or unsigned_max(NF) >= len(N):
                    raise MeshlightError(
                        f"{self.name}: normal_faces must be (m, 3) indices into the normals"
                    )
                object.__setattr__(self, "normal_faces", NF)
        if self.colors is not None:
            object.__setattr__(self, "colors", _vertex_colors(self.colors, len(V), self.name))
        self._remember_checked()

    def _remember_checked(self) -> None:
        """Note that the arrays ``check`` reads passed (just now), if they are ``frozen``:
        kept on the instance (beside the fields: its ``__dict__`` written directly, as
        ``functools.cached_property`` does on a frozen dataclass), with the arrays
        themselves, so another array put in their place is checked again."""
        arrays = (self.vertices, self.faces, self.normals)
        if all(a is None or frozen(a) for a in arrays):
            self.__dict__["_checked"] = arrays

    def check(self) -> None:
        """Raise a MeshlightError naming the mesh unless its positions and normals are
        finite and its faces index its vertices: what construction checks, again, for a
        renderer (a caller may have changed the arrays since, every frame may be the first
        after that). Free for ``frozen`` arrays that passed before (a prepared mesh's,
        ``Mesh.frozen``): at a million faces the three passes took 3.3 ms a frame. So an
        array made writeable again, changed and frozen again is not checked again: change
        a copy and make a new Mesh of it."""
        known = self.__dict__.get("_checked")
        arrays = (self.vertices, self.faces, self.normals)
        if known is not None and all(a is b for a, b in zip(arrays, known, strict=True)):
            if all(a is None or frozen(a) for a in arrays):
                return
        F = np.asarray(self.faces, dtype=np.int64)
        _check_values(self.name, self.vertices, F, self.normals)
        self._remember_checked()

    def frozen(self) -> Mesh:
        """This mesh with read-only arrays (``frozen``: read-only copies of those that are
        not), so that renders ``check`` it once, not every frame. To change one, make a new
        Mesh of a copy. The copies cost a memcpy (a level-8 sphere's 63 MB: ~15 ms); making
        the arrays read-only in place would leave earlier views of them writeable."""
        names = ("vertices", "faces", "normals", "normal_faces", "colors")
        arrays = {k: _frozen_array(getattr(self, k)) for k in names}
        if all(a is getattr(self, k) for k, a in arrays.items()) and "_checked" in self.__dict__:
            return self
        return replace(self, **arrays)

    @property
    def n_vertices(self) -> int:
        """V, the number of vertices (rows of ``vertices``)."""
        return len(self.vertices)

    @property
    def n_faces(self) -> int:
        """F, the number of triangles (rows of ``faces``)."""
        return len(self.faces)

    def corner_normal_index(self) -> np.ndarray:
        """(m, 3) int64: for each face corner, the row of ``normals`` it uses."""
        if self.normals is None:
            raise MeshlightError(f"{self.name}: the mesh has no normals; compute them first")
        return self.faces if self.normal_faces is None else self.normal_faces

    def with_normals(self, normals: np.ndarray, normal_faces: np.ndarray | None = None) -> Mesh:
        """A copy carrying the given normals (per vertex, or per corner via ``normal_faces``)."""
        return replace(self, normals=normals, normal_faces=normal_faces)

    def per_vertex(self) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """(V (n', 3), F (m, 3), normals (n', 3) or None), one normal per vertex: crease
        normals (``normal_faces``) split each vertex into one per distinct (position,
        normal) pair, the way PLY, glTF and trimesh keep normals; otherwise the mesh's own
        arrays."""
        split = self._split_corners()
        if split is None:
            return self.vertices, self.faces, self.normals
        unique, inverse = split
        F = inverse.reshape(-1, 3).astype(np.int64)
        return self.vertices[unique[:, 0]], F, self.normals[unique[:, 1]]

    def per_vertex_colors(self) -> np.ndarray | None:
        """(n', 4) the colour of every vertex of ``per_vertex`` (a vertex split by crease
        normals keeps its colour on every copy), or None without colours."""
        split = None if self.colors is None else self._split_corners()
        return self.colors if split is None else self.colors[split[0][:, 0]]

    def _split_corners(self) -> tuple[np.ndarray, np.ndarray] | None:
        """None without crease normals; else the distinct (vertex, normal) pairs of the face
        corners (n', 2) int64, sorted, and each corner's row of them (3m,): the vertices of
        ``per_vertex``."""
        if self.normals is None or self.normal_faces is None:
            return None
        pairs = np.stack([self.faces.ravel(), self.normal_faces.ravel()], axis=1)
        return np.unique(pairs, axis=0, return_inverse=True)

    @classmethod
    def from_trimesh(cls, mesh, name: str | None = None) -> Mesh:
        """A Mesh of a ``trimesh.Trimesh``'s vertices and faces as they are (nothing merged
        or reordered), with its vertex normals when it has them (given to it or read from a
        file: trimesh's ``vertex_normals`` cache; normals trimesh would compute on request
        are not taken, so the caller's weighting applies; rescaled to unit length, or
        dropped if any is zero or not finite), and its vertex colours when it has them
        (``trimesh_colors``). name: default the trimesh's ``metadata["name"]``, else its
        file's stem, else "trimesh"."""
        if not _is_trimesh(mesh, "Trimesh"):
            raise MeshlightError(
                f"Mesh.from_trimesh: expected a trimesh.Trimesh, got {type(mesh).__name__}"
            )
        if name is None:
            meta = getattr(mesh, "metadata", None) or {}
            name = meta.get("name") or _stem(meta.get("file_name")) or "trimesh"
        normals = None
        if "vertex_normals" in mesh._cache:  # reading the property would compute them
            normals = np.array(mesh.vertex_normals, dtype=np.float64)
            length = np.linalg.norm(normals, axis=1) if normals.ndim == 2 else None
            if (
                normals.shape != mesh.vertices.shape
                or not (np.isfinite(length) & (length > 0)).all()
            ):
                normals = None  # unusable (zero, NaN): the caller's weighting applies
            else:
                off = np.abs(length - 1.0) > 1e-12  # unit ones exactly as given
                normals[off] /= length[off, None]
        return cls(
            np.array(mesh.vertices, dtype=np.float64),
            np.array(mesh.faces, dtype=np.int64),
            normals=normals,
            name=str(name),
            colors=trimesh_colors(mesh),
        )

    def to_trimesh(self):
        """A ``trimesh.Trimesh`` of this mesh (``process=False``: nothing merged), its
        ``vertex_normals`` the mesh's normals when it has them (crease normals split
        vertices, as ``per_vertex`` says), ``metadata["name"]`` its name."""
        import trimesh

        V, F, N = self.per_vertex()
        C = self.per_vertex_colors()
        colours = None if C is None else colors_8bit(C)
        t = trimesh.Trimesh(
            V.copy(), F.copy(), vertex_normals=N, vertex_colors=colours, process=False
        )
        t.metadata["name"] = self.name
        return t

    def with_colors(self, colors: np.ndarray | None) -> Mesh:
        """A copy carrying per-vertex colours (n, 3) or (n, 4) in [0, 1] (None: none)."""
        return replace(self, colors=colors)

    def __repr__(self) -> str:
        return f"Mesh({self.name!r}, V={self.n_vertices}, F={self.n_faces})"


def _check_values(name: str, V: np.ndarray, F: np.ndarray, N: np.ndarray | None) -> None:
    """A MeshlightError naming the mesh ``name`` unless the faces F (m, 3) int64 index the
    vertices V (n, 3) and V and the normals N (k, 3) (or None) are finite: what
    construction checks, and ``Mesh.check`` again."""
    if unsigned_max(F) >= len(V):
        raise MeshlightError(
            f"{name}: face indices must lie in [0, {len(V) - 1}], found [{F.min()}, {F.max()}]"
        )
    if not np.isfinite(V).all():
        bad = int((~np.isfinite(V)).any(axis=1).sum())
        raise MeshlightError(
            f"{name}: {bad} vertices have NaN or infinite coordinates; "
            "repair or drop them before use"
        )
    if N is not None and not np.isfinite(N).all():
        raise MeshlightError(f"{name}: normals contain NaN or infinite values")


def colors_8bit(colors: np.ndarray) -> np.ndarray:
    """Colours (n, 3 or 4) in [0, 1] as uint8 (0-255, rounded to the nearest, half to
    even): as PLY files and trimesh keep them (``trimesh_colors`` reads them back)."""
    return np.rint(255.0 * colors).astype(np.uint8)


def trimesh_colors(geometry) -> np.ndarray | None:
    """The per-vertex RGBA colours (n, 4) float64 in [0, 1] of a ``trimesh.Trimesh`` (8
    bits, as trimesh keeps them), or None if it has none (reading ``vertex_colors``
    otherwise makes up a default)."""
    visual = getattr(geometry, "visual", None)
    if visual is None or getattr(visual, "kind", None) != "vertex":
        return None
    return np.asarray(visual.vertex_colors, dtype=np.float64) / 255.0


def _is_trimesh(obj, kind: str) -> bool:
    """Whether obj is a trimesh ``kind`` ("Trimesh", "Scene"), by its classes' names and
    modules: no import of trimesh just to ask."""
    return any(
        c.__name__ == kind and c.__module__.split(".")[0] == "trimesh" for c in type(obj).__mro__
    )


def _stem(file_name) -> str | None:
    if not file_name:
        return None
    from pathlib import PurePath

    return PurePath(str(file_name)).stem or None


def is_mesh(obj) -> bool:
    """Whether ``as_mesh`` takes obj: a Mesh, a ``trimesh.Trimesh`` or a ``trimesh.Scene``."""
    return isinstance(obj, Mesh) or _is_trimesh(obj, "Trimesh") or _is_trimesh(obj, "Scene")


def as_mesh(mesh, what: str = "mesh") -> Mesh:
    """``mesh`` as a Mesh: a Mesh as it is, a ``trimesh.Trimesh`` through
    ``Mesh.from_trimesh``, a ``trimesh.Scene`` joined (``Scene.to_mesh``: its transforms
    applied) first; anything else is a MeshlightError naming ``what`` and its type."""
    if isinstance(mesh, Mesh):
        return mesh
    if _is_trimesh(mesh, "Trimesh"):
        return Mesh.from_trimesh(mesh)
    if _is_trimesh(mesh, "Scene"):
        joined = mesh.to_mesh()
        name = (mesh.metadata or {}).get("name") or _stem(mesh.metadata.get("file_name"))
        return Mesh.from_trimesh(joined, name=name)
    raise MeshlightError(
        f"{what} must be a meshlight Mesh or a trimesh.Trimesh (or trimesh.Scene), "
        f"got {type(mesh).__module__}.{type(mesh).__name__}"
    )


def _vertex_colors(colors, n: int, name: str) -> np.ndarray:
    """Per-vertex colours as (n, 4) float64 RGBA in [0, 1] (alpha 1 where not given)."""
    C = as_array(colors, False, f"{name}: colors")
    if C.ndim != 2 or C.shape[1] not in (3, 4) or len(C) != n:
        raise MeshlightError(
            f"{name}: colors must have shape ({n}, 3) or ({n}, 4) (RGB[A] per vertex), "
            f"got {C.shape}"
        )
    if not (np.isfinite(C).all() and C.min(initial=0.0) >= 0.0 and C.max(initial=0.0) <= 1.0):
        raise MeshlightError(f"{name}: colors must lie in [0, 1] (and be finite)")
    if C.shape[1] == 3:
        C = np.concatenate([C, np.ones((n, 1))], axis=1)
    return C
