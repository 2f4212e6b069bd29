"""OBJ bytes as trimesh's reader reads them right (``meshlight.io`` hands it the result).

trimesh's OBJ reader looks for lines that start ``"v "`` and ``"f "`` and counts relative
indices back from the file's last vertex: ``plain_text`` takes out what it misreads
(byte-order mark, comments after data, tabs, indentation, continued lines), line for
line, ``checked_text`` makes relative indices absolute and refuses the faces it would read
as other vertices, naming their line, and ``vertices_apart`` tells whether welding
trimesh's pieces back by position keeps the file's own vertices. All work on the file's
bytes with array operations, not a loop over its lines.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MeshlightError
from .text import BOM, COMMENT

_OBJ_INDENT = re.compile(rb"(?m)^ +")
_BACKSLASH_BLANKS = re.compile(rb"\\ +(?=\r?\n)")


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


def plain_text(data: bytes) -> bytes:
    """The OBJ bytes ``data`` as trimesh's reader understands them, line for line (so
    line numbers stay): no leading byte-order mark, no comments (``#`` to the end of the
    line), tabs as spaces, no indentation and continued lines joined. trimesh's reader
    looks for lines that start ``"v "`` and ``"f "``: it read the byte-order mark and the
    first vertex as junk, failed on a comment after a vertex or face, and skipped a
    tab-separated or indented vertex or face line without a word (another mesh, or faces
    missing, silently)."""
    data = data.removeprefix(BOM)
    if b"\t" in data:
        data = data.replace(b"\t", b" ")
    if b"\\ " in data:  # (blanks after a continuation's backslash: still a continuation)
        data = _BACKSLASH_BLANKS.sub(rb"\\", data)
    continued = b"\\\n" in data or b"\\\r\n" in data
    # a comment ends on its own line, continued or not: taken out before lines are joined
    # (a whole-line comment trimesh skips otherwise: no pass over the file)
    if _inline_comment(data) or (continued and b"#" in data):
        data = COMMENT.sub(b"", data)
    if continued:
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


def checked_text(data: bytes, path: Path) -> bytes:
    """The OBJ bytes ``data`` (``plain_text``'s) as trimesh reads them right: relative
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
    ``v/vt/vn``, space-separated: ``plain_text``'s bytes), found with array operations over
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
        b = self.buf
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
        value, stop = _digits(b, minus + 1, self.end[corner])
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


def vertices_apart(data: bytes, positions: int) -> bool:
    """Whether the OBJ's own vertices (``v`` lines) that its faces use lie at ``positions``
    distinct positions, no two at one (``data``: ``checked_text``'s bytes, every index
    absolute). Counted by the ``v`` lines where every one is used (most files: a count of
    bytes), else by the faces' vertex indices."""
    lines = data.startswith(b"v ") + data.count(b"\nv ")
    return positions == lines or positions == _obj_vertices_used(data)


def _obj_vertices_used(data: bytes) -> int:
    """How many of the OBJ's own vertices (``v`` lines) its faces use (``data``:
    ``checked_text``'s bytes, every index absolute)."""
    corners = _ObjCorners.of(data)
    if corners is None:
        return 0
    value, _ = _digits(corners.buf, corners.begin, corners.end)  # (up to a '/' or the end)
    return int(np.count_nonzero(np.bincount(value)[1:]))


def _digits(buf: np.ndarray, start: np.ndarray, end: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The decimal numbers whose digits begin at ``start`` (k,) in the bytes ``buf`` and
    stop at the first other byte or at ``end`` (k,): (value (k,) int64, 0 where no digit
    follows; stop (k,) the byte after each number's last digit)."""
    n = len(buf)
    value = np.zeros(len(start), dtype=np.int64)
    stop = start.copy()
    for _ in range(19):  # (digits, at most an int64's: all numbers a digit at a time)
        digit = buf[np.minimum(stop, n - 1)].astype(np.int64) - ord("0")
        more = (stop < end) & (digit >= 0) & (digit <= 9)
        if not more.any():
            break
        value = np.where(more, value * 10 + digit, value)
        stop += more
    return value, stop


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
