"""The rasterizer's small-box and set-up shortcuts against the readable rasterizer, on
triangles built to hit their edge cases: corners in fixed point on pixel centres and edges
through them (top-left ties), sizes at the 8-pixel threshold of the small boxes (7.9, 8 -
1/256, 8, 8 + 1/256, 8.1 pixels), boxes of one centre, slivers, degenerate triangles,
shared edges, equal depths, both windings, with and without culling."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from meshlight.renderer.planes import HALF, ONE
from meshlight.renderer.raster import rasterize
from meshlight.renderer.readable_raster import rasterize_readable

from .test_raster import window_clip

# box extents in fixed point (1/256 pixel): the 8-pixel small-box threshold (2048) and its
# neighbours, 7.9 and 8.1 pixels, a centre's width and half of it, nothing, and big ones
_EXTENTS = (0, 1, 127, 128, 255, 256, 2022, 2047, 2048, 2049, 2074, 1024, 4096, 20000)


@st.composite
def tricky_frames(draw):
    """(xy (3 t, 2) pixels, faces (t, 3), z (3 t,), W, H): triangles of corners in fixed
    point, some on pixel centres, each spanning one of ``_EXTENTS`` along x and along y,
    some sharing an edge with the one before (a fan), each fan at one of three depths (exact
    ties: a constant depth plane is its value at every pixel)."""
    W, H = draw(st.integers(4, 40)), draw(st.integers(4, 40))
    corners, faces, depths = [], [], []
    for _ in range(draw(st.integers(1, 8))):
        grid = draw(st.sampled_from([1, HALF, ONE]))  # (ONE: corners on pixel centres)
        ax = draw(st.integers(-3 * ONE // grid, (W + 3) * ONE // grid)) * grid
        ay = draw(st.integers(-3 * ONE // grid, (H + 3) * ONE // grid)) * grid
        if grid == ONE:
            ax, ay = ax + HALF, ay + HALF
        ex, ey = draw(st.sampled_from(_EXTENTS)), draw(st.sampled_from(_EXTENTS))
        mid = (draw(st.integers(0, ex)), draw(st.integers(0, ey)))
        xs = draw(st.permutations([0, ex, mid[0]]))
        ys = draw(st.permutations([0, ey, mid[1]]))
        new = [(ax + x, ay + y) for x, y in zip(xs, ys, strict=True)]
        if faces and draw(st.booleans()):  # share the edge (a, c) of the last triangle
            a, _, c = faces[-1]
            faces.append([a, c, len(corners)])
            corners.append(new[0])
            depths.append(depths[-1])
        else:
            faces.append(list(range(len(corners), len(corners) + 3)))
            corners.extend(new)
            depths.extend([draw(st.sampled_from([0.25, 0.5, 0.75]))] * 3)
    xy = np.array(corners, dtype=np.float64) / ONE
    return xy, np.array(faces, dtype=np.int64), np.array(depths), W, H


@settings(max_examples=60, deadline=None)
@given(tricky_frames())
def test_tricky_triangles_give_the_readable_rasterizers_pixels(frame):
    xy, faces, z, W, H = frame
    clip = window_clip(xy, W, H, z=z)
    for cull in (True, False):
        for F in (faces, faces[:, ::-1]):  # both windings
            ref = rasterize_readable(clip, F, W, H, cull_backfaces=cull)
            assert np.array_equal(rasterize(clip, F, W, H, cull_backfaces=cull).face_id, ref)


def test_thin_cells_at_the_small_box_threshold_cover_every_pixel_once():
    """A grid of cells 7.9 to 8.1 pixels wide and half a pixel high, each cut into two
    triangles, its lines through pixel centres: boxes of at most 16 centres on both sides
    of the 8-pixel threshold (the small boxes' top-left bias, 2^12 dy - dx > 0, is exact
    only below it). Every pixel is drawn, by the readable rasterizer's face."""
    for width in (2022, 2047, 2048, 2049, 2074):
        W, H = 40, 12
        xs = np.arange(-width, W * ONE + 2 * width, width) + HALF
        ys = np.arange(0, (H + 1) * ONE, HALF) + HALF - ONE
        gx, gy = np.meshgrid(xs, ys)
        xy = np.stack([gx.ravel(), gy.ravel()], axis=1) / ONE
        i = np.arange(len(ys) - 1)[:, None] * len(xs) + np.arange(len(xs) - 1)
        i = i.ravel()
        p00, p10, p01, p11 = i, i + 1, i + len(xs), i + len(xs) + 1
        faces = np.concatenate([np.stack([p00, p11, p10], 1), np.stack([p00, p01, p11], 1)])
        clip = window_clip(xy, W, H)
        for cull in (True, False):
            frags = rasterize(clip, faces, W, H, cull_backfaces=cull)
            assert frags.mask.all()
            ref = rasterize_readable(clip, faces, W, H, cull_backfaces=cull)
            assert np.array_equal(frags.face_id, ref)


def test_a_depth_tie_at_a_shared_corner_goes_the_same_way_in_both_rasterizers():
    """At a corner two triangles share on a pixel centre their exact depths tie; GL does not
    ask for exact interpolation and both rasterizers evaluate the same depth plane
    (q0 + c q1 + r q2, the same operations in the same order), so the rounding gives the
    tie to the same face in both: here the second, whose plane rounds below the corner's
    depth (the readable one's exact weights E / A once gave it the first)."""
    W, H = 18, 4
    # a sliver and a triangle sharing the corner (2.5, 0.5), a pixel centre, of depth 0.25
    # in both; the second's other corners are at 0.25 and 0.5
    xy = np.array([[20.7734375, 0.0], [2.5, 0.50390625], [2.5, 0.5], [0.0, 0.73828125]])
    clip = window_clip(xy, W, H, z=np.array([0.25, 0.25, 0.25, 0.5]))
    F = np.array([[0, 1, 2], [3, 0, 2]])
    ref = rasterize_readable(clip, F, W, H, cull_backfaces=False)  # (the first is a back face)
    assert ref[0, 2] == 1
    assert np.array_equal(rasterize(clip, F, W, H, cull_backfaces=False).face_id, ref)


def test_slivers_pixels_lie_in_their_triangles_column_ranges():
    """``Fragments._column_ranges`` (where ``evaluate`` reads its column tables, whose
    gathers clip rather than fail) holds every covered pixel's column also for slivers: an
    edge through a row of pixel centres (along x, y or a diagonal, up to 40 000 pixels
    long) and the third corner a few 1/256 pixel off its far end (an ill-conditioned
    crossing at the apex), under perspective (1 / w of the corners)."""
    rng = np.random.default_rng(5)
    W, H, n = 64, 48, 80
    steps = np.array([(1, 0), (0, 1), (1, 1), (-1, 1), (2, 1), (-1, -3)])
    for _ in range(3):
        apex = np.floor(rng.uniform(0, 48, (n, 2))) + 0.5
        step = steps[rng.integers(0, len(steps), n)] * rng.choice([1, -1], (n, 1))
        far = apex + step * np.floor(10 ** rng.uniform(1, 4.6, n))[:, None]
        off = far + rng.choice([-3, -1, 1, 2], (n, 2)) / ONE
        xy = np.stack([apex, far, off], 1).reshape(-1, 2)
        z, w = rng.uniform(0.1, 0.9, 3 * n), rng.uniform(0.5, 3, 3 * n)
        frags = rasterize(window_clip(xy, W, H, z, w), np.arange(3 * n).reshape(n, 3), W, H, False)
        lo, hi = frags._column_ranges
        c = frags.pixels % W
        t = frags.pixel_tri
        assert len(t) > 100 and (lo[t] <= c).all() and (c <= hi[t]).all()
