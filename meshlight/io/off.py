"""OFF in and out (``meshlight.io`` calls these): the writer, and the check that a file
holds the faces its header announces (trimesh reads the face lines there are).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import MeshlightError
from ..mesh import Mesh
from .text import BOM, COMMENT

# an OFF header up to its vertex and face counts (``plain_text``'s: no comments), its
# keyword's prefixes (C, N, ST, 4...) as trimesh takes them: anything before "OFF"
_OFF_COUNTS = re.compile(rb"\A\s*[A-Za-z0-9]*OFF\s+(\d+)\s+(\d+)")
# UTF-8 blanks and line breaks (no-break space, next line, line and paragraph separator) as
# ASCII ones of the same length, so the checks below see what trimesh's str methods see
_UNICODE_SPACES = (
    (b"\xc2\xa0", b"  "),
    (b"\xc2\x85", b" \n"),
    (b"\xe2\x80\xa8", b"  \n"),
    (b"\xe2\x80\xa9", b"  \n"),
)
# what str.splitlines breaks lines at, and the other blanks str.strip takes off (ASCII:
# trimesh reads the file as text, splits it into lines and drops the blank ones)
_CLASS = np.zeros(256, dtype=np.uint8)  # 0 text, 1 blank, 2 line break
_CLASS[list(b" \t\x1f")] = 1
_CLASS[list(b"\n\r\v\f\x1c\x1d\x1e")] = 2
_DEEP = 256  # blanks skipped a line at a time, all lines at once; deeper ones one by one
_LEADING_BLANKS = re.compile(rb"[ \t\x1f]*")


def plain_text(data: bytes) -> bytes:
    """The OFF bytes ``data`` as trimesh's reader reads them right: no byte-order mark,
    Unicode blanks and line breaks as ASCII ones, no comments (``#`` to the end of its
    line). trimesh's comment stripping repeats the
    text before a file's first ``#`` (a comment after the counts or between faces shifted
    every face after it, silently, or failed)."""
    data = data.removeprefix(BOM)
    for text, ascii_text in _UNICODE_SPACES:  # (as trimesh's text reading sees them)
        if text in data:
            data = data.replace(text, ascii_text)
    return COMMENT.sub(b"", data) if b"#" in data else data


def refuse_missing_faces(path: Path, data: bytes) -> None:
    """A MeshlightError when the OFF file ``data`` (``plain_text``'s) holds fewer faces
    than its header announces: fewer lines after its vertices, or a last face line with
    fewer vertices than it says. trimesh reads the face lines there are, so a truncated
    file lost its last faces (or the last polygon's last corners) silently. Lines are
    counted as trimesh counts them: broken where ``str.splitlines`` breaks them, blank
    ones dropped (a vertex line of NaN counts: the finite check names it later)."""
    counts = _OFF_COUNTS.match(data)
    if counts is None:
        return
    n_vertices, n_faces = int(counts[1]), int(counts[2])
    kind = _CLASS[np.frombuffer(data, dtype=np.uint8)]
    breaks = np.flatnonzero(kind == 2)
    after = np.searchsorted(breaks, counts.end())  # (the first break after the counts)
    start = breaks[after:] + 1
    start = start[start < len(kind)]
    first = _first_text(kind, start, data)  # (a blank line: its break, or the end)
    head = kind[np.minimum(first, len(kind) - 1)]
    lines = first[(first < len(kind)) & (head == 0)]
    faces = len(lines) - n_vertices
    problem = None
    if faces < n_faces:
        problem = f"only {max(faces, 0)} line{'s' * (max(faces, 0) != 1)} of faces follow"
        problem += f" its {n_vertices} vertices"
    else:
        at = int(lines[n_vertices + n_faces - 1])
        end = np.searchsorted(breaks, at)
        words = data[at : int(breaks[end]) if end < len(breaks) else len(data)].split()
        if words and words[0].isdigit() and len(words) < 1 + int(words[0]):
            problem = f"its last face lists {len(words) - 1} of its {int(words[0])} corners"
    if problem is not None:
        raise MeshlightError(
            f"{path}: the header announces {n_faces} face{'s' * (n_faces != 1)}, but "
            f"{problem} (a truncated or malformed file); check or re-export the file"
        )


def _first_text(kind: np.ndarray, start: np.ndarray, data: bytes) -> np.ndarray:
    """(L,) each line's first byte past its leading blanks (``start`` (L,) the lines'
    first bytes, ``kind`` (N,) every byte's class): a step at a time for the lines still on
    a blank (a file's indentation is shallow: no index of every byte), the few past
    ``_DEEP`` blanks one by one."""
    first = start.copy()
    on = np.flatnonzero(kind[np.minimum(first, len(kind) - 1)] == 1)
    for _ in range(_DEEP):
        if not len(on):
            return first
        first[on] += 1
        on = on[first[on] < len(kind)]
        on = on[kind[first[on]] == 1]
    for i in on.tolist():  # (lines indented past _DEEP blanks: rare)
        first[i] = _LEADING_BLANKS.match(data, int(first[i])).end()
    return first


def off_text(mesh: Mesh) -> str:
    """OFF with 17 significant digits (trimesh's writer fixed 17 decimals: a mesh 1e-20
    across was all zeros, one of 1e-5 kept 11 digits) and the mesh's own vertices (split
    per normal, as formats with normals need, a creased cube was read back as 24)."""
    V, F = mesh.vertices, mesh.faces
    vertices = ("%.17g %.17g %.17g\n" * len(V)) % tuple(V.ravel())
    faces = ("3 %d %d %d\n" * len(F)) % tuple(F.ravel())
    return f"OFF\n{len(V)} {len(F)} 0\n{vertices}{faces}"
