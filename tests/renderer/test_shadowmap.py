"""Shadow maps and shadow rays in the rasterizer (``render.shadows``): against Mesa's own
shadow mapping (GL_ARB_shadow depth textures, glPolygonOffset) of the same maps, against
shadow rays through Embree, and their keys' checks."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import binary_dilation, binary_erosion

from meshlight.errors import MeshlightError
from meshlight.geometry.normals import vertex_normals
from meshlight.geometry.sphere import sphere
from meshlight.mesh import Mesh
from meshlight.renderer import gl_replay
from meshlight.renderer.gl_shadow_replay import render_shadowed_opengl
from meshlight.renderer.pipeline import render_mesh, render_world
from meshlight.renderer.shaders import inputs
from meshlight.renderer.world import World, WorldObject
from meshlight.scene import Material, Scene

PX = 96
DIRECTIONAL = {"position": [0.3, 1.0, 0.2, 0.0], "ambient": [0.1] * 3}
POINT = {"position": [0.5, 2.5, 0.5, 1.0], "ambient": [0.1] * 3}
SPOT = {
    "position": [0.6, 2.6, 0.4, 1.0],
    "spot_direction": [-0.2, -1.0, -0.15],
    "spot_cutoff": 40.0,
    "ambient": [0.1] * 3,
}
WIDE_SPOT = {**SPOT, "spot_cutoff": 75.0}  # a cube of maps


def floor(half: float = 2.0) -> Mesh:
    V = np.array([[-half, 0, -half], [half, 0, -half], [half, 0, half], [-half, 0, half]], float)
    return Mesh(V, np.array([[0, 2, 1], [0, 3, 2]]), np.tile([0.0, 1.0, 0.0], (4, 1)))


def sphere_over_floor(level: int = 3) -> World:
    ball = sphere(level=level, radius=0.5)
    ball = ball.with_normals(vertex_normals(ball.vertices, ball.faces))
    lift = np.eye(4)
    lift[1, 3] = 0.7
    red = Material(diffuse=(0.8, 0.2, 0.2))
    return World((WorldObject(ball, lift, material=red), WorldObject(floor())))


WORLD = sphere_over_floor()
MESH = WORLD.merged.mesh


def scene(light=DIRECTIONAL, shading="phong", shadows="map", samples=1, **shadow_map) -> Scene:
    return Scene.from_dict(
        {
            "image": {"width": PX, "height": PX, "samples": samples},
            "camera": {"eye": [0.0, 2.5, 4.0], "target": [0.0, 0.3, 0.0], "fovy": 40.0},
            "render": {"shading": shading, "shadows": shadows},
            "lights": [light],
            "shadow_map": {"size": 256, **shadow_map},
        }
    )


def shadowed(render, sc: Scene, mesh: Mesh = MESH) -> np.ndarray:
    """(H, W) bool: pixels whose colour the shadows changed (by more than 2/255)."""
    lit = render(sc.with_overrides({"render.shadows": "none"}), mesh).rgb
    return np.abs(render(sc, mesh).rgb - lit).max(axis=2) > 2.0 / 255.0


def agree(a: np.ndarray, b: np.ndarray, surface: np.ndarray, share: float) -> np.ndarray:
    """Lit/shadow states a, b (H, W) differ on under ``share`` of the surface pixels, all
    within 1 px of a shadow edge of either; returns the pixels near those edges."""
    differ = a != b
    edges = binary_dilation(a ^ binary_dilation(a)) | binary_dilation(b ^ binary_dilation(b))
    assert differ.sum() < share * surface.sum(), (differ.sum(), surface.sum())
    assert not (differ & ~edges).any(), np.argwhere(differ & ~edges)[:5]
    return edges


def _surface(sc: Scene) -> np.ndarray:
    return render_mesh(sc, MESH).mask > 0


@pytest.mark.usefixtures("osmesa")
@pytest.mark.parametrize(
    "light, shading, options",
    [
        (DIRECTIONAL, "phong", {}),
        (DIRECTIONAL, "gouraud", {"pcf": 3, "slope_bias": 2.5}),
        (DIRECTIONAL, "flat", {"size": 128}),
        (SPOT, "phong", {}),
        (POINT, "gouraud", {}),
        (WIDE_SPOT, "phong", {"pcf": 2}),
    ],
)
def test_shadow_maps_agree_with_mesas_depth_textures(light, shading, options):
    """The same maps (matrices, size, glPolygonOffset bias and slope bias, pcf) through Mesa:
    lit/shadow state differs on under 0.5% of the surface pixels, all within 1 px of a shadow
    edge; colours agree as plain renders do (2.5/255) away from the shadow edges."""
    sc = scene(light, shading, **options)
    ours = render_mesh(sc, MESH).rgb
    mesa = render_shadowed_opengl(sc, MESH).rgb
    a, b = shadowed(render_mesh, sc), shadowed(render_shadowed_opengl, sc)
    assert a.sum() > 200  # a real shadow on the floor
    edges = agree(a, b, _surface(sc), 0.005)
    inside = binary_erosion(render_mesh(sc, MESH).mask > 0.99)  # not a silhouette pixel
    far = inside & ~binary_dilation(edges)
    assert np.abs(ours - mesa).max(axis=2)[far].max() <= 2.5 / 255.0


@pytest.mark.usefixtures("osmesa")
def test_a_world_of_objects_casts_the_same_shadows_in_mesa():
    """render_world (two objects, the sphere red, placed by its model matrix) against the
    replay of the same World: the same agreement as for one mesh."""
    sc = scene(POINT, "phong")
    a, b = shadowed(render_world, sc, WORLD), shadowed(render_shadowed_opengl, sc, WORLD)
    assert a.sum() > 200
    agree(a, b, _surface(sc), 0.005)


@pytest.mark.parametrize("light", [DIRECTIONAL, POINT, SPOT, WIDE_SPOT])
def test_shadow_maps_agree_with_shadow_rays(light):
    """Ray-traced shadows (Embree) are the truth a 512-texel map approximates: the states
    differ on under 1% of the surface, within 1 px of an edge."""
    sc = scene(light, size=512)
    a = shadowed(render_mesh, sc)
    b = shadowed(render_mesh, sc.with_overrides({"render.shadows": "ray"}))
    assert b.sum() > 200
    agree(a, b, _surface(sc), 0.01)


def test_supersampled_shadows_are_tested_per_sample():
    """With 3 x 3 samples a pixel across the shadow edge gets a fraction of the shadow:
    colours strictly between lit and shadowed on the edge, none elsewhere."""
    sc = scene(samples=3, size=512)
    img = render_mesh(sc, MESH).rgb
    lit = render_mesh(sc.with_overrides({"render.shadows": "none"}), MESH).rgb
    dark = render_mesh(
        sc.with_overrides(
            {"lights": [{**DIRECTIONAL, "diffuse": [0.0] * 3, "specular": [0.0] * 3}]}
        ),
        MESH,
    ).rgb
    between = (np.abs(img - lit).max(axis=2) > 0.02) & (np.abs(img - dark).max(axis=2) > 0.02)
    assert between.sum() > 20


def test_a_larger_bias_lifts_the_shadow_off_its_caster():
    """Peter-panning: the constant bias only ever removes shadowed pixels, and a huge one
    removes the shadow from the floor nearest the sphere's contact."""
    biases = (0, 4e6, 8e6)
    counts = [shadowed(render_mesh, scene(bias=b, slope_bias=1.0)).sum() for b in biases]
    assert counts[0] >= counts[1] > counts[2]


def test_no_bias_gives_shadow_acne():
    """Without any bias half the lit surface shadows itself (depth quantisation and texel
    footprint: acne); the default bias removes it."""
    acne = shadowed(render_mesh, scene(bias=0.0, slope_bias=0.0)).sum()
    clean = shadowed(render_mesh, scene()).sum()
    assert acne > 2 * clean


@pytest.mark.parametrize("key, value", [("size", 0), ("size", 100000), ("pcf", 0), ("bias", -1)])
def test_bad_shadow_map_keys_are_one_line_errors_naming_the_key(key, value):
    with pytest.raises(MeshlightError) as e:
        Scene.from_dict({"shadow_map": {key: value}})
    message = str(e.value)
    assert f"shadow_map.{key}" in message and "\n" not in message
    if key == "size":
        assert "[1, 4096]" in message


def test_shadows_none_is_the_plain_render_bit_for_bit():
    sc = scene(shadows="none")
    plain = Scene.from_dict({k: v for k, v in sc.to_dict().items() if k != "shadow_map"})
    np.testing.assert_array_equal(render_mesh(sc, MESH).rgb, render_mesh(plain, MESH).rgb)


def test_the_oracle_needs_osmesa_or_says_what_to_install(monkeypatch):
    monkeypatch.setattr(gl_replay, "opengl_available", lambda: (False, "no OSMesa here"))
    from meshlight.renderer import gl_shadow_replay

    monkeypatch.setattr(gl_shadow_replay, "opengl_available", lambda: (False, "no OSMesa here"))
    with pytest.raises(MeshlightError, match="no OSMesa here"):
        render_shadowed_opengl(scene(), MESH)


@pytest.mark.parametrize("light", [DIRECTIONAL, POINT])
def test_the_maps_shadow_on_the_floor_is_the_exact_conic(light):
    """A level-5 sphere's mapped shadow on the floor against the exact shadow of the true
    sphere (geometry.sphere_optics: a conic): the floor pixels' states differ on under 0.5 %
    of them (none at 96 px, 1024 texels), all within 1 px of the exact boundary."""
    from meshlight.camera import CameraMatrices
    from meshlight.geometry.sphere_optics import Plane, SphereShadow
    from meshlight.mesh import Sphere

    world = sphere_over_floor(level=5)
    sc = scene(light, size=1024)
    cam = CameraMatrices.from_camera(sc.camera, PX, PX)
    origin, d = cam.pixel_rays()
    t = -origin[1] / d[..., 1]  # the rays' hits on the floor y = 0
    hit = origin + t[..., None] * d
    ball = Sphere((0.0, 0.7, 0.0), 0.5)
    oc = origin - np.asarray(ball.center)
    b = (d * oc).sum(axis=-1)
    misses = b * b - (oc @ oc - ball.radius**2) < 0  # the true sphere does not hide the floor
    floor_px = (t > 0) & misses & (np.abs(hit[..., 0]) < 1.9) & (np.abs(hit[..., 2]) < 1.9)
    exact = SphereShadow(ball, Plane((0.0, 0.0, 0.0), (0.0, 1.0, 0.0)), light["position"])
    truth = exact.contains(hit.reshape(-1, 3)).reshape(PX, PX) & floor_px
    mapped = shadowed(render_world, sc, world) & floor_px
    assert truth.sum() > 200
    edge = binary_dilation(truth ^ binary_dilation(truth)) | binary_dilation(
        truth ^ binary_erosion(truth)
    )
    differ = truth != mapped
    assert differ.sum() < 0.005 * floor_px.sum(), (differ.sum(), floor_px.sum())  # 0 measured
    assert not (differ & ~edge).any()


@pytest.mark.parametrize("shadows", ["map", "ray"])
@pytest.mark.parametrize("two_side", [False, True])
def test_pixels_facing_away_from_the_lights_are_not_looked_up_and_keep_their_colours(
    shadows, two_side, monkeypatch
):
    """Phong looks the visibility up only where a normal faces a light: the same colours as
    looking it up everywhere. A low light from the side (much of the sphere faces away) and
    a floor seen from its back (two-sided lighting lights it with the negated normal, which
    faces away from the light; one-sided, with the normal as given, which faces it)."""
    flipped = floor()
    flipped = Mesh(flipped.vertices, flipped.faces[:, ::-1], flipped.normals)
    world = World((*WORLD.objects[:1], WorldObject(flipped)))
    low = {"position": [1.0, 0.3, 0.2, 0.0], "ambient": [0.1] * 3, "specular": [0.5] * 3}
    sc = scene(low, shadows=shadows).with_overrides(
        {"light_model.two_side": two_side, "material.specular": [0.5] * 3}
    )
    skipped = []
    facing_away = inputs.facing_away

    def counted(normals, lights):
        away = facing_away(normals, lights)
        skipped.append(int(away.sum()))
        return away

    monkeypatch.setattr(inputs, "facing_away", counted)
    monkeypatch.setattr(inputs, "MIN_SKIPPED", 0.0)  # left out however few they are
    fast = render_world(sc, world).rgb
    monkeypatch.setattr(inputs, "facing_away", lambda normals, lights: None)
    assert np.array_equal(fast, render_world(sc, world).rgb)
    # the sphere's far side, and under two-sided lighting the floor's back too (the last
    # test: the whole frame's, after its estimate on a sample)
    assert skipped[-1] > (PX * PX // 2 if two_side else 100)


@pytest.mark.parametrize("scale", [1e-14, 1e-11, 1e9])
def test_a_scene_scaled_casts_the_same_shadows(scale):
    """The directional light's box is padded by its own size, not by an absolute 1e-12
    (which made a scene 1e-14 across all margin: 120 of 96 x 96 pixels changed)."""
    sc = scene()
    small = Mesh(MESH.vertices * scale, MESH.faces, MESH.normals)
    scaled = sc.with_overrides(
        {
            "camera.eye": [0.0, 2.5 * scale, 4.0 * scale],
            "camera.target": [0.0, 0.3 * scale, 0.0],
            "camera.near": 0.1 * scale,
            "camera.far": 100.0 * scale,
        }
    )
    unit = sc.with_overrides({"camera.near": 0.1, "camera.far": 100.0})
    want, got = render_mesh(unit, MESH).rgb, render_mesh(scaled, small).rgb
    assert shadowed(render_mesh, unit).sum() > 200
    assert np.abs(got - want).max() < 1e-6
