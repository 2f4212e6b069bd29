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
_NUMBER_START = np.frombuffer(b"0123456789+-.", dtype=np.uint8)


def refuse_missing_faces(path: Path, data: bytes, triangles: int) -> None:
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


def off_text(mesh: Mesh) -> str:
    """OFF with 17 significant digits (trimesh's writer fixed 17 decimals: a mesh 1e-20
    across was all zeros, one of 1e-5 kept 11 digits) and the mesh's own vertices (split
    per normal, as formats with normals need, a creased cube was read back as 24)."""
    V, F = mesh.vertices, mesh.faces
    vertices = ("%.17g %.17g %.17g\n" * len(V)) % tuple(V.ravel())
    faces = ("3 %d %d %d\n" * len(F)) % tuple(F.ravel())
    return f"OFF\n{len(V)} {len(F)} 0\n{vertices}{faces}"
