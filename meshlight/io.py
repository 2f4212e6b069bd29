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
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path

import numpy as np

from .errors import MeshlightError, MeshlightWarning
from .files import atomic_write_bytes, atomic_write_text, check_file, check_parent, read_bytes
from .mesh import Mesh, as_mesh, trimesh_colors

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
        data = read_bytes(path, "mesh file")
        source = BytesIO(data)
    if ext == "obj":
        data = _checked_obj(_plain_obj(read_bytes(path, "mesh file")), path)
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
        _refuse_missing_off_faces(path, data, len(parts_F[0]))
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
        own = ext != "obj" or len(welded) == len(V) or _obj_vertices_apart(data, len(welded))
        if len(welded) < len(V) and same_colour and own:
            V, F, NF = welded, index[F], (None if N is None else F)
            C = None if C is None else C[first]
    try:
        return Mesh(V, F, normals=N, normal_faces=NF, name=name, colors=C)
    except MeshlightError as exc:  # (a face index past the vertices, say): name the file
        problem = str(exc).removeprefix(f"{name}: ")
        raise MeshlightError(f"{path}: {problem}; check or re-export the file") from None


_BOM = b"\xef\xbb\xbf"  # UTF-8's byte-order mark, which editors on Windows write
_OBJ_COMMENT = re.compile(rb"#[^\r\n]*")
_OBJ_INDENT = re.compile(rb"(?m)^ +")


def _inline_comment(data: bytes) -> bool:
    """Whether a ``#`` in ``data`` follows something on its line (whole-line comments, as a
    file's header, are passed over one by one: memchr finds each)."""
    at = data.find(b"#")
    while at >= 0:
        start = data.rfind(b"\n", 0, at) + 1
        if data[start:at].strip(b" \t\r"):
            return True
        at = data.find(b"#", at + 1)
    return False


def _plain_obj(data: bytes) -> bytes:
    """The OBJ bytes ``data`` as trimesh's reader understands them, line for line (so
    line numbers stay): no leading byte-order mark, no comments (``#`` to the end of the
    line), tabs as spaces, no indentation and continued lines joined. trimesh's reader
    looks for lines that start ``"v "`` and ``"f "``: it read the byte-order mark and the
    first vertex as junk, failed on a comment after a vertex or face, and skipped a
    tab-separated or indented vertex or face line without a word (another mesh, or faces
    missing, silently)."""
    data = data.removeprefix(_BOM)
    if _inline_comment(data):  # (a whole-line comment trimesh skips: no pass over the file)
        data = _OBJ_COMMENT.sub(b"", data)
    if b"\t" in data:
        data = data.replace(b"\t", b" ")
    if b"\\\n" in data or b"\\\r\n" in data:
        data = _joined_lines(data)
    if data.startswith(b" ") or b"\n " in data:  # (the scan costs, the test does not)
        data = _OBJ_INDENT.sub(b"", data)
    return data


def _joined_lines(data: bytes) -> bytes:
    """``data`` with every line that ends in a backslash (OBJ's continuation) joined to the
    next, the backslash and line break as spaces, and the line breaks taken out moved to
    the end of the joined line: the same number of lines, each logical line on the line
    where it starts (so the face corners' checks read a continued face whole, and their
    line numbers are the file's)."""
    buf = np.frombuffer(data, dtype=np.uint8)
    newline = np.flatnonzero(buf == ord("\n"))
    before = buf[np.maximum(newline - 1, 0)] * (newline > 0)
    cr = before == ord("\r")
    mark = np.where(cr, newline - 2, newline - 1)  # where a continuation's backslash stands
    go_on = (mark >= 0) & (buf[np.maximum(mark, 0)] == ord("\\"))
    out = buf.copy()
    out[mark[go_on]] = ord(" ")
    out[(newline - 1)[go_on & cr]] = ord(" ")
    out[newline[go_on]] = ord(" ")
    repeat = np.ones(len(buf), dtype=np.int64)
    # each line break that ends a logical line also writes the ones its continuations lost
    taken = np.cumsum(go_on)
    ends = newline[~go_on]
    lost = np.diff(np.concatenate([[0], taken[~go_on]]))
    repeat[ends] += lost
    tail = int(taken[-1]) - int(lost.sum())  # (continuations after the last line break)
    return np.repeat(out, repeat).tobytes() + b"\n" * tail


def _checked_obj(data: bytes, path: Path) -> bytes:
    """The OBJ bytes ``data`` (``_plain_obj``'s) as trimesh reads them right: relative
    indices made absolute; a MeshlightError naming the line of a face with vertex index 0,
    or with bare corners beside slashed ones, which trimesh reads as other vertices (a
    wrong mesh, silently).

    A relative index -k names the k-th last ``v`` (``vt``, ``vn``) line *before* its face
    line; trimesh counts back from the file's last one instead, so a file that writes each
    object's vertices and then its faces with -3 -2 -1 (as some exporters do) was read with
    every object's faces on the last object's vertices."""
    corners = _ObjCorners.of(data)
    if corners is None:
        return data
    for found, what in (
        (
            corners.first_index_zero(),
            "a face with vertex index 0 (OBJ numbers vertices from 1, or from -1 "
            "backwards); fix the file",
        ),
        (
            corners.first_mixed(),
            "a face mixes corners written v and v/vt/vn (trimesh reads it as other "
            "vertices); write every corner of a face the same way",
        ),
    ):
        if found is not None:
            raise MeshlightError(f"{path}: line {corners.line_number(found)}: {what}")
    absolute = corners.absolute(path)
    return data if absolute is None else absolute


@dataclass(frozen=True, eq=False)
class _ObjCorners:
    """The corners of an OBJ's face lines (``f`` then corners ``v``, ``v/vt``, ``v//vn`` or
    ``v/vt/vn``, space-separated: ``_plain_obj``'s bytes), found with array operations over
    the file's bytes, not a loop over its lines. ``buf`` the bytes (N,) uint8; per line
    (L,): ``kind`` its first two bytes (``b"f "``, ``b"v "``, ...) as uint16; per face
    line (g,): ``face_line`` its line; per corner (k,): ``begin``, ``end``
    its bytes [begin, end), ``face`` its face line (into ``face_line``), ``slashes`` how many
    '/' it holds; ``slash_at`` the face lines' slashes, sorted positions."""

    buf: np.ndarray
    kind: np.ndarray
    face_line: np.ndarray
    begin: np.ndarray
    end: np.ndarray
    face: np.ndarray
    slashes: np.ndarray
    slash_at: np.ndarray

    @classmethod
    def of(cls, data: bytes) -> _ObjCorners | None:
        """The face corners of ``data``, or None for a file without face lines."""
        buf = np.frombuffer(data, dtype=np.uint8)
        n = len(buf)
        newline = np.flatnonzero(buf == ord("\n"))
        start = np.concatenate([[0], newline + 1])
        stop = np.concatenate([newline, [n]])
        keep = start < n  # (no line after a final newline)
        start, stop = start[keep], stop[keep]
        second = buf[np.minimum(start + 1, n - 1)] * (start + 1 < n)
        kind = (buf[start].astype(np.uint16) << 8) | second
        face_line = np.flatnonzero(kind == _KIND[b"f "])
        if not len(face_line):
            return None
        lo = start[face_line] + 1  # the space after "f": every corner follows a space
        hi = stop[face_line]
        hi = hi - (buf[hi - 1] == ord("\r"))
        edge = np.zeros(n + 1, dtype=np.int8)
        edge[lo], edge[hi] = 1, -1  # (face lines never touch: lo and hi are all distinct)
        inside = np.cumsum(edge[:n], dtype=np.int8).view(bool)
        space = np.flatnonzero((buf == ord(" ")) & inside)
        face = np.searchsorted(lo, space, side="right") - 1
        same = np.zeros(len(space), dtype=bool)
        same[:-1] = face[1:] == face[:-1]
        end = np.where(same, np.roll(space, -1), hi[face])
        begin = space + 1
        real = end > begin  # (two spaces in a row hold no corner)
        begin, end, face = begin[real], end[real], face[real]
        slash_at = np.flatnonzero((buf == ord("/")) & inside)
        slashes = np.searchsorted(slash_at, end) - np.searchsorted(slash_at, begin)
        return cls(buf, kind, face_line, begin, end, face, slashes, slash_at)

    def line_number(self, face: int) -> int:
        """The 1-based line number of face line ``face``."""
        return int(self.face_line[face]) + 1

    def first_index_zero(self) -> int | None:
        """The first face line with a corner whose vertex index is 0, or None."""
        b = self.buf
        after = b[np.minimum(self.begin + 1, len(b) - 1)]
        zero = (b[self.begin] == ord("0")) & ((self.end == self.begin + 1) | (after == ord("/")))
        return int(self.face[np.argmax(zero)]) if zero.any() else None

    def first_mixed(self) -> int | None:
        """The first face line with a bare corner ("2") beside a slashed one ("1/1/1")."""
        bare = np.zeros(len(self.face_line), dtype=bool)
        slashed = np.zeros(len(self.face_line), dtype=bool)
        bare[self.face[self.slashes == 0]] = True
        slashed[self.face[self.slashes > 0]] = True
        mixed = bare & slashed
        return int(np.argmax(mixed)) if mixed.any() else None

    def absolute(self, path: Path) -> bytes | None:
        """The file's bytes with every relative index (-k: the k-th last ``v``, ``vt`` or
        ``vn`` line before the face line) written as the absolute one, or None without
        relative indices; MeshlightError naming the line of one that counts back past the
        first line of its kind."""
        b, n = self.buf, len(self.buf)
        minus = np.flatnonzero(b == ord("-"))
        minus = minus[(minus > 0) & np.isin(b[np.maximum(minus - 1, 0)], _FIELD_STARTS)]
        corner = np.searchsorted(self.begin, minus, side="right") - 1
        ok = corner >= 0
        ok[ok] = minus[ok] < self.end[corner[ok]]  # (within a face corner)
        minus, corner = minus[ok], corner[ok]
        if not len(minus):
            return None
        field = np.searchsorted(self.slash_at, minus) - np.searchsorted(
            self.slash_at, self.begin[corner]
        )  # 0: v, 1: vt, 2: vn
        value = np.zeros(len(minus), dtype=np.int64)
        stop = minus + 1
        for _ in range(19):  # (digits, at most an int64's)
            digit = b[np.minimum(stop, n - 1)].astype(np.int64) - ord("0")
            more = (stop < self.end[corner]) & (digit >= 0) & (digit <= 9)
            if not more.any():
                break
            value = np.where(more, value * 10 + digit, value)
            stop = stop + more
        counted = (field <= 2) & (stop > minus + 1)
        minus, corner, field, value, stop = (
            a[counted] for a in (minus, corner, field, value, stop)
        )
        line = self.face_line[self.face[corner]]
        defined = np.stack(  # (3, L) the v, vt and vn lines before each line
            [np.cumsum(self.kind == _KIND[k]) for k in (b"v ", b"vt", b"vn")]
        )
        index = defined[field, line] + 1 - value
        if (index < 1).any():
            i = int(np.argmax(index < 1))
            kind = ("v", "vt", "vn")[field[i]]
            raise MeshlightError(
                f"{path}: line {line[i] + 1}: the relative index -{value[i]} counts back past "
                f"the first {kind} line (only {defined[field[i], line[i]]} come before it); "
                "fix the file"
            )
        return _spliced(b, minus, stop, index)


def _obj_vertices_apart(data: bytes, positions: int) -> bool:
    """Whether the OBJ's own vertices (``v`` lines) that its faces use lie at ``positions``
    distinct positions, no two at one (``data``: ``_checked_obj``'s bytes, every index
    absolute). Counted by the ``v`` lines where every one is used (most files: a count of
    bytes), else by the faces' vertex indices."""
    lines = data.startswith(b"v ") + data.count(b"\nv ")
    return positions == lines or positions == _obj_vertices_used(data)


def _obj_vertices_used(data: bytes) -> int:
    """How many of the OBJ's own vertices (``v`` lines) its faces use (``data``:
    ``_checked_obj``'s bytes, every index absolute)."""
    corners = _ObjCorners.of(data)
    if corners is None:
        return 0
    b, n = corners.buf, len(corners.buf)
    value = np.zeros(len(corners.begin), dtype=np.int64)
    stop = corners.begin.copy()
    for _ in range(19):  # (digits up to the first '/' or the corner's end: an int64's)
        digit = b[np.minimum(stop, n - 1)].astype(np.int64) - ord("0")
        more = (stop < corners.end) & (digit >= 0) & (digit <= 9)
        if not more.any():
            break
        value = np.where(more, value * 10 + digit, value)
        stop += more
    return int(np.count_nonzero(np.bincount(value)[1:]))


_KIND = {k: (k[0] << 8) | k[1] for k in (b"f ", b"v ", b"vt", b"vn")}
_FIELD_STARTS = np.array([ord(" "), ord("/")], dtype=np.uint8)


def _spliced(buf: np.ndarray, begin: np.ndarray, end: np.ndarray, numbers: np.ndarray) -> bytes:
    """``buf`` (N,) uint8 with each range [begin_i, end_i) (sorted, disjoint) replaced by
    the decimal digits of ``numbers[i]`` (>= 1), as bytes."""
    digits = np.ones(len(numbers), dtype=np.int64)
    for power in range(1, 19):
        digits += numbers >= 10**power
    edge = np.zeros(len(buf) + 1, dtype=np.int8)
    edge[begin], edge[end] = 1, -1  # (an end is never another range's begin: a separator)
    kept = buf[~np.cumsum(edge[:-1], dtype=np.int8).view(bool)]
    removed = np.concatenate([[0], np.cumsum(end - begin)[:-1]])
    start = begin - removed + np.cumsum(digits) - digits  # each number's first digit, out
    out = np.empty(len(kept) + int(digits.sum()), dtype=np.uint8)
    free = np.ones(len(out), dtype=bool)
    rest = numbers.copy()
    for place in range(int(digits.max())):  # the digits from the last, all numbers at once
        live = digits > place
        at = start[live] + digits[live] - 1 - place
        out[at] = rest[live] % 10 + ord("0")
        free[at] = False
        rest //= 10
    out[free] = kept
    return out.tobytes()


# an OFF header up to its vertex and face counts (comments and blank lines allowed)
_OFF_COUNTS = re.compile(rb"\A(?:\s|#[^\n]*)*C?OFF(?:\s|#[^\n]*)*?(\d+)\s+(\d+)")
_NUMBER_START = np.frombuffer(b"0123456789+-.", dtype=np.uint8)


def _refuse_missing_off_faces(path: Path, data: bytes, triangles: int) -> None:
    """A MeshlightError when the OFF file ``data`` holds fewer faces than its header
    announces: fewer face lines after its vertices, a last face line with fewer vertices
    than it says, or fewer ``triangles`` read than faces announced (every polygon gives at
    least one). trimesh reads the face lines there are, so a truncated file lost its last
    faces (or the last polygon's last corners) silently."""
    counts = _OFF_COUNTS.match(data)
    if counts is None:
        return
    n_vertices, n_faces = int(counts[1]), int(counts[2])
    after = data.find(b"\n", counts.end()) + 1 or len(data)  # (after the counts' line)
    buf = np.frombuffer(data, dtype=np.uint8, offset=after)
    start = np.concatenate([[0], np.flatnonzero(buf == ord("\n")) + 1])
    start = start[start < len(buf)]
    for _ in range(64):  # (indented lines: each start moved past its blanks, all at once)
        blank = (buf[start] == ord(" ")) | (buf[start] == ord("\t"))
        if not blank.any():
            break
        start = np.minimum(start + blank, len(buf) - 1)
    lines = start[np.isin(buf[start], _NUMBER_START)]  # (not blank, not a comment)
    faces = len(lines) - n_vertices
    if faces >= n_faces and faces > 0:
        at = after + int(lines[n_vertices + n_faces - 1])
        last = data[at : data.find(b"\n", at) + 1 or len(data)]
        words = last.split(b"#")[0].split()
        if words[0].isdigit() and len(words) < 1 + int(words[0]):
            faces = n_faces - 1  # (the last polygon cut short)
    read = min(faces, triangles)
    if read < n_faces:
        raise MeshlightError(
            f"{path}: the header announces {n_faces} faces, but only {max(read, 0)} could be "
            "read (a truncated or malformed file); check or re-export the file"
        )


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
    return None if C is None else np.rint(255.0 * C).astype(np.uint8)


def _trimesh_bytes(mesh: Mesh, ext: str) -> bytes:
    import trimesh

    V, F, N = mesh.per_vertex()
    tm = trimesh.Trimesh(V, F, vertex_normals=N, process=False)
    if ext == "glb":
        return trimesh.exchange.gltf.export_glb(tm, include_normals=N is not None)
    return trimesh.exchange.stl.export_stl(tm)


def _off_text(mesh: Mesh) -> str:
    """OFF with 17 significant digits (trimesh's writer fixed 17 decimals: a mesh 1e-20
    across was all zeros, one of 1e-5 kept 11 digits) and the mesh's own vertices (split
    per normal, as formats with normals need, a creased cube was read back as 24)."""
    V, F = mesh.vertices, mesh.faces
    vertices = ("%.17g %.17g %.17g\n" * len(V)) % tuple(V.ravel())
    faces = ("3 %d %d %d\n" * len(F)) % tuple(F.ravel())
    return f"OFF\n{len(V)} {len(F)} 0\n{vertices}{faces}"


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
        return atomic_write_text(path, _off_text(mesh))
    return atomic_write_bytes(path, _trimesh_bytes(mesh, ext))
