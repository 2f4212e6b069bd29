"""The rasterizer: watertight coverage, the fill rule, GL_LESS, barycentrics, odd triangles."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest
from scipy import ndimage

from meshlight.camera import CameraMatrices, look_at, perspective
from meshlight.errors import MeshlightError
from meshlight.geometry.sphere import sphere
from meshlight.renderer.context import Renderer
from meshlight.renderer.interpolate import interpolate
from meshlight.renderer.raster import rasterize
from meshlight.renderer.readable_raster import rasterize_readable
from meshlight.renderer.tuning import Tuning


def window_clip(xy, W, H, z=0.5, w=1.0):
    """Clip coordinates (n, 4) of image points (n, 2) in pixels, window depth z, clip w."""
    xy = np.asarray(xy, dtype=np.float64)
    z = np.broadcast_to(np.asarray(z, dtype=np.float64), (len(xy),))
    w = np.broadcast_to(np.asarray(w, dtype=np.float64), (len(xy),))
    x_ndc = xy[:, 0] / W * 2.0 - 1.0
    y_ndc = 1.0 - xy[:, 1] / H * 2.0
    return np.stack([x_ndc * w, y_ndc * w, (2.0 * z - 1.0) * w, w], axis=1)


def camera(W, H, eye=(0.0, 0.0, 4.0), target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0), fovy=30.0):
    return CameraMatrices(
        view=look_at(eye, target, up),
        projection=perspective(fovy, W / H, 0.1, 100.0),
        width=W,
        height=H,
    )


def clip_of(cam, V):
    return cam.eye_to_clip(cam.to_eye(np.asarray(V, dtype=np.float64)))


@pytest.mark.parametrize("seed", [7, 8, 9])
def test_random_triangles_give_the_readable_rasterizers_pixels_bit_for_bit(seed):
    """Overlapping triangles of every size and depth, corners on pixel centres, tiny ones,
    boxes the image clamps: the fast rasterizer and the lecture's readable one
    (``readable_raster.py``) show the same face at every pixel."""
    rng = np.random.default_rng(seed)
    W, H = 40, 30
    n = 60
    xy = rng.uniform(-5, 45, size=(3 * n, 2))
    xy[: 3 * 20] = rng.uniform(0, 40, size=(60, 2)).round() + 0.5  # vertices on centres
    z = rng.uniform(0.1, 0.9, size=3 * n)
    F = np.arange(3 * n).reshape(n, 3)
    # small triangles too: shrink a third of them around their centroid
    small = F[40:]
    cen = xy[small].mean(axis=1, keepdims=True)
    xy[small] = cen + (xy[small] - cen) * 0.08
    clip = window_clip(xy, W, H, z=z)
    for cull in (True, False):
        frags = rasterize(clip, F, W, H, cull_backfaces=cull)
        ref = rasterize_readable(clip, F, W, H, cull_backfaces=cull)
        assert (ref >= 0).sum() > 600 and len(np.unique(ref)) > 15
        assert np.array_equal(frags.face_id, ref)


@pytest.mark.parametrize("level", [1, 3])
def test_spheres_give_the_readable_rasterizers_pixels_bit_for_bit(level):
    """Icospheres seen from off-axis at odd image sizes, back faces culled, or drawn behind
    the front ones (GL_LESS) with every face given twice (exact depth ties, which go to the
    first face in both): the same face at every pixel as the readable rasterizer."""
    mesh = sphere("icosahedron", level=level)
    twice = np.concatenate([mesh.faces, mesh.faces])
    for W, H, eye in ((61, 47, (0.3, 0.5, 4.0)), (50, 64, (1.5, -2.0, 2.5))):
        cam = camera(W, H, eye=eye)
        clip = clip_of(cam, mesh.vertices)
        for cull, faces in ((True, mesh.faces), (False, twice)):
            frags = rasterize(clip, faces, W, H, cull_backfaces=cull)
            ref = rasterize_readable(clip, faces, W, H, cull_backfaces=cull)
            assert (ref >= 0).sum() > 300 and ref.max() < len(mesh.faces)
            assert np.array_equal(frags.face_id, ref)


def test_the_readable_rasterizer_refuses_what_it_would_have_to_clip():
    clip = window_clip([(1, 1), (5, 1), (1, 5)], 8, 8)
    clip[0] = [0.0, 0.0, -2.0, 1.0]  # behind the near plane (z < -w)
    with pytest.raises(MeshlightError, match="does not clip"):
        rasterize_readable(clip, np.array([[0, 1, 2]]), 8, 8)


def test_small_and_clamped_boxes_cover_exactly_the_reference_pixels():
    """Triangles under 4 pixels across (every box centre tested, in float32) and big ones
    whose box the image edge clamps to a few pixels: coverage equals the reference's."""
    rng = np.random.default_rng(11)
    W, H = 12, 10
    n = 120
    centre = rng.uniform(-2.0, 14.0, size=(n, 1, 2))
    size = np.where(np.arange(n) < 100, rng.uniform(0.2, 3.9, n), rng.uniform(50, 400, n))
    xy = centre + rng.uniform(-0.5, 0.5, size=(n, 3, 2)) * size[:, None, None]
    xy[:30] = np.round(xy[:30] * 2.0) / 2.0  # corners and edges through pixel centres
    xy = xy.reshape(-1, 2)
    F = np.arange(3 * n).reshape(n, 3)
    clip = window_clip(xy, W, H)
    for f in F:
        one = np.array([f])
        frags = rasterize(clip, one, W, H, cull_backfaces=False)
        ref = rasterize_readable(clip, one, W, H, cull_backfaces=False)
        assert (frags.mask == (ref >= 0)).all()


@pytest.mark.parametrize("level", range(8))
def test_icosphere_coverage_is_watertight_at_every_level(level):
    mesh = sphere("icosahedron", level=level)
    for W, H, eye in ((160, 120, (0.3, 0.5, 4.0)), (37, 29, (1.0, -2.0, 3.0))):
        cam = camera(W, H, eye=eye)
        frags = rasterize(clip_of(cam, mesh.vertices), mesh.faces, W, H)
        mask = frags.mask
        assert mask.sum() > 0
        # no background pixel enclosed by the silhouette: filling holes changes nothing
        assert (ndimage.binary_fill_holes(mask) == mask).all()
        assert frags.front_facing[mask].all()
        if level >= 4:  # and the silhouette is the sphere's disc, to a pixel
            origin, d = cam.pixel_rays()
            b = d @ origin
            inside = b * b - (origin @ origin - 1.0) > 0
            assert not (ndimage.binary_erosion(inside, iterations=1) & ~mask).any()
            assert not (mask & ~ndimage.binary_dilation(inside, iterations=1)).any()


def test_sub_pixel_triangles_leave_no_holes():
    mesh = sphere("icosahedron", level=6)  # 82k faces on a 24-pixel disc
    cam = camera(64, 64, eye=(0.0, 0.0, 10.0))
    frags = rasterize(clip_of(cam, mesh.vertices), mesh.faces, 64, 64)
    mask = frags.mask
    assert 300 < mask.sum() < 700
    assert (ndimage.binary_fill_holes(mask) == mask).all()


def coverage_counts(xy, tris, W, H):
    """How many of the triangles (each rasterized alone) cover each pixel."""
    clip = window_clip(xy, W, H)
    count = np.zeros((H, W), dtype=int)
    for t in tris:
        count += rasterize(clip, np.array([t]), W, H, cull_backfaces=False).mask
    return count


def test_shared_diagonal_through_pixel_centres_is_drawn_once():
    W = H = 8
    xy = [(0, 0), (8, 0), (8, 8), (0, 8)]  # the diagonal (0,0)-(8,8) hits every centre c+0.5
    for tris in (([0, 2, 1], [0, 3, 2]), ([0, 1, 2], [0, 2, 3])):
        assert (coverage_counts(xy, tris, W, H) == 1).all()
    # the other diagonal too, and an opposite winding
    assert (coverage_counts(xy, ([1, 3, 0], [1, 2, 3]), W, H) == 1).all()


def test_fan_around_a_pixel_centre_covers_every_pixel_once():
    W = H = 9
    c = (4.5, 4.5)  # a pixel centre
    ring = [(0, 0), (4.5, 0), (9, 0), (9, 4.5), (9, 9), (4.5, 9), (0, 9), (0, 4.5)]
    xy = [c, *ring]
    tris = [[0, 1 + i, 1 + (i + 1) % 8] for i in range(8)]
    assert (coverage_counts(xy, tris, W, H) == 1).all()


def test_top_left_fill_rule_on_edges_through_centres():
    W = H = 6
    # a rectangle [0.5, 3.5] x [0.5, 2.5]: its edges run through pixel centres
    xy = [(0.5, 0.5), (3.5, 0.5), (3.5, 2.5), (0.5, 2.5)]
    mask = coverage_counts(xy, ([0, 2, 1], [0, 3, 2]), W, H)
    expected = np.zeros((H, W), dtype=int)
    expected[0:2, 0:3] = 1  # top row and left column in, bottom row and right column out
    assert (mask == expected).all()


def quad(x0, y0, x1, y1, base):
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)], [
        [base, base + 3, base + 2],
        [base, base + 2, base + 1],
    ]


def test_gl_less_nearer_wins_and_equal_depth_keeps_the_first():
    W = H = 10
    xy1, f1 = quad(0, 0, 7, 7, 0)
    xy2, f2 = quad(3, 3, 10, 10, 4)
    xy = xy1 + xy2
    F = np.array(f1 + f2)
    for z1, z2, winner in ((0.6, 0.4, "second"), (0.4, 0.6, "first"), (0.5, 0.5, "first")):
        clip = window_clip(xy, W, H, z=[z1] * 4 + [z2] * 4)
        frags = rasterize(clip, F, W, H, cull_backfaces=False)
        overlap = frags.face_id[3:7, 3:7]
        if winner == "first":
            assert np.isin(overlap, [0, 1]).all()
        else:
            assert np.isin(overlap, [2, 3]).all()
        assert np.isin(frags.face_id[0:3, 0:3], [0, 1]).all()
        assert np.isin(frags.face_id[7:, 7:], [2, 3]).all()
        expect_depth = z2 if winner == "second" else z1
        assert np.allclose(frags.depth[3:7, 3:7], expect_depth, atol=1e-6)


def test_perspective_and_screen_interpolation_on_a_slanted_quad():
    W = H = 64
    cam = camera(W, H, eye=(0.0, 0.0, 0.0), target=(0.0, 0.0, -1.0), fovy=60.0)
    # a floor-like quad receding from z = -1 to z = -5 (eye space = world here)
    V = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -5], [-1, 1, -5]], dtype=float)
    F = np.array([[0, 1, 2], [0, 2, 3]])
    frags = rasterize(clip_of(cam, V), F, W, H, cull_backfaces=False)
    assert frags.pixels.size > 500
    # exact eye z at each pixel: intersect the pixel's ray with the quad's plane
    origin, d = cam.pixel_rays()
    n = np.cross(V[1] - V[0], V[3] - V[0])
    t = (V[0] - origin) @ n / (d @ n)
    z_true = (origin[2] + t * d[..., 2]).ravel()[frags.pixels]
    z_persp = interpolate(frags, V[:, 2], F, "perspective")
    z_screen = interpolate(frags, V[:, 2], F, "screen")
    assert np.allclose(z_persp, z_true, rtol=2e-4)  # vertices snap to 1/256 pixel
    # 1 / z is what is linear in screen space
    inv_screen = interpolate(frags, 1.0 / V[:, 2], F, "screen")
    assert np.allclose(inv_screen, 1.0 / z_true, rtol=2e-4)
    # and screen-linear z is off, by up to a large fraction of the depth range, towards the far end
    assert (z_screen <= z_persp + 1e-6).all()
    assert (z_persp - z_screen).max() > 0.5
    # barycentrics sum to one in both modes
    assert np.allclose(frags.pixel_bary.sum(axis=0), 1.0, atol=1e-6)
    assert np.allclose(frags.pixel_bary_screen.sum(axis=0), 1.0, atol=1e-6)
    # the images hold the per-pixel records at their pixels, 0 elsewhere
    for image, per_pixel in (
        (frags.bary, frags.pixel_bary),
        (frags.bary_screen, frags.pixel_bary_screen),
    ):
        assert np.array_equal(image.reshape(-1, 3)[frags.pixels], per_pixel.T)
        assert not image[~frags.mask].any()


def test_interpolating_no_channels_or_too_few_attribute_faces():
    W = H = 16
    F = np.array([[0, 1, 2]])
    frags = rasterize(window_clip([[2, 2], [8, 14], [14, 2]], W, H), F, W, H)
    assert frags.pixels.size > 0
    assert interpolate(frags, np.zeros((3, 0)), F).shape == (frags.pixels.size, 0)
    with pytest.raises(MeshlightError, match="attribute_faces has 0 rows .* face 0"):
        interpolate(frags, np.zeros(0), np.zeros((0, 3), dtype=np.int64))
    nothing = rasterize(window_clip([[20, 2], [30, 2], [25, 14]], W, H), F, W, H)
    assert nothing.pixels.size == 0
    assert interpolate(nothing, np.ones((3, 2)), F).shape == (0, 2)


def ray_hits(cam, V, F):
    """Per pixel: (hit mask (H, W), barycentrics (H, W, 3), eye distance t) of the ray through
    the pixel centre with triangle F[0] (Moller-Trumbore), in front of the near plane."""
    origin, d = cam.pixel_rays()
    a, b, c = V[F[0]]
    e1, e2 = b - a, c - a
    p = np.cross(d, e2)
    det = p @ e1
    s = origin - a
    u = (p @ s) / det
    q = np.cross(s, e1)
    v = (d @ q) / det
    t = (q @ e2) / det
    z_eye = cam.to_eye(origin[None] + t[..., None] * d)[..., 2]
    hit = (u >= 0) & (v >= 0) & (u + v <= 1) & (-z_eye > 0.1)
    return hit, np.stack([1 - u - v, u, v], axis=-1)


def test_triangle_crossing_the_near_plane_is_cut_not_dropped():
    W = H = 48
    cam = camera(W, H, eye=(0.0, 0.0, 0.0), target=(0.0, 0.0, -1.0), fovy=60.0)
    # a floor one unit below the eye: one corner far ahead, two behind the eye
    V = np.array([[0.0, -1.0, -6.0], [-3.0, -1.0, 2.0], [3.0, -1.0, 3.0]])
    F = np.array([[0, 1, 2]])
    frags = rasterize(clip_of(cam, V), F, W, H, cull_backfaces=False)
    hit, bary = ray_hits(cam, V, F)
    inner = ndimage.binary_erosion(hit, iterations=1)
    assert inner.sum() > 100
    assert frags.mask[inner].all()
    assert not (frags.mask & ~ndimage.binary_dilation(hit, iterations=1)).any()
    both = frags.mask & inner
    # barycentrics refer to the ORIGINAL triangle's corners
    assert np.allclose(frags.bary[both], bary[both], atol=2e-3)
    assert (frags.depth[frags.mask] >= 0).all() and (frags.depth[frags.mask] <= 1).all()
    # the same triangle wound the other way: a clipped back face, corners still its own
    flipped = rasterize(clip_of(cam, V), np.array([[0, 2, 1]]), W, H, cull_backfaces=False)
    assert (flipped.mask == frags.mask).all() and not flipped.front_facing.any()
    assert np.allclose(flipped.bary[both], bary[both][:, [0, 2, 1]], atol=2e-3)
    assert rasterize(clip_of(cam, V), np.array([[0, 2, 1]]), W, H).pixels.size == 0


def test_triangle_behind_the_eye_draws_nothing():
    W = H = 32
    cam = camera(W, H, eye=(0.0, 0.0, 0.0), target=(0.0, 0.0, -1.0))
    V = np.array([[-1.0, -1.0, 2.0], [1.0, -1.0, 2.0], [0.0, 1.0, 2.0]])
    for F in ([[0, 1, 2]], [[0, 2, 1]]):
        frags = rasterize(clip_of(cam, V), np.array(F), W, H, cull_backfaces=False)
        assert frags.pixels.size == 0


def test_huge_triangle_covers_the_screen_exactly():
    W, H = 64, 48
    cam = camera(W, H, eye=(0.0, 0.0, 0.0), target=(0.0, 0.0, -1.0), fovy=60.0)
    V = np.array([[-1e7, -1e7, -3.0], [1e7, -1e7, -3.0], [0.0, 1e7, -3.0]])
    F = np.array([[0, 1, 2]])
    frags = rasterize(clip_of(cam, V), F, W, H)
    assert frags.mask.all()
    hit, bary = ray_hits(cam, V, F)
    assert np.allclose(frags.bary, bary, atol=1e-5)
    z = interpolate(frags, V[:, 2], F)
    assert np.allclose(z, -3.0)


def test_huge_triangles_far_beyond_the_guard_band_keep_exact_edges():
    # a vertical edge through the image, the other corners a billion pixels away
    W = H = 16
    for x_edge, left_cols in ((8.0, 8), (8.5, 8)):
        xy = [(x_edge, -1e9), (x_edge, 1e9), (-1e9, 0.0), (1e9, 0.0)]
        clip = window_clip(xy, W, H)
        left = rasterize(clip, np.array([[0, 1, 2]]), W, H, cull_backfaces=False).mask
        right = rasterize(clip, np.array([[0, 1, 3]]), W, H, cull_backfaces=False).mask
        # at 8.5 the edge runs through column 8's centres: it is the right triangle's left edge
        assert left[:, :left_cols].all() and not left[:, left_cols:].any()
        assert (left ^ right).all()


def test_degenerate_triangles_draw_nothing_and_make_no_nan():
    W = H = 16
    xy = [(1, 1), (8, 8), (15, 15), (4, 4), (4, 4), (4, 4), (2.5, 3.5), (2.5, 3.5), (9.5, 3.5)]
    clip = window_clip(xy, W, H)
    F = np.array([[0, 1, 2], [3, 4, 5], [6, 7, 8]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with np.errstate(all="raise"):
            frags = rasterize(clip, F, W, H, cull_backfaces=False)
    assert frags.pixels.size == 0
    assert np.isfinite(frags.bary).all() and np.isfinite(frags.depth).all()


@pytest.mark.parametrize(
    "at, value", [((1, 0), np.nan), ((1, 3), np.inf), ((2, 1), -np.inf), ((0, 3), np.nan)]
)
def test_nan_positions_are_an_error(at, value):
    clip = window_clip([(1, 1), (5, 1), (1, 5)], 8, 8)
    clip[at] = value  # (w = inf passes the guard band's tests: w itself is tested)
    with pytest.raises(MeshlightError, match="NaN"):
        rasterize(clip, np.array([[0, 1, 2]]), 8, 8)


def test_backface_culling_and_facing():
    W = H = 8
    xy = [(1, 1), (7, 1), (1, 7)]  # (0, 1, 2) runs clockwise in GL's window (y up)
    clip = window_clip(xy, W, H)
    assert rasterize(clip, np.array([[0, 1, 2]]), W, H).pixels.size == 0  # culled
    back = rasterize(clip, np.array([[0, 1, 2]]), W, H, cull_backfaces=False)
    front = rasterize(clip, np.array([[0, 2, 1]]), W, H)
    assert back.pixels.size > 0 and not back.front_facing[back.mask].any()
    assert (front.mask == back.mask).all() and front.front_facing[front.mask].all()
    # barycentrics stay attached to the right corners whatever the winding
    assert np.allclose(back.bary[back.mask][:, [0, 2, 1]], front.bary[front.mask], atol=1e-6)


@pytest.mark.parametrize("cells", [1, 7, 1 << 16])
def test_span_passes_of_any_size_give_the_reference_pixels(cells):
    """Bigger triangles of many heights (size classes merged into few passes), tall ones
    cut into bands of rows when a pass holds fewer box rows than one triangle has, boxes
    the image clamps on every side: coverage equals the reference's for any pass size."""
    renderer = Renderer(Tuning(span_cells=cells))
    rng = np.random.default_rng(5)
    W, H = 37, 29
    n = 90
    centre = rng.uniform(-6.0, 43.0, size=(n, 1, 2))
    size = rng.uniform(4.5, 60.0, n)
    xy = centre + rng.uniform(-0.5, 0.5, size=(n, 3, 2)) * size[:, None, None]
    xy[:30] = np.round(xy[:30] * 2.0) / 2.0  # corners and edges through pixel centres
    xy = xy.reshape(-1, 2)
    F = np.arange(3 * n).reshape(n, 3)
    clip = window_clip(xy, W, H)
    frags = rasterize(clip, F, W, H, cull_backfaces=False, renderer=renderer)
    assert np.array_equal(np.sort(frags.pixels), np.flatnonzero(frags.mask))  # each once
    for f in F[:: 3 if cells > 1 else 9]:
        one = np.array([f])
        frags = rasterize(clip, one, W, H, cull_backfaces=False, renderer=renderer)
        ref = rasterize_readable(clip, one, W, H, cull_backfaces=False)
        assert (frags.mask == (ref >= 0)).all()


def test_threads_change_nothing():
    mesh = sphere("icosahedron", level=7)  # enough triangles and pixels to use threads
    cam = camera(600, 600, eye=(0.2, 0.1, 4.0))
    clip = clip_of(cam, mesh.vertices)
    names = ("pixels", "pixel_face", "pixel_bary", "pixel_bary_screen", "pixel_depth")
    results = []
    for threads in (1, 2):
        # thresholds low enough to use threads here
        tuning = Tuning(
            threads, threaded_triangles=100_000, threaded_pixels=100_000, pixel_chunk=50_000
        )
        frags = rasterize(clip, mesh.faces, 600, 600, renderer=Renderer(tuning))
        results.append((frags, {name: getattr(frags, name) for name in names}))
    (one, a), (_, b) = results
    assert one.pixels.size > 100_000
    for name in names:
        assert np.array_equal(a[name], b[name]), name
    assert np.array_equal(np.sort(one.pixels), np.flatnonzero(one.mask))  # each pixel once


def test_corner_planes_in_threads_are_the_same_bits():
    # the shaders' per-corner planes of a big job run in parts in the renderer's threads
    from meshlight.renderer.planes import corner_planes

    rng = np.random.default_rng(5)
    T, n = 40_000, 9_000  # several blocks of corner_planes
    planes = rng.normal(size=(3, 3, T))
    rows = rng.integers(0, n, size=(3, T))
    rd = Renderer(Tuning(threads=2))
    R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    for table, rotation in (
        (rng.normal(size=(n, 3)).T, None),  # whole rows of an (n, c) array
        (rng.normal(size=(4, n)).astype(np.float32), None),  # float32 channels, widened
        (rng.normal(size=(n, 3)).T, R),
    ):
        one = corner_planes(planes, table, rows, np.empty, rotation)
        both = corner_planes(
            planes, table, rows, rd.empty, rotation, run=lambda w, i: rd.map(w, i, big=True)
        )
        assert np.array_equal(one, both)


@pytest.mark.parametrize("cells", [7, 1 << 16])
def test_span_bounds_are_stretches_in_which_the_triangles_rise(cells):
    # Fragments.span_bounds: the span passes, cut where merged size classes meet, each in
    # order of triangle (key_runs searches them and finds stretches only among the small
    # boxes' pixels before them), for one range of triangles or several, passes of any
    # size; None once a depth test dropped candidates
    W = H = 96
    mesh = sphere("icosahedron", level=3)
    for eye, triangles in (((0.0, 0.0, 6.0), 1 << 16), ((0.3, 0.2, 2.2), 100)):
        renderer = Renderer(Tuning(span_cells=cells, triangle_range=triangles))
        clip = clip_of(camera(W, H, eye=eye), mesh.vertices)
        frags = rasterize(clip, mesh.faces, W, H, renderer=renderer)
        b, tri = frags.span_bounds, frags.pixel_tri
        assert b[-1] == len(tri) and (np.diff(b) >= 0).all()
        falls = np.flatnonzero(tri[b[0] + 1 :] < tri[b[0] : -1]) + b[0] + 1
        assert len(falls) and np.isin(falls, b).all()  # every fall is at a bound
        tri_key = np.repeat(np.arange(5, dtype=np.uint16), -(-len(frags.tri_face) // 5))
        tri_key = tri_key[: len(frags.tri_face)]
        counts, keys = frags.key_runs(tri_key)
        assert np.array_equal(np.repeat(keys, counts), tri_key[tri])
    both = rasterize(clip, mesh.faces, W, H, cull_backfaces=False)  # back faces lose
    assert both.span_bounds is None


@pytest.mark.parametrize("level", [1, 3])
def test_key_runs_are_the_runs_of_each_pixels_key_in_any_pixel_order(level):
    # Fragments.key_runs: binary searches in the stretches where pixel_tri rises (the
    # rasterizer's order), a gather of every pixel's key in another order; both the runs
    # of tri_key[pixel_tri] exactly
    W = H = 48
    cam = camera(W, H)
    mesh = sphere("icosahedron", level=level)
    frags = rasterize(clip_of(cam, mesh.vertices), mesh.faces, W, H)
    T = len(frags.tri_face)
    rng = np.random.default_rng(level)
    shuffled = frags.reordered(rng.permutation(len(frags.pixels)))
    # every pixel before the span passes (no pass: a frame of small triangles only)
    headed = dataclasses.replace(frags, span_bounds=np.array([len(frags.pixels)]))
    for tri_key in (
        np.repeat(np.arange(4, dtype=np.uint16), -(-T // 4))[:T],  # objects' runs
        rng.integers(0, 3, size=T).astype(np.uint16),  # alternating (back faces)
        np.zeros(T, dtype=np.uint16),
    ):
        for f in (frags, shuffled, headed):
            key = tri_key[f.pixel_tri]
            counts, keys = f.key_runs(tri_key)
            assert counts.min() > 0 and counts.sum() == len(key)
            assert np.array_equal(np.repeat(keys, counts), key)
    empty = rasterize(window_clip([[60, 2], [70, 2], [65, 14]], W, H), np.array([[0, 1, 2]]), W, H)
    counts, keys = empty.key_runs(np.zeros(0, np.uint16))
    assert counts.shape == keys.shape == (0,)


@pytest.mark.parametrize("width", [1, 96, 256, 512, 1000, 1 << 16])
def test_pixel_rows_columns_are_the_exact_row_and_column(width):
    # planes.pixel_rows_columns: by floats, or a shift and a mask for a power of two, each
    # the integer divmod's row and column exactly, as float64
    from meshlight.renderer.planes import pixel_rows_columns

    rng = np.random.default_rng(width)
    p = np.concatenate([[0, width - 1, width, 2 * width - 1], rng.integers(0, width * 4096, 999)])
    r, c = pixel_rows_columns(p, width, np.empty)
    row, col = np.divmod(p, width)
    assert r.dtype == c.dtype == np.float64
    assert np.array_equal(r, row) and np.array_equal(c, col)
    assert not np.signbit(r).any() and not np.signbit(c).any()


@pytest.mark.parametrize("case", ["level0", "level2", "back faces", "near plane", "small boxes"])
def test_evaluate_from_column_tables_gives_the_bits_of_plane_at(case):
    # Fragments.evaluate reads q0 + c q1 of frames of few big triangles from per-triangle
    # tables over the columns its pixels lie in (_column_ranges, from the corners; every
    # column for triangles out of clipping), pixel by pixel or run by run (_span_runs: the
    # small boxes' pixels one by one, then the spans; chunks moved to the runs' starts):
    # each pixel's value is plane_at's, bit for bit
    from meshlight.renderer.planes import pixel_rows_columns, plane_at

    W, H = (256, 192) if case == "level2" else (96, 80)
    cull = case != "back faces"
    if case == "near plane":
        cam = camera(W, H, eye=(0.0, 0.0, 0.0), target=(0.0, 0.0, -1.0), fovy=60.0)
        V = np.array([[0.0, -1.0, -6.0], [-3.0, -1.0, 2.0], [3.0, -1.0, 3.0], [0, 2.0, -5.0]])
        clip, F = clip_of(cam, V), np.array([[0, 1, 2], [0, 2, 3]])
    elif case == "small boxes":  # a big icosahedron and a tiny sphere of small boxes
        big, tiny = sphere("icosahedron", level=0), sphere("icosahedron", level=1)
        V = np.concatenate([big.vertices * 1.2, tiny.vertices * 0.08 + [1.5, 0.9, 0.0]])
        F = np.concatenate([big.faces, tiny.faces + len(big.vertices)])
        clip = clip_of(camera(W, H, fovy=50.0), V)
    else:
        mesh = sphere("icosahedron", level=2 if case == "level2" else 0)
        clip, F = clip_of(camera(W, H, fovy=40.0), mesh.vertices), mesh.faces
    for chunk, trim in ((1 << 16, 1 << 21), (700, 1 << 21), (1 << 16, 1)):
        rd = Renderer(Tuning(pixel_chunk=chunk, trim_samples=trim), poison=True)
        frags = rasterize(clip, F, W, H, cull_backfaces=cull, renderer=rd)
        assert frags._columns is not None and len(frags.pixels) > 1024
        assert (frags.clip_rows.size > 0) == (case == "near plane")
        # run by run where the runs are few (not at level 2's 256 x 192, nor once a depth
        # test resolved back faces), in frames that trim the heap or not
        runs = frags._span_runs
        assert (runs is not None) == (case not in ("level2", "back faces"))
        if case == "small boxes":
            assert frags.span_bounds[0] > 0
            # bounds that do not match the counts (a replaced record): pixel by pixel
            other = dataclasses.replace(frags, span_bounds=np.array([len(frags.pixels)]))
            assert other._span_runs is None
            got = other.evaluate(frags.tri_persp, frags.persp_denominator, np.float32)
            assert np.array_equal(
                got, frags.evaluate(frags.tri_persp, frags.persp_denominator, np.float32)
            )
        r, c = pixel_rows_columns(frags.pixels, W, np.empty)
        lo, hi = frags._column_ranges
        t = frags.pixel_tri
        assert (lo[t] <= c).all() and (c <= hi[t]).all()
        P = len(t)

        def at_pixels(q, t=t, c=c, r=r, P=P):
            return plane_at(q, t, c, r, np.empty(P), np.empty(P))

        inv = 1.0 / at_pixels(frags.persp_denominator)
        want = np.array([(at_pixels(q) * inv).astype(np.float32) for q in frags.tri_persp])
        got = frags.evaluate(frags.tri_persp, frags.persp_denominator, np.float32)
        assert np.array_equal(got.view(np.uint32), want.view(np.uint32))
        screen = frags.evaluate(frags.tri_screen)
        want = np.array([at_pixels(q) for q in frags.tri_screen])
        assert np.array_equal(screen.view(np.uint64), want.view(np.uint64))
        if runs is not None:  # run by run without a denominator too (taken for long runs)
            columns = frags._run_columns
            assert columns is frags._columns  # the tables made once for both (were twice)
            screen = frags._evaluate_by_spans(frags.tri_screen, None, np.float64, False, columns)
            assert np.array_equal(screen.view(np.uint64), want.view(np.uint64))


def test_spans_are_disjoint_exactly_when_no_pixel_is_covered_twice():
    # raster._disjoint (a big image's one-candidate test, by one sort of the spans) against
    # a count of every pixel, for spans in any order: apart, meeting end to start, moved
    # onto a neighbour by one pixel, one pixel long, as long as the widest image's rows
    from meshlight.renderer.raster import _disjoint

    rng = np.random.default_rng(7)
    width = 1 << 16  # (the widest image: counts up to 2^16)
    outcomes = set()
    for trial in range(200):
        s = int(rng.integers(1, 40))
        counts = rng.integers(1, 30, s).astype(np.int32)
        if trial % 10 == 0:
            counts[0] = width
        start = np.concatenate([[0], np.cumsum(counts[:-1])]).astype(np.int64)
        start += rng.integers(0, 3, s).cumsum() * 7
        start[rng.random(s) < 0.05] -= 1
        start = np.maximum(start, 0)
        order = rng.permutation(s)
        start, counts = start[order], counts[order]
        pixels = rng.integers(0, int(start.max()) + 2, int(rng.integers(0, 3)))
        spans = [np.arange(a, a + c) for a, c in zip(start, counts, strict=True)]
        covered = np.concatenate([pixels, *spans])
        expect = len(np.unique(covered)) == len(covered)
        assert _disjoint(pixels, start, counts) == expect
        outcomes.add(expect)
    assert outcomes == {True, False}
