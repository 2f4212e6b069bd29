"""The ray tracer against Mitsuba 3 (``mitsuba_replay``, scalar_rgb, itself checked against
Mitsuba's stock ``direct`` and ``path`` integrators): direct light with shadows from point
lights, perfect and partial mirrors, and area lights, at equal supersampling.

What must hold (issue 12): within 2/255 on at least 99% of the pixels away from edges (a
pixel is away from edges when it and its 8 neighbours are wholly covered by one object in
both images: Mitsuba leaves black the silhouette samples whose view falls behind the
interpolated normal, which OpenGL and the tracer light). Mitsuba's pixel samples are the
same unjittered grid; its area-light samples are random, so enough of them are taken that
its noise stays below 1/255.

Where Mitsuba is missing these skip with what to install, unless MESHLIGHT_REQUIRE_MITSUBA
is set (CI), where they fail.
"""

from __future__ import annotations

import numpy as np
import pytest

from meshlight.camera import CameraMatrices
from meshlight.geometry.sphere import sphere
from meshlight.mesh import Mesh
from meshlight.renderer.mitsuba_replay import AreaLight, MitsubaObject, render_mitsuba
from meshlight.renderer.raycast import RayScene
from meshlight.renderer.raytrace import render_raytrace
from meshlight.renderer.world import World, WorldObject
from meshlight.scene import Material, Scene

needs_mitsuba = pytest.mark.usefixtures("mitsuba")

DARK = {"light_model": {"ambient": [0, 0, 0]}, "material": {"ambient": [0, 0, 0]}}


def quad(half: float = 3.0) -> Mesh:
    V = np.array([[-half, -half, 0.0], [half, -half, 0.0], [half, half, 0.0], [-half, half, 0.0]])
    return Mesh(V, [[0, 1, 2], [0, 2, 3]], np.tile([0.0, 0.0, 1.0], (4, 1)), name="floor")


def ball(center=(0.0, 0.0, 0.8), radius: float = 0.6, level: int = 3) -> Mesh:
    m = sphere("icosahedron", level=level, radius=radius)
    return Mesh(m.vertices + np.asarray(center), m.faces, m.vertices / radius, name="ball")


def scene(n: int, samples: int = 1, **tables) -> Scene:
    base = {
        "image": {"width": n, "height": n, "samples": samples},
        "render": {"shading": "phong", "method": "raytrace", "max_depth": 1},
        "camera": {"eye": [0.0, -4.0, 3.0], "target": [0.0, 0.0, 0.4], "fovy": 45.0},
        **DARK,
        "material": {"ambient": [0, 0, 0], "diffuse": [0.6, 0.5, 0.4]},
    }
    for key, value in tables.items():
        base[key] = {**base.get(key, {}), **value} if isinstance(value, dict) else value
    return Scene.from_dict(base)


def interior(sc: Scene, meshes) -> np.ndarray:
    """(H, W) pixels whose samples, and their 8 neighbours' samples, all hit one object."""
    W, H, s = sc.image.width, sc.image.height, sc.image.samples
    eye, d = CameraMatrices.from_camera(sc.camera, W, H).pixel_rays(s)
    obj = RayScene(meshes).intersect(eye, d).object.reshape(H, s, W, s)
    first = obj[:, :1, :, :1]
    one = (obj == first).all(axis=(1, 3)) & (first[:, 0, :, 0] >= 0)
    label = np.where(one, first[:, 0, :, 0], -1)
    pad = np.pad(label, 1, constant_values=-2)
    same = np.ones_like(one)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            same &= pad[1 + dr : 1 + dr + H, 1 + dc : 1 + dc + W] == label
    return same & one


def agree(ours, theirs, where) -> float:
    """The share of the ``where`` pixels within 2/255 on every channel."""
    return float((np.abs(ours - theirs).max(axis=-1)[where] <= 2 / 255).mean())


@needs_mitsuba
def test_point_light_shadows_agree_with_mitsuba():
    """A ball over a floor, two point lights (1 / d^2) and the light model's ambient (OpenGL's
    constant, added by the replay's integrator): two shadows on the floor, one of the ball's
    terminators in view. Measured: every interior pixel within 0.005/255."""
    sc = scene(
        64,
        light_model={"ambient": [0.2, 0.2, 0.2]},
        material={"ambient": [0.3, 0.3, 0.3]},
        lights=[
            {"position": [1.5, -1.0, 3.0, 1.0], "attenuation": [0, 0, 1], "diffuse": [4, 4, 4]},
            {"position": [-2.0, 0.5, 2.0, 1.0], "attenuation": [0, 0, 0.5],
             "diffuse": [1.0, 0.5, 0.2]},
        ],
    )  # fmt: skip
    meshes = [quad(), ball()]
    ours = render_raytrace(sc, World.of(meshes))
    theirs = render_mitsuba(sc, meshes)
    where = interior(sc, meshes)
    assert where.sum() > 0.5 * 64 * 64
    shadowed = ours.rgb[..., 0] < render_raytrace(sc, World.of(meshes), shadows=False).rgb[..., 0]
    assert (shadowed & where).sum() > 100  # the shadows are really in the comparison
    assert agree(ours.rgb, theirs.rgb, where) >= 0.99


@needs_mitsuba
@pytest.mark.parametrize("reflectivity", [1.0, 0.5])
def test_mirrors_agree_with_mitsuba(reflectivity):
    """A lit ball over a mirror floor (a perfect mirror, and half mirror, half diffuse), under
    a low point light so the underside the mirror shows is lit; shadows in the mirror too.
    Measured: max 0.17/255 and 0.08/255 over 2394 interior pixels."""
    sc = scene(
        64,
        camera={"eye": [0.0, -4.0, 1.0], "target": [0.0, 0.0, 0.3], "fovy": 40.0},
        lights=[{"position": [1.2, -1.5, 0.7, 1.0], "attenuation": [0, 0, 1]}],
    )
    floor, orb = quad(4.0), ball(center=(0.0, 0.0, 0.7))
    mirror = Material(ambient=(0, 0, 0, 1), diffuse=(0.6, 0.5, 0.4, 1), reflectivity=reflectivity)
    world = World((WorldObject(floor, material=mirror), WorldObject(orb)))
    ours = render_raytrace(sc, world)
    theirs = render_mitsuba(
        sc, [MitsubaObject(floor, reflectivity=reflectivity), MitsubaObject(orb)], max_depth=1
    )
    where = interior(sc, [floor, orb])
    flat = sc.with_overrides({"render.max_depth": 0})
    shows_ball = np.abs(ours.rgb - render_raytrace(flat, world).rgb).max(-1) > 0.02
    assert (shows_ball & where).sum() > 100
    assert agree(ours.rgb, theirs.rgb, where) >= 0.99


@pytest.mark.slow  # the replay's Python integrator: 2304 hits x 256 light samples, ~5 s
@needs_mitsuba
@pytest.mark.parametrize("shape", ["rectangle", "disc"])
def test_area_lights_agree_with_mitsuba(shape):
    """A rectangle or disc light beside and above the ball: umbra and penumbra on the floor.
    meshlight's area light of diffuse L, attenuation (0, 0, 1), is ``AreaLight`` of the same
    shape, centre, normal, size and L (radiance pi L / A). Both sample the light with a
    randomly shifted grid of strata per hit: 256 per hit here (each noise ~0.5/255 in the
    penumbra), at 2 x 2 pixel samples. Measured on 324 interior pixels: max 1.57/255 and
    1.53/255, 99th percentile 0.92/255 (rectangle, disc)."""
    centre, normal, up = (1.2, 0.0, 2.5), (-0.3, 0.0, -1.0), (0.0, 1.0, 0.0)
    area = {"shape": shape, "normal": list(normal), "up": list(up), "size": [1.0, 0.6],
            "radius": 0.45, "samples": 256}  # fmt: skip
    sc = scene(
        24,
        samples=2,
        lights=[{"position": [*centre, 1.0], "attenuation": [0, 0, 1], "diffuse": [3, 3, 3],
                 "area": area}],
        camera={"eye": [0.0, -4.0, 4.0], "target": [0.0, 0.0, 0.2], "fovy": 40.0},
    )  # fmt: skip
    meshes = [quad(), ball()]
    ours = render_raytrace(sc, World.of(meshes))
    light = AreaLight(shape, center=centre, normal=normal, size=(1.0, 0.6), radius=0.45,
                      up=up, diffuse=(3, 3, 3))  # fmt: skip
    theirs = render_mitsuba(
        sc.replace(lights=()), meshes, area_lights=[light], light_samples=256, seed=3
    )
    where = interior(sc, meshes)
    lit = render_raytrace(sc, World.of(meshes), shadows=False).rgb[..., 0]
    penumbra = where & (ours.rgb[..., 0] > 0.02) & (ours.rgb[..., 0] < 0.9 * lit)
    assert penumbra.sum() >= 20, penumbra.sum()
    assert agree(ours.rgb, theirs.rgb, where) >= 0.99


@needs_mitsuba
def test_back_faces_and_mirrors_facing_each_other_agree_with_mitsuba():
    """Two-sided lighting: the floor seen from below (its back faces, lit with the negated
    normal by a light below it, as the replay's two-sided BSDF) beside the ball, lit from
    both sides; then a half-mirror ball over a half-mirror floor at max_depth 3, whose
    mirror images of each other's mirror images count. Measured: max 0.0001/255 over 1736
    interior pixels, 0.26/255 over 1292."""
    sc = scene(
        48,
        light_model={"two_side": True},
        camera={"eye": [0.5, -3.0, -3.0], "target": [0.0, 0.0, 0.2], "fovy": 45.0},
        lights=[
            {"position": [1.0, -1.0, -2.0, 1.0], "attenuation": [0, 0, 1], "diffuse": [4, 4, 4]},
            {"position": [-1.0, 1.0, 3.0, 1.0], "attenuation": [0, 0, 1], "diffuse": [2, 2, 2]},
        ],
    )
    meshes = [quad(2.0), ball()]
    ours = render_raytrace(sc, World.of(meshes))
    where = interior(sc, meshes)
    below = RayScene(meshes)
    cam = CameraMatrices.from_camera(sc.camera, 48, 48)
    eye, d = cam.pixel_rays()
    hits = below.intersect(eye, d)
    back = (np.einsum("...j,...j->...", d, below.face_normals(hits)) > 0) & (hits.object == 0)
    assert (back & where & (ours.rgb[..., 0] > 0.1)).sum() > 200  # lit back faces compared
    assert agree(ours.rgb, render_mitsuba(sc, meshes).rgb, where) >= 0.99

    sc = scene(
        48,
        render={"max_depth": 3},
        light_model={"two_side": True},
        camera={"eye": [0.0, -4.0, 1.0], "target": [0.0, 0.0, 0.3], "fovy": 40.0},
        lights=[{"position": [1.2, -1.5, 0.7, 1.0], "attenuation": [0, 0, 1]}],
    )
    floor, orb = quad(4.0), ball(center=(0.0, 0.0, 0.7))
    half = Material(ambient=(0, 0, 0, 1), diffuse=(0.6, 0.5, 0.4, 1), reflectivity=0.5)
    world = World((WorldObject(floor, material=half), WorldObject(orb, material=half)))
    ours = render_raytrace(sc, world)
    theirs = render_mitsuba(
        sc, [MitsubaObject(floor, reflectivity=0.5), MitsubaObject(orb, reflectivity=0.5)],
        max_depth=3,
    )  # fmt: skip
    where = interior(sc, [floor, orb])
    once = render_raytrace(sc.with_overrides({"render.max_depth": 1}), world).rgb
    assert ((np.abs(ours.rgb - once).max(-1) > 2 / 255) & where).sum() > 30  # (65)
    assert agree(ours.rgb, theirs.rgb, where) >= 0.99
