"""The shadow maps' lookup-only depth render is exact: ``raster.rasterize_at`` gives the pixels
it is asked for exactly what ``raster.rasterize`` gives them, and ``shadowmap.DepthMap``
stores bit for bit the depths of one full depth render of the map (the way maps were made
before they were rendered only where looked up), under directional, spot and point lights."""

from __future__ import annotations

import numpy as np
import pytest

from meshlight.renderer import shadowmap
from meshlight.renderer.context import Renderer
from meshlight.renderer.lights import eye_space_lights
from meshlight.renderer.pixelsets import PixelSet
from meshlight.renderer.raster import rasterize, rasterize_at
from meshlight.renderer.shadowmap import (
    CUBE_AXES,
    DEPTH_LEVELS,
    DepthMap,
    ShadowMap,
    bounds,
    cube_faces,
    shadow_maps,
    visibility,
)
from meshlight.renderer.tuning import Tuning
from meshlight.scene import Scene
from meshlight.scene.tables import DEPTH_UNIT

from .test_shadowmap import MESH, POINT, SPOT, WIDE_SPOT

DIRECTIONAL = {"position": [0.3, 1.0, 0.2, 0.0]}
AMID = {"position": [1.2, 0.3, 0.3, 1.0]}  # a point light with occluders on most cube faces


def _per_pixel(frags) -> dict:
    """pixel -> (face, window depth, perspective barycentrics), float64 bits."""
    depth = frags.evaluate(frags.tri_depth)
    bary = frags.evaluate(frags.tri_persp, frags.persp_denominator)
    return {
        int(p): (int(f), float(d), tuple(b))
        for p, f, d, b in zip(frags.pixels, frags.pixel_face, depth, bary.T, strict=True)
    }


def _random_clip(rng, n: int) -> np.ndarray:
    """Vertices in clip space, some behind the eye, past the far plane or off the sides."""
    w = rng.uniform(0.5, 2.0, n)
    xyz = rng.uniform(-1.3, 1.3, (n, 3)) * w[:, None]
    clip = np.column_stack([xyz, w])
    clip[rng.random(n) < 0.05, 3] *= -1.0
    return clip


@pytest.mark.parametrize("cull", [True, False])
def test_rasterize_at_gives_the_full_renders_pixels(cull):
    rng = np.random.default_rng(7)
    W, H = 53, 41
    for trial in range(6):
        clip = _random_clip(rng, 90)
        faces = rng.integers(0, 90, (150, 3))
        if trial == 0:  # big triangles too: spans as well as small boxes
            clip[:3] = [[-2.0, -2.0, 0.2, 1.0], [2.0, -1.0, 0.1, 1.0], [0.0, 2.5, 0.3, 1.0]]
            faces[0] = [0, 1, 2]
        full = _per_pixel(rasterize(clip, faces, W, H, cull_backfaces=cull))
        for k in (1, 40, 600, W * H):
            want = rng.integers(0, W * H, k)
            at = rasterize_at(clip, faces, W, H, want, cull, renderer=Renderer(poison=True))
            got = _per_pixel(at)
            assert got == {p: full[p] for p in set(want.tolist()) if p in full}


def _full_depth(dm: DepthMap) -> np.ndarray:
    """The map from one full depth render of every texel (``rasterize``)."""
    n = dm.size
    frags = rasterize(dm.clip, dm.faces, n, n, cull_backfaces=False)
    q = np.array(frags.tri_depth)
    slope = np.maximum(np.abs(q[1]), np.abs(q[2]))
    q[0] += dm.slope_bias * slope + dm.bias * DEPTH_UNIT
    r, c = np.divmod(frags.pixels, n)
    t = frags.pixel_tri
    z = np.take(q[0], t) + c * np.take(q[1], t) + r * np.take(q[2], t)
    z = np.rint(np.clip(z, 0.0, 1.0) * DEPTH_LEVELS) / DEPTH_LEVELS
    out = np.ones(n * n)
    out[frags.pixels] = z
    return out.reshape(n, n)


# threads for everything (the scans started in a helper, the lookups in chunks and bands
# of rows), or none
THREADED = Tuning(threads=3, threaded_map_texels=1, threaded_lookups=1, pixel_chunk=97)


@pytest.mark.parametrize("light", [DIRECTIONAL, SPOT, WIDE_SPOT, POINT, AMID])
@pytest.mark.parametrize(
    ("spec", "tuning"),
    [
        ({"size": 96}, Tuning(threads=1)),
        ({"size": 128, "bias": 3.0, "slope_bias": 1.5}, Tuning(threads=1)),
        ({"size": 96}, THREADED),
    ],
)
def test_maps_rendered_where_looked_up_are_the_full_maps(light, spec, tuning):
    sc = Scene.from_dict({"lights": [light], "shadow_map": spec})
    lights = eye_space_lights(sc.lights, np.eye(4))
    # (a poisoning renderer: the lookups' pooled arrays are written before they are read)
    poisoned = Renderer(tuning, poison=True)
    (sm,) = shadow_maps(MESH.vertices, MESH.faces, lights, sc.shadow_map, poisoned)
    rng = np.random.default_rng(3)
    for dm in sm.maps:
        full = _full_depth(dm)
        assert np.array_equal(dm.dense, full)
        texels = rng.integers(0, dm.size**2, 300)
        assert np.array_equal(dm.depth(texels), full.reshape(-1)[texels])
    # and so the visibility, through looked-up texels only, is that of the full maps
    points = rng.uniform(-2.0, 2.0, (2000, 3)) * [1.0, 0.4, 1.0] + [0.0, 0.5, 0.0]
    full_maps = ShadowMap(sm.views, tuple(_Full(m) for m in sm.maps), sm.position)
    for pcf in (1, 3):
        assert np.array_equal(visibility([sm], points, pcf), visibility([full_maps], points, pcf))


class _Full:
    """A map held as one full depth render: its lookups read the full array."""

    def __init__(self, dm: DepthMap) -> None:
        self.size, self.renderer = dm.size, dm.renderer  # (the lookups' memory: the map's)
        self.full = _full_depth(dm).reshape(-1)

    def stored_at(self, texels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.full, texels  # (each texel's depth: its own row of the map)


def test_a_pixel_sets_membership_and_rank_are_numpys():
    rng = np.random.default_rng(5)
    n = 64 * 37 + 5  # (not a whole number of words)
    for k in (0, 1, 50, 3000):
        pixels = rng.integers(0, n, k)
        members = np.unique(pixels)
        ps = PixelSet.of(pixels, n)
        q = np.concatenate([rng.integers(0, n + 1, 500), [0, n, n - 1, 63, 64]])
        assert np.array_equal(ps.members, members)
        assert np.array_equal(ps.contains(q[q < n]), np.isin(q[q < n], members))
        assert np.array_equal(ps.rank(q), np.searchsorted(members, q))


def test_a_pixel_set_made_a_slice_at_a_time_in_any_order_is_the_same():
    rng = np.random.default_rng(9)
    n = 64 * 20 + 7
    pixels = rng.integers(0, n, 900)
    whole, rank = PixelSet.ranked(pixels, n)
    slices = [slice(600, 900), slice(0, 250), slice(250, 600)]
    parts, part_rank = PixelSet.ranked(pixels, n, each=lambda work: [work(s) for s in slices])
    assert np.array_equal(parts.members, whole.members) and np.array_equal(part_rank, rank)


def test_ranks_in_blocks_and_in_place_are_numpys(monkeypatch):
    # PixelSet.rank a block of RANK_BLOCK queries at a time (7 here: blocks and a remainder),
    # into the queries' own array as the rasterizer asks
    from meshlight.renderer import pixelsets

    monkeypatch.setattr(pixelsets, "RANK_BLOCK", 7)
    rng = np.random.default_rng(11)
    n = 64 * 9 + 3
    members = np.unique(rng.integers(0, n, 200))
    ps = PixelSet.of(members, n)
    q = rng.integers(0, n + 1, 54).astype(np.int64)
    want = np.searchsorted(members, q)
    assert np.array_equal(ps.rank(q), want)
    assert ps.rank(q, out=q) is q and np.array_equal(q, want)


def test_bounds_are_numpys_minima_and_maxima_along_the_rows():
    rng = np.random.default_rng(7)
    for p in (rng.normal(size=(1000, 3)), MESH.vertices, rng.normal(size=(1, 3))):
        lo, hi = bounds(p)
        assert np.array_equal(lo, p.min(axis=0)) and np.array_equal(hi, p.max(axis=0))


def test_cube_faces_are_numpys_argmax_of_the_axes_products():
    rng = np.random.default_rng(13)
    d = rng.normal(size=(5000, 3))
    d[:500] = np.round(d[:500])  # ties between axes and zeros
    d[500:600] = 0.0
    d[600:700] = -0.0
    d[700:800, 0] = -d[700:800, 2]
    assert np.array_equal(cube_faces(d), np.argmax(d @ CUBE_AXES.T, axis=1))


def test_a_cube_face_nothing_looks_up_is_never_rendered(monkeypatch):
    sc = Scene.from_dict({"lights": [POINT], "shadow_map": {"size": 64}})
    lights = eye_space_lights(sc.lights, np.eye(4))
    scans = []
    scan = shadowmap.scan
    monkeypatch.setattr(shadowmap, "scan", lambda *a, **k: scans.append(1) or scan(*a, **k))
    # a threaded renderer, whose big maps of one view are scanned ahead
    rd = Renderer(Tuning(threads=2, threaded_map_texels=1))
    (sm,) = shadow_maps(MESH.vertices, MESH.faces, lights, sc.shadow_map, rd)
    below = np.array(POINT["position"][:3]) - [0.0, 2.0, 0.0] + [[0.1, 0.0, 0.0], [0.0, 0.0, 0.1]]
    vis = visibility([sm], below)
    assert vis.shape == (2, 1) and len(scans) == 1  # the -y face alone
