"""Meshes in and out of files (written atomically, through ``meshlight.files``).

Mesh formats, chosen by the file extension: OBJ, PLY, STL, OFF, GLB (read through trimesh,
with ``process=False`` so nothing is merged or reordered behind your back).

What each format keeps:

- OBJ: positions and normals (``vn``, per corner through ``f v//vn``, so crease normals
  survive), written with 17 significant digits; vertex colours as the common
  ``v x y z r g b`` extension (read through trimesh in 8 bits).
- PLY: positions and per-vertex normals (``nx ny nz``), both float64, binary; vertex colours
  as ``red green blue alpha`` (uchar, as PLY readers expect: 8 bits).
- Vertex colours (``Mesh.colors``) are read from PLY and OBJ and written to them; the
  other formats drop them.
- GLB: positions and ``NORMAL`` (float32, as glTF stores them); the scene's transforms are
  applied (a mirroring one turns its faces' winding back, as glTF says) and all its
  triangle meshes joined.
- STL: positions (float32) and no vertex normals (only facet normals, recomputed by
  readers). STL is a triangle soup, so exact duplicate positions are welded on reading:
  the only sharing the format can mean.
- OFF: positions only, written with 17 significant digits.

PLY and GLB hold one normal per vertex: a mesh with crease normals (``normal_faces``) is
written with one vertex per distinct (position, normal) pair there (and trimesh reads an OBJ
the same way). So a file with normals is read back welded: bit-identical positions become one
vertex and the normals stay per corner (``normal_faces``), so a creased mesh keeps its
topology (a cube has 8 vertices, is watertight) and its normals through any round trip.
An OBJ is read with its own vertices (its ``v`` lines): trimesh splits a vertex wherever its
corners differ in texture coordinates (every UV seam) and between materials (``usemtl``),
which tore the mesh open there (seams in the normals, holes for subdivision and the quality
report), so its pieces are welded back by position, unless two of the file's own vertices
share a position (a two-sided sheet, a sliver): then the file keeps them apart, as trimesh
reads it.

Every write goes to a temporary file in the target's folder and is renamed over the target
only when complete (``os.replace``), so a failed write never leaves a half-written file.
What trimesh's OBJ and OFF readers misread is put right in ``io.obj`` and ``io.off``.
"""

from __future__ import annotations

import re
import warnings
from io import BytesIO
from pathlib import Path

import numpy as np

from ..errors import MeshlightError, MeshlightWarning
from ..files import atomic_write_bytes, atomic_write_text, check_file, check_parent, read_bytes
from ..mesh import Mesh, as_mesh, colors_8bit, trimesh_colors
from . import obj, off

MESH_FORMATS = ("obj", "ply", "stl", "off", "glb")
"""File extensions (lower case, no dot) that load_mesh and save_mesh understand."""


# ------------------------------------------------------------------------------- reading


def mesh_format(path: Path) -> str:
    """The mesh format of ``path`` by its extension (one of ``MESH_FORMATS``), or a
    MeshlightError naming the path and the formats there are."""
    ext = path.suffix.lower().lstrip(".")
    if ext not in MESH_FORMATS:
        shown = path.suffix or "(no extension)"
        raise MeshlightError(
            f"{path}: unknown mesh format {shown}; use one of "
            + ", ".join(f".{e}" for e in MESH_FORMATS)
        )
    return ext


def _file_normals(geometry) -> np.ndarray | None:
    """The vertex normals a trimesh geometry was loaded with (None if the file had none)."""
    if "vertex_normals" not in geometry._cache:  # reading the property would compute them
        return None
    return np.array(geometry.vertex_normals, dtype=np.float64)


def _triangle_parts(loaded, path: Path) -> list[tuple]:
    """(V, F, N or None, colours or None) of every triangle mesh in what trimesh loaded,
    scene transforms applied (normals by the inverse transpose, renormalised)."""
    import trimesh

    if isinstance(loaded, trimesh.Scene):
        placed = []
        for node in loaded.graph.nodes_geometry:
            transform, geometry_name = loaded.graph[node]
            placed.append((np.asarray(transform, dtype=np.float64), loaded.geometry[geometry_name]))
    else:
        placed = [(np.eye(4), loaded)]
    parts = []
    for T, g in placed:
        if not isinstance(g, trimesh.Trimesh) or len(g.faces) == 0:
            continue
        V = np.asarray(g.vertices, dtype=np.float64)
        F = np.asarray(g.faces, dtype=np.int64)
        N = _file_normals(g)
        if not np.array_equal(T, np.eye(4)):
            V = V @ T[:3, :3].T + T[:3, 3]
            if N is not None:
                N = N @ np.linalg.inv(T[:3, :3])
            if np.linalg.det(T[:3, :3]) < 0:  # a mirror turns the winding (glTF 3.7.2.1)
                F = F[:, [0, 2, 1]]
        parts.append((V, F, N, trimesh_colors(g)))
    if not parts:
        raise MeshlightError(
            f"{path}: the file contains no triangles (empty, truncated, or only points or "
            "lines); give a mesh with triangle or polygon faces"
        )
    return parts


def load_mesh(path, name: str | None = None) -> Mesh:
    """Read a triangle mesh (OBJ, PLY, STL, OFF, GLB; polygons are triangulated).

    Returns a Mesh named ``name`` (default: the file's stem) with the file's vertex normals
    (rescaled to unit length; per corner through ``normal_faces`` where welding merged
    positions) when it has them, else ``normals`` None; zero or non-finite file normals are
    dropped with a warning. See the module docstring for
    what each format keeps.
    """
    import trimesh

    path = Path(path)
    ext = mesh_format(path)
    check_file(path, "mesh file")
    if not path.is_file():  # (a pipe or a device: trimesh and the OBJ checks read files)
        raise MeshlightError(f"{path}: is not a regular file; give a mesh file")
    source, options = str(path), {}
    if ext == "off":
        data = off.plain_text(read_bytes(path, "mesh file"))
        source = BytesIO(data)
    if ext == "obj":
        data = obj.checked_text(obj.plain_text(read_bytes(path, "mesh file")), path)
        from trimesh.resolvers import FilePathResolver

        # the bytes read once, for the checks and for trimesh (its materials found beside
        # the file)
        source, options = BytesIO(data), {"resolver": FilePathResolver(source)}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            loaded = trimesh.load(source, file_type=ext, process=False, **options)
    except Exception as exc:  # trimesh raises anything from its parsers
        raise MeshlightError(
            f"{path}: cannot read it as {ext.upper()} ({exc}); check or re-export the file"
        ) from exc
    parts_V, parts_F, parts_N, parts_C = zip(*_triangle_parts(loaded, path), strict=True)
    if ext == "off":
        off.refuse_missing_faces(path, data)
    offsets = np.cumsum([0] + [len(v) for v in parts_V[:-1]])
    V = np.concatenate(parts_V)
    F = np.concatenate([f + o for f, o in zip(parts_F, offsets, strict=True)])
    N = None if any(n is None for n in parts_N) else np.concatenate(parts_N)
    C = None if any(c is None for c in parts_C) else np.concatenate(parts_C)
    if ext == "stl":
        N = None
    name = name or path.stem
    if N is not None:
        N = _unit_file_normals(N, path)
    elif ext == "obj" and (data.startswith(b"vn ") or b"\nvn " in data):
        warnings.warn(
            MeshlightWarning(
                f"{path}: the file's vertex normals (vn) are not used: some face has none, "
                "or names one past the last; normals = 'file' will fail"
            ),
            stacklevel=2,
        )
    if not np.isfinite(V).all():
        raise MeshlightError(
            f"{path}: some vertex coordinates are NaN or infinite; repair the file"
        )
    NF = None
    # a soup, or vertices split to carry their normals, texture coordinates or materials
    if ext in ("stl", "obj") or N is not None:
        welded, index = _weld_exact(V)
        first = _first_of(index)
        # (vertices that differ in colour stay apart: a colour is per vertex)
        same_colour = C is None or np.array_equal(C, C[first][index])
        # an OBJ's own vertices stay apart even where they coincide (a two-sided sheet, a
        # sliver): welding by position is welding trimesh's pieces back only where no two
        # of the file's vertices that faces use share a position
        own = ext != "obj" or len(welded) == len(V) or obj.vertices_apart(data, len(welded))
        if len(welded) < len(V) and same_colour and own:
            V, F, NF = welded, index[F], (None if N is None else F)
            C = None if C is None else C[first]
    try:
        return Mesh(V, F, normals=N, normal_faces=NF, name=name, colors=C)
    except MeshlightError as exc:  # (a face index past the vertices, say): name the file
        problem = str(exc).removeprefix(f"{name}: ")
        raise MeshlightError(f"{path}: {problem}; check or re-export the file") from None


def _first_of(index: np.ndarray) -> np.ndarray:
    """(k,) for each welded vertex 0..k-1 the first old vertex ``index`` maps to it."""
    first = np.full(int(index.max(initial=-1)) + 1, len(index), dtype=np.int64)
    np.minimum.at(first, index, np.arange(len(index)))
    return first


def _weld_exact(V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge identical positions, numbered by first appearance: (V_new, old -> new)."""
    n = len(V)
    order = np.lexsort(V.T[::-1])  # stable: each run of equal rows starts at its first vertex
    Vs = V[order]
    starts = np.ones(n, dtype=bool)
    np.any(Vs[1:] != Vs[:-1], axis=1, out=starts[1:])
    if starts.all():
        return V, np.arange(n)
    first = order[starts]
    by_first = np.argsort(first)
    rank = np.empty_like(by_first)
    rank[by_first] = np.arange(len(by_first))
    index = np.empty(n, dtype=np.int64)
    index[order] = rank[np.cumsum(starts) - 1]
    return V[first[by_first]], index


def _unit_file_normals(N: np.ndarray, path: Path) -> np.ndarray | None:
    length = np.linalg.norm(N, axis=1)
    bad = ~(np.isfinite(length) & (length > 0))
    if bad.any():
        warnings.warn(
            MeshlightWarning(
                f"{path}: {int(bad.sum())} of {len(N)} vertex normals in the file are zero or "
                "not finite; the file's normals are ignored (normals = 'file' will fail)"
            ),
            stacklevel=3,
        )
        return None
    off = np.abs(length - 1.0) > 1e-12  # rescale only what is not unit already: exact round trips
    N[off] /= length[off, None]
    return N


# ------------------------------------------------------------------------------- writing


def _obj_text(mesh: Mesh) -> str:
    V, F = mesh.vertices, mesh.faces + 1
    if mesh.colors is None:
        vertices = ("v %.17g %.17g %.17g\n" * len(V)) % tuple(V.ravel())
    else:  # the common "v x y z r g b" extension
        rows = np.concatenate([V, mesh.colors[:, :3]], axis=1)
        vertices = ("v %.17g %.17g %.17g %.17g %.17g %.17g\n" * len(V)) % tuple(rows.ravel())
    parts = [f"# meshlight\no {_one_line(mesh.name)}\n", vertices]
    if mesh.normals is None:
        parts.append(("f %d %d %d\n" * len(F)) % tuple(F.ravel()))
    else:
        N = mesh.normals
        NF = mesh.corner_normal_index() + 1
        parts.append(("vn %.17g %.17g %.17g\n" * len(N)) % tuple(N.ravel()))
        corners = np.stack([F, NF], axis=2).ravel()
        parts.append(("f %d//%d %d//%d %d//%d\n" * len(F)) % tuple(corners))
    return "".join(parts)


def _ply_bytes(mesh: Mesh) -> bytes:
    """Binary little-endian PLY with float64 positions (and normals) and int32 faces."""
    V, F, N = mesh.per_vertex()
    C = _colors_per_vertex(mesh)
    fields = [("x", "<f8"), ("y", "<f8"), ("z", "<f8")]
    if N is not None:
        fields += [("nx", "<f8"), ("ny", "<f8"), ("nz", "<f8")]
    if C is not None:
        fields += [(name, "u1") for name in ("red", "green", "blue", "alpha")]
    vertex = np.empty(len(V), dtype=fields)
    vertex["x"], vertex["y"], vertex["z"] = V.T
    if N is not None:
        vertex["nx"], vertex["ny"], vertex["nz"] = N.T
    if C is not None:
        for name, column in zip(("red", "green", "blue", "alpha"), C.T, strict=True):
            vertex[name] = column
    face = np.empty(len(F), dtype=[("n", "u1"), ("v", "<i4", (3,))])
    face["n"], face["v"] = 3, F
    kinds = {"<f8": "double", "u1": "uchar"}
    props = "".join(f"property {kinds[kind]} {name}\n" for name, kind in fields)
    header = (
        f"ply\nformat binary_little_endian 1.0\ncomment meshlight {_ply_comment(mesh.name)}\n"
        f"element vertex {len(V)}\n{props}element face {len(F)}\n"
        "property list uchar int vertex_indices\nend_header\n"
    )
    return header.encode("ascii") + vertex.tobytes() + face.tobytes()


def _one_line(name: str) -> str:
    """``name`` with its control characters (a newline would start a line of the file's
    own: a vertex, a face, ``end_header``) as spaces, and what UTF-8 cannot hold (the
    surrogates that stand for the undecodable bytes of a file name, the stem of
    ``b"\\xff.obj"``) as Python escapes (\\udcff)."""
    one = re.sub(r"[\x00-\x1f\x7f]", " ", name)
    return one.encode("utf-8", "backslashreplace").decode("utf-8")


def _ply_comment(name: str) -> str:
    """``_one_line(name)`` in ASCII, as a PLY header must be (other characters as Python
    escapes, \\xe9), without the word ``end_header`` (trimesh's reader ends the header at
    the first one, even inside a comment)."""
    text = _one_line(name).encode("ascii", "backslashreplace").decode("ascii")
    return text.replace("end_header", "end-header")


def _colors_per_vertex(mesh: Mesh) -> np.ndarray | None:
    """(n', 4) uint8 RGBA per vertex of ``mesh.per_vertex()`` (crease normals split
    vertices, each keeps its colour), or None without colours."""
    C = mesh.per_vertex_colors()
    return None if C is None else colors_8bit(C)


def _trimesh_bytes(mesh: Mesh, ext: str) -> bytes:
    import trimesh

    V, F, N = mesh.per_vertex()
    tm = trimesh.Trimesh(V, F, vertex_normals=N, process=False)
    if ext == "glb":
        return trimesh.exchange.gltf.export_glb(tm, include_normals=N is not None)
    return trimesh.exchange.stl.export_stl(tm)


#: the formats that hold vertex normals (STL has facet normals only, OFF positions only)
NORMAL_FORMATS = ("obj", "ply", "glb")
#: the formats whose positions are float32 (the others keep float64's digits)
_FLOAT32_FORMATS = ("stl", "glb")
_FLOAT32_MAX = float(np.finfo(np.float32).max)


def save_mesh(mesh: Mesh, path) -> Path:
    """Write ``mesh`` to ``path`` in the format of its extension, atomically.

    Normals are written where the format can hold them (OBJ, PLY, GLB; see the module
    docstring). mesh: a Mesh or ``trimesh.Trimesh``, with at least one face (``load_mesh``
    refuses a file without triangles). Returns the path.
    """
    mesh = as_mesh(mesh)
    path = Path(path)
    ext = mesh_format(path)
    if mesh.n_faces == 0:
        raise MeshlightError(
            f"{path}: the mesh {mesh.name!r} has no faces; a mesh file needs at least one "
            "triangle (load_mesh refuses one without)"
        )
    if ext in _FLOAT32_FORMATS:
        biggest = float(np.abs(mesh.vertices).max(initial=0.0))
        if biggest > _FLOAT32_MAX:
            raise MeshlightError(
                f"{path}: {ext.upper()} stores float32 coordinates (magnitude up to "
                f"{_FLOAT32_MAX:.3g}), and this mesh reaches {biggest:.3g}; save "
                "it as .ply, .obj or .off (float64), or scale it down"
            )
    check_parent(path)
    if ext == "obj":
        return atomic_write_text(path, _obj_text(mesh))
    if ext == "ply":
        return atomic_write_bytes(path, _ply_bytes(mesh))
    if ext == "off":
        return atomic_write_text(path, off.off_text(mesh))
    return atomic_write_bytes(path, _trimesh_bytes(mesh, ext))
