"""The rasterizer as the lecture draws it, in thirty readable lines: the reference for the fast one.

``rasterize_readable`` takes triangles one at a time (a Python loop, slow by design) and
tests every pixel centre of each triangle's bounding box against its three edges, then
keeps the nearest fragment in a depth buffer. It follows exactly the same rules as the fast
rasterizer (``raster.py``), so the two give the same face at every pixel, bit for bit (the
tests hold this on random triangles and on spheres):

- window x, y snapped to fixed point, 1/256 pixel (``planes.SUBPIXEL_BITS``), so the edge
  functions are exact integers;
- a centre exactly on an edge belongs to the triangle only for a top or left edge (the
  top-left fill rule), so triangles sharing an edge cover each centre once;
- window depth interpolated as a plane in the pixel coordinates, q0 + c q1 + r q2 at column
  c and row r, its coefficients per triangle from the exact edge functions, in the fast
  rasterizer's order of operations (``planes.screen_planes``, ``planes.depth_plane``,
  ``planes.plane_at``): GL does not ask for exact interpolation, and where two triangles
  tie in depth at a pixel centre (a shared corner) the rounding decides which one wins;
- GL_LESS on the window depth quantised to 30 bits, ties to the first face drawn;
  fragments beyond the far plane (depth > 1) are dropped.

What it leaves out, because the fast rasterizer's answer to it is not the lecture's subject:
clipping (every corner must lie in front of the near plane and within the guard band,
``clip.py``), speed (the fast one never loops over triangles or pixels in Python), and
anything beyond which face each pixel shows (barycentrics, ``Fragments``).
"""

from __future__ import annotations

import numpy as np

from ..errors import MeshlightError
from .clip import guard_band
from .planes import DEPTH_BITS, HALF, ONE


def rasterize_readable(
    clip: np.ndarray, faces: np.ndarray, width: int, height: int, cull_backfaces: bool = True
) -> np.ndarray:
    """The face seen at each pixel centre: (height, width) int64, -1 where none is.

    clip (n, 4) float64 clip coordinates of the vertices, faces (m, 3) int64 (front faces
    counter-clockwise in GL's window, as glFrontFace(GL_CCW)); back faces are skipped when
    ``cull_backfaces``. Same arguments and the same pixels as ``raster.rasterize``.
    """
    clip = np.asarray(clip, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    x, y, z, w = clip.T
    g = guard_band(width, height)
    if not ((z >= -w) & (w > 0) & (np.abs(x) <= g * w) & (np.abs(y) <= g * w)).all():
        raise MeshlightError(
            "rasterize_readable does not clip: every vertex must lie in front of the near "
            "plane and within the guard band; use raster.rasterize"
        )
    # The viewport: clip -> normalised device coordinates (one division per vertex, then
    # products, as the fast rasterizer does: x * (1 / w) and x / w may round differently)
    # -> window coordinates. x, y in fixed point (pixels times 256, rounded to integers),
    # y downwards (image row 0 at the top); depth z in [0, 1].
    inv_w = 1.0 / w
    X = np.rint((x * inv_w + 1.0) * (0.5 * width * ONE))
    Y = np.rint((1.0 - y * inv_w) * (0.5 * height * ONE))
    Z = (z * inv_w + 1.0) * 0.5

    face_id = np.full((height, width), -1, dtype=np.int64)
    nearest = np.full((height, width), np.inf)  # the depth buffer, as 30-bit integer keys
    for f, (i, j, k) in enumerate(faces):
        # twice the signed area in fixed point: > 0 counter-clockwise in GL's window (y up)
        A = (Y[j] - Y[i]) * (X[k] - X[i]) - (X[j] - X[i]) * (Y[k] - Y[i])
        if A == 0 or (cull_backfaces and A < 0):
            continue  # degenerate, or a culled back face
        if A < 0:
            j, k, A = k, j, -A  # a back face that is drawn: walk it counter-clockwise
        # the pixel centres (c + 1/2, r + 1/2) in the triangle's bounding box
        c0 = max(0, int(np.ceil((min(X[i], X[j], X[k]) - HALF) / ONE)))
        c1 = min(width - 1, int(np.floor((max(X[i], X[j], X[k]) - HALF) / ONE)))
        r0 = max(0, int(np.ceil((min(Y[i], Y[j], Y[k]) - HALF) / ONE)))
        r1 = min(height - 1, int(np.floor((max(Y[i], Y[j], Y[k]) - HALF) / ONE)))
        if c0 > c1 or r0 > r1:
            continue  # no pixel centre in the box
        rows, cols = np.mgrid[r0 : r1 + 1, c0 : c1 + 1]
        px, py = cols * ONE + HALF, rows * ONE + HALF
        # the edge opposite each corner: E >= 0 on the triangle's side (exact integers)
        inside = np.ones(rows.shape, dtype=bool)
        inv_a = 1.0 / A
        weight = []  # each corner's screen-linear barycentric E / A as a plane (q0, q1, q2)
        for a, b in ((j, k), (k, i), (i, j)):
            dx, dy = X[b] - X[a], Y[b] - Y[a]
            E = dy * (px - X[a]) - dx * (py - Y[a])
            top_left = dy > 0 or (dy == 0 and dx < 0)  # "top" = towards image row 0
            inside &= (E >= 0) if top_left else (E > 0)
            q0 = ((HALF - X[a]) * dy - (HALF - Y[a]) * dx) * inv_a
            weight.append((q0, dy * (inv_a * ONE), dx * (inv_a * -ONE)))
        # depth, linear in window space (as GL): the plane z_i + b_j (z_j - z_i) + b_k (z_k -
        # z_i) at the centres, q0 + c q1 + r q2, then quantised to DEPTH_BITS bits
        dz1, dz2 = Z[j] - Z[i], Z[k] - Z[i]
        q = [wj * dz1 + wk * dz2 for wj, wk in zip(weight[1], weight[2], strict=True)]
        depth = (q[0] + Z[i]) + cols * q[1] + rows * q[2]
        key = np.floor(np.maximum(depth, 0.0) * 2.0**DEPTH_BITS)
        box = (slice(r0, r1 + 1), slice(c0, c1 + 1))
        wins = inside & (depth <= 1.0) & (key < nearest[box])  # GL_LESS: ties keep the first
        nearest[box][wins] = key[wins]
        face_id[box][wins] = f
    return face_id
