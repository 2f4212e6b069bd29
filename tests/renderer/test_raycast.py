"""Ray casting through Embree against analytic answers, a peer (trimesh's own ray-triangle
intersector) and bad input."""

from __future__ import annotations

import dataclasses
import sys
from decimal import Decimal
from fractions import Fraction

import numpy as np
import pytest

import meshlight
from meshlight.errors import MeshlightError
from meshlight.geometry.sphere import sphere
from meshlight.mesh import Mesh
from meshlight.renderer import raycast as rc
from meshlight.renderer.context import Renderer
from meshlight.renderer.raycast import RayScene
from meshlight.renderer.tuning import Tuning
from meshlight.scene import Scene

F32 = 2e-6  # float32 distances on unit-sized scenes (Embree's precision), with margin


def quad(z: float = 0.0, half: float = 1.0, flip: bool = False) -> Mesh:
    """The square [-half, half]^2 in the plane z, facing +z (or -z with flip)."""
    V = np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]])
    F = np.array([[0, 1, 2], [0, 2, 3]])
    return Mesh(V, F[:, ::-1] if flip else F, name="quad")


def toward_unit_ball(n: int, seed: int = 0, spread: float = 1.3):
    """n rays from a sphere of radius 3 aimed at random points of the ball of radius spread."""
    rng = np.random.default_rng(seed)
    o = unit(rng.normal(size=(n, 3))) * 3.0
    target = unit(rng.normal(size=(n, 3))) * spread * rng.uniform(0, 1, (n, 1)) ** (1 / 3)
    return o, target - o


def grazing(n: int, lo: float, hi: float, seed: int = 0):
    """n rays from distance 3 passing the origin at a distance (impact parameter) in [lo, hi]."""
    rng = np.random.default_rng(seed)
    side = unit(rng.normal(size=(n, 3)))
    d = unit(np.cross(side, rng.normal(size=(n, 3))))  # perpendicular to side
    closest = rng.uniform(lo, hi, (n, 1)) * side  # the line's closest point to the origin
    return closest - 3.0 * d, d


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def plane_distances(mesh: Mesh) -> np.ndarray:
    """Distance from the origin to each face's plane (the tessellation's inner radius)."""
    a, b, c = (mesh.vertices[mesh.faces[:, k]] for k in range(3))
    n = np.cross(b - a, c - a)
    return np.abs((n * a).sum(1)) / np.linalg.norm(n, axis=1)


def sphere_distance(o, d, r):
    """First t >= 0 where o + t d/|d| meets the sphere of radius r at the origin (NaN: miss)."""
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    b = (o * d).sum(-1)
    disc = b * b - ((o * o).sum(-1) - r * r)
    with np.errstate(invalid="ignore"):
        t = -b - np.sqrt(disc)
        t = np.where(t >= 0, t, -b + np.sqrt(disc))
    return np.where(disc >= 0, t, np.nan)


# --------------------------------------------------------------------------------------------
# analytic answers


@pytest.mark.parametrize("level", [2, 4])
def test_sphere_mesh_hits_lie_between_the_sphere_and_its_tessellation_inner_radius(level):
    mesh = sphere("icosahedron", level=level)
    inner = plane_distances(mesh).min()  # 1 - the largest sagitta
    assert 0.9 < inner < 1.0
    o, d = toward_unit_ball(10_000, seed=level)
    o2, d2 = grazing(10_000, inner, 1.0, seed=level)  # between the two spheres: either
    o, d = np.concatenate([o, o2]), np.concatenate([d, d2])
    hits = meshlight.raycast(mesh, o, d)
    t_outer = sphere_distance(o, d, 1.0)
    t_inner = sphere_distance(o, d, inner)
    # a ray that misses the circumscribed sphere misses the mesh; one through the inscribed
    # sphere hits it; between them, either
    assert not hits.hit[np.isnan(t_outer)].any()
    assert hits.hit[~np.isnan(t_inner)].all()
    h = hits.hit
    band = h[10_000:]
    assert 0.1 < band.mean() < 0.9  # the band between the spheres is exercised
    # the hit lies on the mesh, so between the two spheres along the ray
    assert (hits.distance[h] >= t_outer[h] - F32).all()
    inner_hit = h & ~np.isnan(t_inner)
    assert (hits.distance[inner_hit] <= t_inner[inner_hit] + F32).all()
    radius = np.linalg.norm(
        o + d / np.linalg.norm(d, axis=1)[:, None] * hits.distance[:, None], axis=1
    )
    assert radius[h].min() >= inner - F32 and radius[h].max() <= 1.0 + F32
    # the face reported contains the hit point: it lies on that face's plane
    scene = RayScene(mesh)
    p = scene.points(hits)
    n = scene.face_normals(hits)
    a = mesh.vertices[mesh.faces[hits.face[h], 0]]
    assert np.abs(((p[h] - a) * n[h]).sum(1)).max() < F32
    # seen from outside, every hit is on the front (counter-clockwise) side, but where a
    # grazing ray clips an edge, entering and leaving within float32 resolution of it
    back = (d[h] * n[h]).sum(1) >= 0
    assert back.sum() <= 3
    assert (hits.barycentric[h][back].min(axis=1) < 1e-4).all()


def test_a_quad_at_known_distance_straight_and_oblique():
    scene = RayScene(quad(z=0.0))
    xy = np.array([[0.25, -0.5], [-0.9, 0.9], [0.0, 0.0], [0.6, 0.1]])
    o = np.column_stack([xy, np.full(len(xy), 5.0)])
    straight = scene.intersect(o, [0.0, 0.0, -1.0])
    np.testing.assert_allclose(straight.distance, 5.0, atol=F32)
    np.testing.assert_allclose(scene.points(straight), np.column_stack([xy, np.zeros(4)]), atol=F32)
    # oblique: from (0, 0, 5) to each point of the plane; distance = |target - origin|
    targets = np.column_stack([xy, np.zeros(4)])
    d = targets - [0.0, 0.0, 5.0]
    oblique = scene.intersect([0.0, 0.0, 5.0], d * 7.0)  # direction lengths do not matter
    np.testing.assert_allclose(oblique.distance, np.linalg.norm(d, axis=1), rtol=F32)
    np.testing.assert_allclose(scene.points(oblique), targets, atol=F32)


def test_precise_distances_and_weights_are_float64_exact():
    z = 0.1  # not a float32 number: float32 distances miss it by ~1e-9
    scene = RayScene(quad(z=z))
    rng = np.random.default_rng(3)
    o = np.column_stack([rng.uniform(-0.5, 0.5, (500, 2)), np.full(500, 2.0)])
    d = np.column_stack([rng.uniform(-0.2, 0.2, (500, 2)), -np.ones(500)])
    hits = scene.intersect(o, d, precise=True)
    assert hits.hit.all()
    t = (2.0 - z) * np.linalg.norm(d, axis=1)  # |d| / |d_z| with d_z = -1
    np.testing.assert_allclose(hits.distance, t, rtol=1e-14)
    p = scene.points(hits)
    np.testing.assert_allclose(
        p, o + d / np.linalg.norm(d, axis=1)[:, None] * t[:, None], atol=1e-14
    )
    np.testing.assert_allclose(p[:, 2], z, atol=1e-15)
    rough = scene.intersect(o, d)
    assert np.abs(rough.distance - t).max() < F32
    assert np.abs(rough.barycentric - hits.barycentric).max() < F32


def test_barycentric_weights_reproduce_the_hit_point_on_the_faces_corners():
    mesh = sphere("octahedron", level=3)
    o, d = toward_unit_ball(5000, seed=7, spread=0.8)
    scene = RayScene(mesh)
    hits = scene.intersect(o, d)
    h = hits.hit
    assert h.all()
    w = hits.barycentric[h]
    np.testing.assert_allclose(w.sum(1), 1.0, atol=1e-12)
    assert w.min() > -F32 and w.max() < 1.0 + F32
    corners = mesh.vertices[mesh.faces[hits.face[h]]]  # (k, 3, 3): the corners in face order
    by_weights = (w[:, :, None] * corners).sum(1)
    along_ray = o[h] + d[h] / np.linalg.norm(d[h], axis=1)[:, None] * hits.distance[h, None]
    np.testing.assert_allclose(by_weights, along_ray, atol=4 * F32)


def brute_force_first_hits(V, F, o, d):
    """Every ray against every triangle in float64 (Moller-Trumbore): (t (n,), face (n,)),
    inf and -1 on a miss. Quadratic: for small meshes only."""
    d = unit(d)
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    e1, e2 = (b - a)[None], (c - a)[None]
    p = np.cross(d[:, None], e2)
    det = (e1 * p).sum(-1)
    s = o[:, None] - a[None]
    u = (s * p).sum(-1) / det
    q = np.cross(s, e1)
    v = (d[:, None] * q).sum(-1) / det
    t = (e2 * q).sum(-1) / det
    inside = (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    t = np.where(inside, t, np.inf)
    face = np.argmin(t, axis=1)
    best = t[np.arange(len(t)), face]
    return best, np.where(np.isfinite(best), face, -1)


def test_agrees_with_brute_force_over_every_triangle():
    mesh = sphere("icosahedron", level=2)
    o, d = toward_unit_ball(1000, seed=11)
    o2, d2 = grazing(1000, plane_distances(mesh).min(), 1.0, seed=12)
    o, d = np.concatenate([o, o2]), np.concatenate([d, d2])
    hits = meshlight.raycast(mesh, o, d, precise=True)
    t, face = brute_force_first_hits(mesh.vertices, mesh.faces, o, d)
    # hit or miss alike except on a face's very edge (float32 inside tests), same distance
    assert (hits.hit != (face >= 0)).sum() <= 2
    both = hits.hit & (face >= 0)
    np.testing.assert_allclose(hits.distance[both], t[both], rtol=1e-12)
    assert (hits.face[both] != face[both]).sum() <= 4  # edges shared by two faces


def test_misses_get_inf_minus_one_and_nan():
    hits = meshlight.raycast(quad(), [[0.0, 0.0, 1.0], [5.0, 0.0, 1.0]], [[0, 0, 1], [0, 0, -1]])
    assert hits.hit.tolist() == [False, False]
    assert np.isinf(hits.distance).all()
    assert hits.face.tolist() == [-1, -1] and hits.object.tolist() == [-1, -1]
    assert np.isnan(hits.barycentric).all()
    assert np.isnan(RayScene(quad()).points(hits)).all()


def test_rays_from_inside_a_sphere_hit_its_back_faces_within_the_sagitta():
    mesh = sphere("icosahedron", level=3)
    inner = plane_distances(mesh).min()
    rng = np.random.default_rng(5)
    d = rng.normal(size=(4000, 3))
    o = rng.uniform(-0.3, 0.3, size=(4000, 3))
    scene = RayScene(mesh)
    hits = scene.intersect(o, d)
    assert hits.hit.all()  # a closed mesh: no ray slips through an edge (robust mode)
    r = np.linalg.norm(scene.points(hits), axis=1)
    assert r.min() >= inner - F32 and r.max() <= 1.0 + F32
    assert ((d * scene.face_normals(hits)).sum(1) > 0).all()  # back facing


def test_several_meshes_report_their_object_and_face():
    left = sphere("octahedron", level=2)
    right = Mesh(left.vertices + [3.0, 0.0, 0.0], left.faces, name="right")
    empty = Mesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), name="empty")
    scene = RayScene([left, empty, right, quad(z=-5.0, half=10.0)])
    assert scene.n_faces == 2 * left.n_faces + 2
    o = np.array([[0.0, 0.0, 5.0], [3.0, 0.0, 5.0], [1.5, 0.0, 5.0], [20.0, 0.0, 5.0]])
    hits = scene.intersect(o, [0.0, 0.0, -1.0])
    assert hits.object.tolist() == [0, 2, 3, -1]
    np.testing.assert_allclose(hits.distance[:3], [4.0, 4.0, 10.0], atol=F32)  # poles at z = 1
    assert hits.face[2] in (0, 1)
    # the face is that object's own index; global_faces counts all objects' faces in order
    alone = meshlight.raycast(right, o[1], [0.0, 0.0, -1.0])
    assert hits.face[1] == alone.face
    assert scene.global_faces(hits).tolist() == [
        hits.face[0],
        left.n_faces + hits.face[1],
        2 * left.n_faces + hits.face[2],
        -1,
    ]
    np.testing.assert_allclose(
        scene.points(hits)[:3], [[0, 0, 1], [3, 0, 1], [1.5, 0, -5]], atol=F32
    )


def test_occlusion_queries_respect_the_segment():
    scene = RayScene([quad(z=0.0)])
    o = np.array([[0.0, 0.0, 2.0]] * 4 + [[5.0, 0.0, 2.0]])
    d = np.array([[0.0, 0.0, -1.0]] * 5)
    t_max = np.array([np.inf, 2.5, 1.9, 2.0 + 1e-4, np.inf])
    assert scene.occluded(o, d, t_max=t_max).tolist() == [True, True, False, True, False]
    # a shadow ray from a point just above the surface toward a light is not blocked by it
    assert not scene.occluded([0.0, 0.0, 1e-3], [0.0, 0.0, 1.0], t_max=10.0)
    assert scene.occluded([0.0, 0.0, 1.0], [0.0, 0.0, -1.0], t_min=0.5).all()
    assert not scene.occluded([0.0, 0.0, 1.0], [0.0, 0.0, -1.0], t_min=1.5).any()


def test_t_min_skips_the_nearer_of_two_surfaces():
    scene = RayScene([quad(z=0.0), quad(z=-1.0)])
    hits = scene.intersect([0.2, 0.3, 5.0], [0.0, 0.0, -2.0], t_min=5.5)
    assert hits.object == 1
    np.testing.assert_allclose(hits.distance, 6.0, atol=F32)
    near = scene.intersect([0.2, 0.3, 5.0], [0.0, 0.0, -2.0], t_max=5.5)
    assert near.object == 0
    nothing = scene.intersect([0.2, 0.3, 5.0], [0.0, 0.0, -2.0], t_max=4.0)
    assert not nothing.hit


@pytest.mark.parametrize("limit", [Fraction(11, 2), Decimal("5.5")])
def test_limits_that_convert_to_float64_are_distances(limit):
    # (as origins and directions are: a Fraction or a Decimal was refused as "not a distance")
    scene = RayScene([quad(z=0.0), quad(z=-1.0)])
    far = scene.intersect([0.2, 0.3, 5.0], [0.0, 0.0, -2.0], t_min=limit)
    assert far.object.tolist() in (1, [1])
    near = scene.intersect([0.2, 0.3, 5.0], [0.0, 0.0, -2.0], t_max=limit)
    assert near.object.tolist() in (0, [0])
    assert scene.occluded([0, 0, 1], [0, 0, -1], t_min=Fraction(1, 2), t_max=Decimal(2)).all()


@pytest.mark.parametrize("limit", [True, "1.5", 1.5 + 0j, np.array([True], object)])
def test_limits_that_are_not_real_numbers_are_refused(limit):
    with pytest.raises(MeshlightError, match="t_max must be a distance or an array of them"):
        RayScene(quad()).intersect([0, 0, 1], [0, 0, -1], t_max=limit)
    with pytest.raises(MeshlightError, match="origins must be real numbers"):
        RayScene(quad()).intersect(np.array([0, 0, limit], object), [0, 0, -1])


@pytest.mark.filterwarnings("error")
def test_rays_from_an_infinite_t_min_hit_nothing_quietly():
    # (no distance is >= inf; inf - inf made NaN lengths and RuntimeWarnings)
    scene = RayScene([quad(z=0.0), quad(z=-1.0)])
    o, d = [[0.2, 0.3, 5.0], [0.2, 0.3, 1e9]], [0.0, 0.0, -1.0]
    t_min = np.array([np.inf, np.inf])
    for precise in (False, True):
        hits = scene.intersect(o, d, t_min=t_min, precise=precise)
        assert not hits.hit.any() and np.isposinf(hits.distance).all()
        assert (hits.object == -1).all() and np.isnan(hits.barycentric).all()
    assert not scene.occluded(o, d, t_min=t_min).any()
    two = [o[0], o[0]]
    assert scene.intersect(two, d, t_min=[0.0, np.inf]).object.tolist() == [0, -1]
    assert scene.occluded(two, d, t_min=[0.0, np.inf]).tolist() == [True, False]


def test_shapes_broadcast_one_origin_against_an_image_of_directions():
    d = np.zeros((4, 5, 3))
    d[..., 0] = np.linspace(-0.1, 0.1, 5)
    d[..., 1] = np.linspace(-0.1, 0.1, 4)[:, None]
    d[..., 2] = -1.0
    hits = meshlight.raycast(quad(), [0.0, 0.0, 3.0], d)
    assert hits.shape == (4, 5) and hits.barycentric.shape == (4, 5, 3)
    assert hits.hit.all()
    np.testing.assert_allclose(hits.distance, 3.0 * np.linalg.norm(d, axis=-1), rtol=F32)
    single = meshlight.raycast(quad(), [0.0, 0.0, 3.0], [0.0, 0.0, -1.0])
    assert single.shape == () and single.face in (0, 1)


def test_big_batches_in_threaded_chunks_give_the_same_answer():
    mesh = sphere("icosahedron", level=3)
    o, d = toward_unit_ball(3001, seed=2)
    one_call = Renderer(tuning=Tuning(threads=1))
    scene = RayScene(mesh, renderer=one_call)
    whole = scene.intersect(o, d, precise=True)
    shadow = scene.occluded(o, d, t_max=2.5)
    threaded = Renderer(tuning=Tuning(threads=2, threaded_rays=100, ray_chunk=256))
    scene = RayScene(mesh, renderer=threaded)
    chunked = scene.intersect(o, d, precise=True)
    for name in ("distance", "object", "face", "barycentric"):
        np.testing.assert_array_equal(getattr(chunked, name), getattr(whole, name))
    np.testing.assert_array_equal(scene.occluded(o, d, t_max=2.5), shadow)


def test_rays_in_any_memory_layout_give_the_same_bits():
    """Column-major rays (as the ray tracer's) and rays given as one broadcast origin hit
    exactly as C-ordered copies do: lengths are summed in one order for every layout."""
    mesh = sphere("icosahedron", level=3)
    o, d = toward_unit_ball(2000, seed=4)
    d *= np.random.default_rng(5).uniform(0.5, 3.0, (len(d), 1))  # not unit: normalised
    scene = RayScene(mesh)
    rows = scene.intersect(o, d, precise=True)  # (float64 from the unit directions)
    cols = scene.intersect(np.asfortranarray(o), np.asfortranarray(d), precise=True)
    for name in ("distance", "object", "face", "barycentric"):
        np.testing.assert_array_equal(getattr(cols, name), getattr(rows, name))
    far = np.full(len(d), 2.5)
    np.testing.assert_array_equal(
        scene.occluded(np.asfortranarray(o), np.asfortranarray(d), t_max=far),
        scene.occluded(o, d, t_max=far),
    )
    one = scene.intersect(o[0], d)  # one origin, broadcast: Embree reads one row
    copies = scene.intersect(np.repeat(o[:1], len(d), axis=0), d)
    for name in ("distance", "object", "face", "barycentric"):
        np.testing.assert_array_equal(getattr(one, name), getattr(copies, name))


def test_a_scene_is_cast_against_its_prepared_mesh():
    scene = Scene.from_dict({"mesh": {"sphere": {"base": "octahedron", "level": 2, "radius": 2.0}}})
    hits = meshlight.raycast(scene, [0.0, 0.0, 10.0], [0.0, 0.0, -1.0])
    np.testing.assert_allclose(hits.distance, 8.0, atol=F32)  # the pole vertex at z = 2


def test_empty_batches_and_empty_scenes():
    hits = RayScene(quad()).intersect(np.zeros((0, 3)), np.zeros((0, 3)))
    assert hits.shape == (0,)
    nothing = RayScene([]).intersect([0.0, 0.0, 1.0], [[0.0, 0.0, -1.0]] * 2)
    assert not nothing.hit.any() and np.isinf(nothing.distance).all()
    assert not RayScene([]).occluded([0.0, 0.0, 1.0], [0.0, 0.0, -1.0])


# --------------------------------------------------------------------------------------------
# bad input


@pytest.mark.parametrize(
    ("origins", "directions", "match"),
    [
        ([[0, 0, 1]] * 3, [[0, 0, -1], [0, 0, -1], [0, 0, 0]], r"directions\[2\] has zero length"),
        ([[0, 0, 1], [np.nan, 0, 1]], [0, 0, -1], r"origins\[1\] is NaN or infinite"),
        ([[0, 0, 1], [0, np.inf, 1]], [0, 0, -1], r"origins\[1\] is NaN or infinite"),
        ([0, 0, 1], [[0, 0, -1], [0, np.nan, -1]], r"directions\[1\] is NaN or infinite"),
        ([0, 0, 1], [[0, -1]], r"directions must have shape \(\.\.\., 3\)"),
        ([[0, 0, 1]] * 2, [[0, 0, -1]] * 3, "do not broadcast"),
        ("abc", [0, 0, -1], "origins must be real numbers"),
        ([0, 0, 1 + 0j], [0, 0, -1], "origins must be real numbers .* got dtype complex128"),
        ([0, 0, 1], [False, False, True], "directions must be real numbers .* got dtype bool"),
    ],
)
def test_bad_rays_are_one_line_errors_naming_the_input(origins, directions, match):
    with pytest.raises(MeshlightError, match=match) as info:
        meshlight.raycast(quad(), origins, directions)
    assert "\n" not in str(info.value)


def test_directions_too_long_or_short_to_square_are_directions_all_the_same():
    """A direction whose squared length over- or underflows float64 (1e200, 1e-200) is
    normalised all the same: scaled by a power of two first, so its hits are exactly those
    of the direction at unit scale."""
    d = np.array([[0.3, -0.2, -1.0], [0.1, 0.05, -1.0]])
    o = np.array([0.2, 0.1, 1.0])
    want = meshlight.raycast(quad(), o, d, precise=True)
    assert want.hit.all()
    for k in (700, -700, -1000):  # (still normal numbers: exactly d scaled)
        got = meshlight.raycast(quad(), o, np.ldexp(d, k), precise=True)
        for a, b in zip(dataclasses.astuple(got), dataclasses.astuple(want), strict=True):
            assert np.array_equal(a, b)


@pytest.mark.parametrize("k", [-300, -60, -30, 30, 44, 60, 300])
def test_a_scene_scaled_by_a_power_of_two_has_the_hits_scaled(k):
    """Embree's float32 intersection fails outside about 2^-45 .. 2^42 (at 2^44: hits at
    an infinite distance, of the wrong face): a RayScene scales such meshes (and the rays)
    by a power of two, so every scale gives the unit-sized scene's hits, scaled, bit for
    bit (and within Embree's range, where it is not scaled, as well)."""
    ball = sphere("icosahedron", level=2)
    d = np.random.default_rng(3).normal(size=(500, 3)) * 0.1 + [0.0, 0.0, -1.0]
    want = RayScene(ball).intersect([0.0, 0.0, 4.0], d)
    assert want.hit.sum() > 400
    s = 2.0**k
    scaled = RayScene(Mesh(ball.vertices * s, ball.faces))
    got = scaled.intersect(np.array([0.0, 0.0, 4.0]) * s, d)
    assert np.array_equal(got.face, want.face) and np.array_equal(got.distance, want.distance * s)
    assert np.array_equal(got.barycentric, want.barycentric, equal_nan=True)
    blocked = scaled.occluded(np.array([0.0, 0.0, 4.0]) * s, d, t_max=2.9 * s)
    assert np.array_equal(blocked, want.distance <= 2.9)


@pytest.mark.parametrize("far", [1e3, 1e8, 1e20, 1e300])
def test_rays_from_far_away_along_an_axis_hit_what_they_hit_from_near(far):
    """Embree's float32 rays from 1e8 away hit a unit ball on the wrong face, from 1e20 not
    at all: a ray from beyond ``FAR_ORIGIN`` scene sizes starts where it enters the box
    widened by one scene size, and along an axis that start is exact at any distance."""
    ball = sphere("icosahedron", level=3)
    scene = RayScene(ball)
    rng = np.random.default_rng(8)
    yz = rng.uniform(-1.2, 1.2, (400, 2))
    for axis, sign in ((0, 1.0), (1, -1.0), (2, 1.0)):
        other = [i for i in range(3) if i != axis]
        near, d = np.zeros((400, 3)), np.zeros((400, 3))
        near[:, other] = yz
        near[:, axis] = 4.0 * sign
        d[:, axis] = -sign
        origins = near.copy()
        origins[:, axis] = far * sign
        want = scene.intersect(near, d, precise=True)
        got = scene.intersect(origins, d, precise=True)
        assert want.hit.sum() > 150 and np.array_equal(got.face, want.face)
        hit = want.hit
        expected = want.distance[hit] - 4.0 + far
        assert np.allclose(got.distance[hit], expected, rtol=1e-15, atol=1e-6)
        assert np.array_equal(scene.occluded(origins, d), hit)
        assert np.array_equal(scene.occluded(origins, d, t_max=far - 2.0), np.zeros(400, bool))


def test_far_rays_that_miss_or_stop_short_are_not_occluded_and_refine_where_they_start():
    ball = sphere("icosahedron", level=3)
    scene = RayScene(ball)
    o = np.array([[1e6, 0.0, 0.1], [1e6, 50.0, 0.0], [1e6, 0.0, 0.1], [1e20, 0.2, 0.1]])
    d = np.array([[-1.0, 0, 0], [-1.0, 0, 0], [1.0, 0, 0], [-1.0, 0, 0]])
    assert scene.occluded(o, d).tolist() == [True, False, False, True]
    assert scene.occluded(o, d, t_max=10.0).tolist() == [False, False, False, False]
    near = o.copy()
    near[:, 0] = np.sign(o[:, 0]) * 4.0
    want, got = scene.intersect(near, d, precise=True), scene.intersect(o, d, precise=True)
    hit = want.hit
    assert np.array_equal(got.hit, hit) and np.array_equal(got.face, want.face)
    assert np.allclose(scene.points(got)[hit], scene.points(want)[hit], atol=1e-12)
    assert np.allclose(got.barycentric[hit], want.barycentric[hit], atol=1e-9)


def test_which_rays_start_near_the_box_does_not_depend_on_the_batch():
    """A scene away from the origin: a ray 500 scene sizes off along x is moved whether or
    not the batch holds rays from farther still."""
    ball = Mesh(
        sphere("icosahedron", level=3).vertices + [0.0, 0.0, 1000.0],
        sphere("icosahedron", level=3).faces,
    )
    scene = RayScene(ball)
    rng = np.random.default_rng(4)
    o = np.column_stack([np.full(50, 1000.0), rng.uniform(-0.8, 0.8, (50, 2)) + [0.0, 1000.0]])
    d = np.tile([-1.0, 0.0, 0.0], (50, 1))
    alone = scene.intersect(o, d)
    extra = scene.intersect(np.vstack([o, [[-5000.0, 0.0, 1000.0]]]), np.vstack([d, [[1.0, 0, 0]]]))
    assert alone.hit.sum() > 30
    assert np.array_equal(alone.distance, extra.distance[:50])
    assert np.array_equal(alone.face, extra.face[:50])


def test_oblique_rays_from_far_away_hit_what_they_hit_from_near():
    ball = sphere("icosahedron", level=3)
    scene = RayScene(ball)
    rng = np.random.default_rng(9)
    d = unit(rng.normal(size=(2000, 3)))
    points = rng.uniform(-1.2, 1.2, (2000, 3))
    want = scene.intersect(points - 4.0 * d, d, precise=True)
    for far in (1e3, 1e6, 1e9):
        got = scene.intersect(points - far * d, d, precise=True)
        assert np.mean(got.face == want.face) > 0.999  # (the far lines: within 1e-16 far)
        both = got.hit & want.hit
        assert np.allclose(
            got.distance[both], want.distance[both] - 4.0 + far, rtol=1e-13, atol=1e-9
        )
    # the t_min of a far ray past the box's face still starts it there
    got = scene.intersect(points - 1e6 * d, d, t_min=1e6 - 0.5)
    assert np.all(got.distance[got.hit] >= 1e6 - 0.5)


def test_bad_limits_and_meshes_are_refused():
    scene = RayScene(quad())
    with pytest.raises(MeshlightError, match="t_min must be >= 0"):
        scene.intersect([0, 0, 1], [0, 0, -1], t_min=-1.0)
    with pytest.raises(MeshlightError, match="t_max must be >= t_min"):
        scene.occluded([0, 0, 1], [0, 0, -1], t_min=2.0, t_max=1.0)
    with pytest.raises(MeshlightError, match="t_max contains NaN"):
        scene.intersect([0, 0, 1], [0, 0, -1], t_max=np.nan)
    with pytest.raises(MeshlightError, match="does not broadcast"):
        scene.intersect([[0, 0, 1]] * 2, [0, 0, -1], t_max=[1.0, 2.0, 3.0])
    with pytest.raises(MeshlightError, match=r"meshes\[1\] is a str, not a meshlight Mesh"):
        RayScene([quad(), "floor.obj"])
    with pytest.raises(MeshlightError, match="or a sequence of them, got int"):
        meshlight.raycast(3, [0, 0, 1], [0, 0, -1])
    # (a text said 't_min of shape () does not broadcast to the rays' ()'; "no" as precise
    # is truthy: it asked for the float64 answers)
    with pytest.raises(MeshlightError, match="t_min must be a distance .* got 'a'"):
        scene.intersect([0, 0, 1], [0, 0, -1], t_min="a")
    with pytest.raises(MeshlightError, match="precise must be True or False, got 'no'"):
        meshlight.raycast(quad(), [0, 0, 1], [0, 0, -1], precise="no")


def test_missing_engine_names_the_extra_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "embreex", None)  # import embreex -> ImportError
    with pytest.raises(MeshlightError, match=r'pip install "meshlight\[ray\]"') as info:
        meshlight.raycast(quad(), [0, 0, 1], [0, 0, -1])
    assert "\n" not in str(info.value)
    ok, why = rc.engine_available()
    assert not ok and 'pip install "meshlight[ray]"' in why


def test_shading_normals_interpolate_each_objects_normals():
    ball = sphere("icosahedron", level=3)
    exact = Mesh(ball.vertices, ball.faces, ball.vertices, name="exact")  # unit normals = V
    plain = Mesh(ball.vertices + [3.0, 0.0, 0.0], ball.faces, name="plain")  # no normals
    scene = RayScene([exact, plain])
    o = np.array([[0.1, 0.2, 5.0], [3.1, 0.2, 5.0], [9.0, 0.0, 5.0]])
    hits = scene.intersect(o, [0.0, 0.0, -1.0])
    n = scene.shading_normals(hits)
    w, f = hits.barycentric[0], ball.faces[hits.face[0]]
    expected = w @ ball.vertices[f]
    np.testing.assert_allclose(n[0], expected / np.linalg.norm(expected), atol=1e-12)
    np.testing.assert_allclose(n[1], scene.face_normals(hits)[1], atol=1e-12)  # facets
    assert np.isnan(n[2]).all()
    # per-corner normals (a crease) are taken per corner
    creased = Mesh(
        quad().vertices, quad().faces, np.eye(3)[[2, 2, 2, 0, 0, 0]], [[0, 1, 2], [3, 4, 5]]
    )
    h = meshlight.raycast(creased, [[0.5, -0.5, 1.0], [-0.5, 0.5, 1.0]], [0.0, 0.0, -1.0])
    np.testing.assert_allclose(
        RayScene(creased).shading_normals(h), [[0, 0, 1], [1, 0, 0]], atol=1e-12
    )
