"""The Whitted ray tracer (renderer/raytrace.py) against the Phong rasterizer (the same lighting
kernel: within 1/255 wherever both cover a pixel and nothing is shadowed, mirrored or seen
through glass), hand-checked visibility, and its one-line refusals."""

from __future__ import annotations

import numpy as np
import pytest

import meshlight
from meshlight.assembly import prepare_mesh
from meshlight.camera import CameraMatrices
from meshlight.errors import MeshlightError
from meshlight.geometry.sphere import sphere
from meshlight.mesh import Mesh
from meshlight.renderer.lighting import light
from meshlight.renderer.lights import eye_space_lights
from meshlight.renderer.pipeline import render_mesh
from meshlight.renderer.raytrace import render_raytrace
from meshlight.renderer.world import World, WorldObject
from meshlight.scene import Material, Scene

LEVEL = 1.0 / 255


def floor(y: float = -1.0, half: float = 4.0) -> Mesh:
    """A square y = const facing +y: two triangles, per-vertex normals."""
    V = np.array([[-half, y, -half], [-half, y, half], [half, y, half], [half, y, -half]])
    return Mesh(V, [[0, 1, 2], [0, 2, 3]], np.tile([0.0, 1.0, 0.0], (4, 1)), name="floor")


def ball(level: int = 3, center=(0.0, 0.0, 0.0), radius: float = 1.0) -> Mesh:
    m = sphere("icosahedron", level=level, radius=radius)
    return Mesh(m.vertices + np.asarray(center), m.faces, m.vertices / radius, name="ball")


def scene(n: int = 64, samples: int = 2, **tables) -> Scene:
    base = {
        "image": {"width": n, "height": n, "samples": samples},
        "render": {"shading": "phong", "method": "raytrace"},
        "camera": {"eye": [0.0, 2.5, 5.0], "target": [0.0, -0.3, 0.0], "fovy": 40.0},
        "lights": [
            {"position": [2.0, 4.0, 3.0, 1.0], "attenuation": [1.0, 0.05, 0.02]},
            {"position": [-1.0, 0.5, 1.0, 0.0], "diffuse": [0.3, 0.2, 0.5],
             "specular": [0.2, 0.2, 0.2]},
            {"position": [0.0, 3.0, 0.5, 1.0], "spot_direction": [0.0, -1.0, -0.1],
             "spot_cutoff": 35.0, "spot_exponent": 4.0, "diffuse": [0.4, 0.4, 0.2],
             "ambient": [0.05, 0.0, 0.0]},
        ],
        "material": {"specular": [0.5, 0.5, 0.5], "shininess": 20.0},
    }  # fmt: skip
    for key, value in tables.items():
        base[key] = {**base.get(key, {}), **value} if isinstance(value, dict) else value
    return Scene.from_dict(base)


@pytest.mark.parametrize(
    "tables",
    [
        {},
        {"light_model": {"local_viewer": True}, "render": {"reflection": "phong"}},
        {"light_model": {"two_side": True}, "fog": {"mode": "exp", "density": 0.1}},
    ],
    ids=["default", "local-phong", "two-side-fog"],
)
def test_without_shadows_the_tracer_is_the_phong_rasterizer_to_one_level(tables):
    """Sphere over a floor, three kinds of light, specular: every pixel both cover wholly
    agrees within 1/255 (one world for the tracer, its merged mesh for the rasterizer)."""
    sc = scene(**tables)
    world = World.of([ball(), floor()])
    raster = render_mesh(sc, world.merged.mesh)
    traced = render_raytrace(sc, world, shadows=False)
    both = (raster.mask == 1.0) & (traced.mask == 1.0)
    assert both.sum() > 0.9 * (raster.mask > 0).sum()
    assert np.abs(raster.mask - traced.mask).mean() < 0.01  # coverage: edges only
    diff = np.abs(raster.rgb - traced.rgb)[both]
    assert diff.max() <= LEVEL, diff.max() * 255
    assert raster.rgb[both].std() > 0.05  # the picture really varies


def test_render_dispatches_on_render_method():
    sc = scene(n=32, samples=1)
    mesh = prepare_mesh(sc)
    traced = meshlight.render(sc, mesh)
    assert {"build", "trace", "shade"} <= set(traced.timings)
    np.testing.assert_array_equal(traced.rgb, render_raytrace(sc, World.of(mesh)).rgb)
    raster = meshlight.render(sc.with_overrides({"render.method": "raster"}), mesh)
    assert "rasterize" in raster.timings


def _shadow_from_above():
    """(scene, world): a ball over the floor seen from above at 48 x 48, a point light
    with an ambient term beside it, no specular highlight."""
    sc = scene(
        n=48,
        samples=1,
        camera={"eye": [0.0, 6.0, 0.0], "target": [0.0, -1.0, 0.0], "up": [0, 0, -1],
                "fovy": 50.0},
        lights=[{"position": [3.0, 5.0, 0.0, 1.0], "ambient": [0.1, 0.05, 0.0]}],
        material={"specular": [0, 0, 0]},
    )  # fmt: skip
    return sc, World.of([ball(level=3, center=(0.0, 1.0, 0.0), radius=0.5), floor()])


def test_a_shadowed_light_gives_only_its_ambient_term():
    """The floor in the sphere's shadow, seen from above, is lit by the light model's
    ambient and the light's ambient term only: the kernel with a visibility of 0."""
    sc, world = _shadow_from_above()
    traced = render_raytrace(sc, world)
    lit = render_raytrace(sc, world, shadows=False)
    eye = eye_space_lights(sc.lights, np.eye(4))
    dark = light(
        np.array([[0.0, -1.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]), eye, sc.material,
        sc.light_model, visibility=np.zeros((1, 1)),
    )  # fmt: skip
    ambient = np.asarray(sc.material.ambient[:3]) * (
        np.asarray(sc.light_model.ambient[:3]) + np.array([0.1, 0.05, 0.0])
    )
    np.testing.assert_allclose(dark[0], ambient, atol=1e-12)
    # the shadow's centre: the line from the light through the ball's centre meets the
    # floor at (-1.5, -1, 0)
    cam = CameraMatrices.from_camera(sc.camera, 48, 48)
    x, y, _ = cam.clip_to_window(cam.eye_to_clip(cam.to_eye(np.array([[-1.5, -1.0, 0.0]]))))[0]
    r, c = int(y), int(x)
    np.testing.assert_allclose(traced.rgb[r, c], ambient, atol=1e-6)
    assert (lit.rgb[r, c] > ambient + 0.1).all()
    # nothing but the shadow changed: the pixels that differ lie about its centre
    rows, cols = np.nonzero(np.abs(traced.rgb - lit.rgb).max(-1) > 1e-9)
    assert len(rows) > 20 and np.hypot(rows + 0.5 - y, cols + 0.5 - x).max() < 9


def test_a_scene_scaled_by_a_power_of_two_casts_the_same_shadow():
    """The ball's shadow on the floor, the whole scene scaled by 2^-10 (millimetres for
    metres), 2^-20 or 2^44: the same image bit for bit. The shadow rays' offset was at
    least 1e-4 world units (a tenth of a millimetre ball: its shadow lost pixels, at 2^-20
    all of them), and Embree's float32 intersection fails beyond about 2^42 (``raycast``
    scales such scenes by a power of two)."""
    images = []
    for k in (0, -10, -20, 44):
        s = 2.0**k
        sc = scene(
            n=48,
            samples=1,
            camera={"eye": [0.0, 6.0 * s, 0.0], "target": [0.0, -s, 0.0], "up": [0, 0, -1],
                    "fovy": 50.0, "near": 0.1 * s, "far": 100.0 * s},
            lights=[{"position": [3.0 * s, 5.0 * s, 0.0, 1.0], "ambient": [0.1, 0.05, 0.0]}],
            material={"specular": [0, 0, 0]},
        )  # fmt: skip
        world = World.of([ball(3, (0.0, s, 0.0), 0.5 * s), floor(-s, 4.0 * s)])
        images.append(render_raytrace(sc, world).rgb)
        if k == 0:
            lit = render_raytrace(sc, world, shadows=False).rgb
            assert (np.abs(images[0] - lit).max(-1) > 0.1).sum() > 80  # (a shadow to see)
    for im in images[1:]:
        assert np.array_equal(im, images[0])


def test_a_telephoto_view_from_far_away_keeps_the_shadow():
    """The ball's shadow seen from 1e5 away through a 0.004 degree lens (the framing of
    ``_shadow_from_above``): the shadow rays' offset grew
    with the eye's distance (1e-4 of it: 10 units, the ball 1.5 above the floor), so every
    shadow ray started past the ball and the shadow was gone. Embree's rays from that far
    start near the scene: the eye counts only so far, and the shadow is the near view's."""
    near, world = _shadow_from_above()
    d = 1e5
    fovy = float(np.degrees(2 * np.arctan(7.0 * np.tan(np.radians(25.0)) / (d + 1.0))))
    far = near.with_overrides(
        {
            "camera": {
                "eye": [0.0, d, 0.0],
                "target": [0.0, -1.0, 0.0],
                "up": [0, 0, -1],
                "fovy": fovy,
                "near": d / 2,
                "far": 2 * d,
            }
        }  # fmt: skip
    )
    ambient = np.asarray(near.material.ambient[:3]) * (
        np.asarray(near.light_model.ambient[:3]) + np.array([0.1, 0.05, 0.0])
    )
    shadows = []
    for sc in (near, far):
        traced, lit = render_raytrace(sc, world), render_raytrace(sc, world, shadows=False)
        cam = CameraMatrices.from_camera(sc.camera, 48, 48)
        x, y, _ = cam.clip_to_window(cam.eye_to_clip(cam.to_eye(np.array([[-1.5, -1.0, 0.0]]))))[0]
        np.testing.assert_allclose(traced.rgb[int(y), int(x)], ambient, atol=1e-6)
        shadows.append(int((np.abs(traced.rgb - lit.rgb).max(-1) > 0.1).sum()))
    assert shadows[0] > 20 and abs(shadows[1] - shadows[0]) <= 0.2 * shadows[0]


@pytest.mark.parametrize(
    ("tables", "match"),
    [
        ({"material": {"ior": 0.0}}, r"material\.ior: must lie in \(0, 1000\], got 0"),
        ({"material": {"ior": -1.5}}, r"material\.ior: must lie in"),
        (
            {"material": {"reflectivity": 0.7, "transparency": 0.5}},
            r"material\.transparency: reflectivity \+ transparency must be at most 1",
        ),
        ({"render": {"max_depth": 17}}, r"render\.max_depth: must lie in \[0, 16\], got 17"),
        # (it was ignored: shadow rays were cast instead of the shadow maps asked for)
        ({"render": {"shadows": "map"}}, r'render\.shadows: is "map", the rasterizer\'s'),
        ({"render": {"shading": "gouraud"}}, r'render\.shading: is "gouraud"; the ray tracer'),
        ({"render": {"method": "path"}}, r'render\.method: must be one of "raster" \| "raytrace"'),
    ],
)
def test_bad_ray_tracing_keys_are_one_line_errors_naming_the_key(tables, match):
    with pytest.raises(MeshlightError, match=match) as err:
        scene(n=8, **tables)
    assert "\n" not in str(err.value)


def test_the_tracer_needs_a_world_and_phong():
    sc = scene(n=8)
    with pytest.raises(MeshlightError, match="world must be a World"):
        render_raytrace(sc, ball())
    raster = sc.with_overrides({"render.method": "raster", "render.shading": "flat"})
    with pytest.raises(MeshlightError, match="render.shading"):
        render_raytrace(raster, World.of(ball()))


def test_objects_keep_their_own_materials():
    sc = scene(n=32, samples=1, lights=[], light_model={"ambient": [1, 1, 1]})
    red = Material(ambient=(1, 0, 0, 1), diffuse=(0, 0, 0, 1))
    world = World((WorldObject(ball(level=2), material=red), WorldObject(floor())))
    im = render_raytrace(sc, world)
    centre = im.rgb[16, 16]  # the ball
    np.testing.assert_allclose(centre, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(im.rgb[31, 16], [0.2, 0.2, 0.2])  # the floor: the scene's


# ---- glass: Snell's law and total internal reflection ---------------------------------------


def plane(y: float, half: float = 50.0, up: bool = True, name: str = "plane") -> Mesh:
    """A square y = const facing +y (or -y), 2 triangles."""
    V = np.array([[-half, y, -half], [-half, y, half], [half, y, half], [half, y, -half]])
    F = [[0, 1, 2], [0, 2, 3]] if up else [[0, 2, 1], [0, 3, 2]]
    return Mesh(V, F, np.tile([0.0, 1.0 if up else -1.0, 0.0], (4, 1)), name=name)


def glowing(rgb) -> Material:
    return Material(ambient=(0, 0, 0, 1), diffuse=(0, 0, 0, 1), emission=(*rgb, 1.0))


GLASS = Material(ambient=(0, 0, 0, 1), diffuse=(0, 0, 0, 1), transparency=1.0, ior=1.5)


def glass_scene(eye, target, n: int = 48) -> Scene:
    return Scene.from_dict(
        {
            "image": {"width": n, "height": n},
            "render": {"shading": "phong", "method": "raytrace", "max_depth": 3},
            "camera": {"eye": eye, "target": target, "fovy": 60.0},
            "lights": [],
        }
    )


def snell(d: np.ndarray, n: np.ndarray, eta: float):
    """Refracted unit directions (k, 3) of unit d through unit normal n facing the ray, n1/n2
    = eta, and where total internal reflection happens (k,)."""
    c = -(d * n).sum(-1)
    sin2 = eta**2 * (1 - c**2)
    tir = sin2 > 1
    t = eta * d + (eta * c - np.sqrt(np.maximum(1 - sin2, 0)))[..., None] * n
    return t, tir


def test_refraction_into_glass_follows_snells_law():
    """Looking down through the glass surface y = 0 (index 1.5 below it) at a floor y = -1
    whose half x < 1 glows red, x >= 1 green: each pixel shows the colour where the ray,
    bent by Snell's law at y = 0, meets the floor (pixels 0.02 units from the seam aside)."""
    sc = glass_scene([0.0, 2.0, 3.0], [0.0, -1.0, 0.0])
    V = np.array([[-50.0, -1.0, -50.0], [-50.0, -1.0, 50.0], [1.0, -1.0, 50.0], [1.0, -1.0, -50.0]])
    red = Mesh(V, [[0, 1, 2], [0, 2, 3]], np.tile([0.0, 1.0, 0.0], (4, 1)), name="red")
    green = Mesh(V + [51.0, 0, 0], [[0, 1, 2], [0, 2, 3]], red.normals, name="green")
    world = World(
        (
            WorldObject(plane(0.0), material=GLASS),
            WorldObject(red, material=glowing((1.0, 0.0, 0.0))),
            WorldObject(green, material=glowing((0.0, 1.0, 0.0))),
        )
    )
    im = render_raytrace(sc, world)
    cam = CameraMatrices.from_camera(sc.camera, 48, 48)
    eye, d = cam.pixel_rays()
    at = eye + (-eye[1] / d[..., 1])[..., None] * d  # where each ray meets the glass
    bent, tir = snell(d, np.array([0.0, 1.0, 0.0]), 1 / 1.5)
    assert not tir.any()
    floor_x = at[..., 0] + bent[..., 0] * (-1.0 / bent[..., 1])
    straight_x = at[..., 0] + d[..., 0] * (-1.0 / d[..., 1])
    clear = np.abs(floor_x - 1.0) > 0.02
    np.testing.assert_array_equal(im.rgb[..., 0][clear] > 0.5, floor_x[clear] < 1.0)
    np.testing.assert_array_equal(im.rgb[..., 1][clear] > 0.5, floor_x[clear] >= 1.0)
    # bending matters here: unbent rays would show the other colour on many pixels
    assert ((straight_x < 1.0) != (floor_x < 1.0)).sum() > 30


def test_total_internal_reflection_past_the_critical_angle():
    """Under the glass surface y = 0 (glass below it, index 1.5), looking up: a ray meeting
    the surface closer to its normal than asin(1 / 1.5) = 41.8 degrees leaves for the green
    sky (y = 1, facing down); beyond, it is totally reflected down to the red floor
    (y = -2). The share of a refracted ray that total internal reflection sends along the
    mirror ray is all of it (transparency 1)."""
    sc = glass_scene([0.0, -0.5, 0.0], [0.0, 0.0, -1.0], n=64)
    sc = sc.with_overrides({"camera.fovy": 90.0})
    world = World(
        (
            WorldObject(plane(0.0), material=GLASS),  # seen from below: a back face, leaving
            WorldObject(plane(1.0, up=False, name="sky"), material=glowing((0.0, 1.0, 0.0))),
            WorldObject(plane(-2.0, name="floor"), material=glowing((1.0, 0.0, 0.0))),
        )
    )
    im = render_raytrace(sc, world)
    cam = CameraMatrices.from_camera(sc.camera, 64, 64)
    _, d = cam.pixel_rays()
    up = d[..., 1] > 0
    cos_i = d[..., 1]  # the angle with the surface's normal
    critical = np.cos(np.arcsin(1 / 1.5))
    passes = up & (cos_i > critical + 0.01)
    reflected = up & (cos_i < critical - 0.01) & (cos_i > 0.3)  # (0.3: within the planes)
    assert passes.sum() > 50 and reflected.sum() > 50
    np.testing.assert_allclose(im.rgb[passes], np.broadcast_to([0, 1, 0], im.rgb[passes].shape))
    np.testing.assert_allclose(
        im.rgb[reflected], np.broadcast_to([1, 0, 0], im.rgb[reflected].shape)
    )


def test_glass_of_index_one_is_invisible():
    """transparency 1 and ior 1: the ray goes straight on; the image is the one without the
    glass, to within the ray offset's shift of the hit points (measured 0.46/255 at most)."""
    sc = scene(n=48, samples=1, material={"specular": [0, 0, 0]})
    window = Mesh(
        np.array([[-2.0, -0.5, 1.5], [2.0, -0.5, 1.5], [2.0, 2.0, 1.5], [-2.0, 2.0, 1.5]]),
        [[0, 1, 2], [0, 2, 3]],
        np.tile([0.0, 0.0, 1.0], (4, 1)),
        name="window",
    )
    clear = Material(transparency=1.0, ior=1.0)
    with_glass = World(
        (WorldObject(ball()), WorldObject(floor()), WorldObject(window, material=clear))
    )
    without = World.of([ball(), floor()])
    a = render_raytrace(sc, with_glass, shadows=False).rgb
    b = render_raytrace(sc, without, shadows=False).rgb
    assert np.abs(a - b).max() < LEVEL


def test_wavefronts_shaded_in_threaded_chunks_are_bit_identical(monkeypatch):
    """Big wavefronts are shaded in chunks on threads: the same image, bit for bit (mirror,
    glass and area-light rays included: jitter is drawn for the whole wavefront)."""
    from meshlight.renderer import raytrace

    lamp = {"position": [1.0, 3.0, 2.0, 1.0], "attenuation": [0, 0, 1], "diffuse": [3, 3, 3],
            "area": {"normal": [0, -1, 0], "up": [0, 0, 1], "samples": 4}}  # fmt: skip
    sc = scene(n=32, samples=2, lights=[lamp])
    shiny = Material(reflectivity=0.3, transparency=0.2, ior=1.3)
    world = World((WorldObject(ball(level=2), material=shiny), WorldObject(floor())))
    one = render_raytrace(sc, world, seed=5)
    monkeypatch.setattr(raytrace, "_HIT_CHUNK", 100)
    monkeypatch.setattr(raytrace, "_THREADS", 3)
    chunked = render_raytrace(sc, world, seed=5)
    assert np.array_equal(one.rgb, chunked.rgb) and np.array_equal(one.mask, chunked.mask)


@pytest.mark.parametrize(
    ("mode", "face", "two_side"),
    [("ambient_and_diffuse", "front_and_back", False), ("diffuse", "front", True),
     ("specular", "front_and_back", False), ("emission", "back", True)],
)  # fmt: skip
def test_vertex_colours_through_color_material_are_the_rasterizers(mode, face, two_side):
    """GL_COLOR_MATERIAL: the vertex colours interpolated at the hits replace the material
    terms the mode names, as the Phong rasterizer does per pixel (within 1/255)."""
    sc = scene(color_material={"mode": mode, "face": face}, light_model={"two_side": two_side})
    b, f = ball(), floor()
    coloured = [
        Mesh(m.vertices, m.faces, m.normals, colors=0.5 + 0.5 * np.cos(3 * m.vertices), name=m.name)
        for m in (b, f)
    ]
    world = World.of(coloured)
    raster = render_mesh(sc, world.merged.mesh)
    traced = render_raytrace(sc, world, shadows=False)
    both = (raster.mask == 1.0) & (traced.mask == 1.0)
    assert np.abs(raster.rgb - traced.rgb)[both].max() <= LEVEL
    plain = render_raytrace(sc.replace(color_material=None), World.of([b, f]), shadows=False)
    if face != "back":
        assert np.abs(plain.rgb - traced.rgb)[both].max() > 0.05  # the colours show


def test_color_material_needs_vertex_colours():
    with pytest.raises(MeshlightError, match="color_material: needs vertex colours"):
        render_raytrace(scene(n=8, color_material={}), World.of([ball(), floor()]))
