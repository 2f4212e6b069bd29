"""Curved PN triangles (Vlachos, Peters, Boyd, Mitchell 2001), along the edges.

A PN triangle replaces a flat triangle by a cubic Bezier patch built from its three corner
positions and normals only, and carries a quadratic normal field. The patch's boundary curve
over an edge depends on that edge's two end points and normals alone, so neighbouring patches
meet without gaps; splitting an edge at the point of that curve keeps a mesh conforming.
Silhouette refinement needs exactly that: the point and normal at an edge's parameter t.

Edge (P1, N1) -> (P2, N2), w_ij = (P_j - P_i) . N_i:
    b210 = (2 P1 + P2 - w12 N1) / 3,   b120 = (2 P2 + P1 - w21 N2) / 3,
    P(t) = (1-t)^3 P1 + 3 (1-t)^2 t b210 + 3 (1-t) t^2 b120 + t^3 P2;
    v12 = 2 (P2 - P1) . (N1 + N2) / |P2 - P1|^2,   n110 = unit(N1 + N2 - v12 (P2 - P1)),
    N(t) = unit((1-t)^2 N1 + 2 (1-t) t n110 + t^2 N2).
"""

from __future__ import annotations

import numpy as np


def _unit(v: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):  # (NaN rows stay NaN: the caller refuses them)
        return v / np.linalg.norm(v, axis=1, keepdims=True)


def pn_edge_point(
    p1: np.ndarray, n1: np.ndarray, p2: np.ndarray, n2: np.ndarray, t: float = 0.5
) -> tuple[np.ndarray, np.ndarray]:
    """The point and unit normal at parameter t of the PN edge curves from p1 to p2.

    p1, p2: (k, 3) float64 end points (distinct); n1, n2: (k, 3) float64 unit normals there;
    t in [0, 1]. Returns (points (k, 3), normals (k, 3) unit; NaN for an edge of zero
    length).
    """
    d = p2 - p1
    w12 = np.einsum("ij,ij->i", d, n1)[:, None]
    w21 = -np.einsum("ij,ij->i", d, n2)[:, None]
    b210 = (2.0 * p1 + p2 - w12 * n1) / 3.0
    b120 = (2.0 * p2 + p1 - w21 * n2) / 3.0
    s = 1.0 - t
    points = s**3 * p1 + 3.0 * s * s * t * b210 + 3.0 * s * t * t * b120 + t**3 * p2
    nsum = n1 + n2
    with np.errstate(divide="ignore", invalid="ignore"):  # (an edge of zero length: NaN)
        v12 = 2.0 * np.einsum("ij,ij->i", d, nsum) / np.einsum("ij,ij->i", d, d)
    n110 = nsum - v12[:, None] * d
    length = np.linalg.norm(n110, axis=1, keepdims=True)
    # n110 is undefined where N1 + N2 is parallel to the chord (folded input): left zero there
    n110 = np.where(length > 1e-12, n110 / np.maximum(length, 1e-300), 0.0)
    normals = _unit(s * s * n1 + 2.0 * s * t * n110 + t * t * n2)
    return points, normals
