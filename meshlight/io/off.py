"""OFF in and out (``meshlight.io`` calls these): the writer, and the check that a file
holds the faces its header announces (trimesh reads the face lines there are).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import MeshlightError
from ..mesh import Mesh

# an OFF header up to its vertex and face counts (comments and blank lines allowed)
_OFF_COUNTS = re.compile(rb"\A(?:\s|#[^\n]*)*C?OFF(?:\s|#[^\n]*)*?(\d+)\s+(\d+)")
_BLANK = np.frombuffer(b" \t", dtype=np.uint8)
_BREAK = np.frombuffer(b"\r\n", dtype=np.uint8)


def refuse_missing_faces(path: Path, data: bytes, triangles: int) -> None:
    """A MeshlightError when the OFF file ``data`` holds fewer faces than its header
    announces: fewer lines after its vertices, a last face line with fewer vertices than it
    says, or fewer ``triangles`` read than faces announced (every polygon gives at least
    one). trimesh reads the face lines there are, so a truncated file lost its last faces
    (or the last polygon's last corners) silently. Lines end at CR, LF or both; a line
    counts unless blank or a comment (a vertex line of NaN counts: the finite check names
    it later)."""
    counts = _OFF_COUNTS.match(data)
    if counts is None:
        return
    n_vertices, n_faces = int(counts[1]), int(counts[2])
    buf = np.frombuffer(data, dtype=np.uint8)
    breaks = np.flatnonzero(np.isin(buf, _BREAK))
    after = int(breaks[np.searchsorted(breaks, counts.end())]) + 1 if len(breaks) else len(buf)
    if len(breaks) and breaks[-1] < counts.end():
        after = len(buf)  # (the counts on the last line: no line after them)
    start = breaks[np.searchsorted(breaks, after) :] + 1
    start = np.concatenate([[after], start[start < len(buf)]])
    start = start[start < len(buf)]
    # each line's first byte that is not a blank (its break, for a blank line)
    filled = np.flatnonzero(~np.isin(buf, _BLANK))
    at = np.searchsorted(filled, start)
    first = np.where(at < len(filled), filled[np.minimum(at, len(filled) - 1)], len(buf))
    head = buf[np.minimum(first, len(buf) - 1)]
    lines = first[(first < len(buf)) & ~np.isin(head, _BREAK) & (head != ord("#"))]
    faces = len(lines) - n_vertices
    problem = None
    if faces < n_faces:
        problem = f"only {max(faces, 0)} line{'s' * (max(faces, 0) != 1)} of faces follow"
        problem += f" its {n_vertices} vertices"
    else:
        at_last = int(lines[n_vertices + n_faces - 1])
        end = np.searchsorted(breaks, at_last)
        last = data[at_last : int(breaks[end]) if end < len(breaks) else len(data)]
        words = last.split(b"#")[0].split()
        if words[0].isdigit() and len(words) < 1 + int(words[0]):
            problem = f"its last face lists {len(words) - 1} of its {int(words[0])} corners"
        elif triangles < n_faces:
            problem = f"only {triangles} could be read"
    if problem is not None:
        raise MeshlightError(
            f"{path}: the header announces {n_faces} face{'s' * (n_faces != 1)}, but "
            f"{problem} (a truncated or malformed file); check or re-export the file"
        )


def off_text(mesh: Mesh) -> str:
    """OFF with 17 significant digits (trimesh's writer fixed 17 decimals: a mesh 1e-20
    across was all zeros, one of 1e-5 kept 11 digits) and the mesh's own vertices (split
    per normal, as formats with normals need, a creased cube was read back as 24)."""
    V, F = mesh.vertices, mesh.faces
    vertices = ("%.17g %.17g %.17g\n" * len(V)) % tuple(V.ravel())
    faces = ("3 %d %d %d\n" * len(F)) % tuple(F.ravel())
    return f"OFF\n{len(V)} {len(F)} 0\n{vertices}{faces}"
