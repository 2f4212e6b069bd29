"""The GL lighting equation, term by term against hand-computed values and a scalar oracle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from meshlight.camera import look_at
from meshlight.errors import MeshlightError
from meshlight.renderer.fog import apply_fog
from meshlight.renderer.lighting import light
from meshlight.renderer.lights import (
    LIGHT_KINDS,
    Surface,
    eye_space_lights,
    light_kind,
)
from meshlight.scene import GL_DEFAULT_LIGHT, Light, LightModel, Material

BLACK = (0.0, 0.0, 0.0)
NO_AMBIENT = LightModel(ambient=BLACK)
I4 = np.eye(4)


def unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def shade(points, normals, lights, material=None, model=None, view=I4, **kw):
    pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
    nrm = np.atleast_2d(unit(normals))
    return light(
        pts,
        nrm,
        eye_space_lights(lights, view),
        material or Material(),
        model or LightModel(),
        **kw,
    )


def test_default_state_gives_0_04_plus_0_8_nz():
    rng = np.random.default_rng(1)
    n = unit(rng.normal(size=(500, 3)))
    p = rng.normal(size=(500, 3)) - (0, 0, 5)
    c = shade(p, n, [GL_DEFAULT_LIGHT])
    expected = 0.04 + 0.8 * np.maximum(n[:, 2], 0.0)
    np.testing.assert_allclose(c, np.repeat(expected[:, None], 3, axis=1), rtol=0, atol=1e-12)


def test_emission_alone():
    m = Material(emission=(0.1, 0.2, 0.3), ambient=BLACK)
    np.testing.assert_allclose(shade([0, 0, -1], [0, 0, 1], [], m), [[0.1, 0.2, 0.3]])


def test_light_model_ambient_times_material_ambient():
    m = Material(ambient=(0.5, 0.25, 1.0))
    c = shade([0, 0, -1], [0, 0, -1], [], m, LightModel(ambient=(0.2, 0.4, 0.6)))
    np.testing.assert_allclose(c, [[0.1, 0.1, 0.6]], atol=1e-15)


def test_per_light_ambient_ignores_the_normal():
    li = Light(ambient=(0.3, 0.3, 0.3), diffuse=BLACK, specular=BLACK)
    c = shade([[0, 0, -1]] * 2, [[0, 0, 1], [0, 0, -1]], [li], model=NO_AMBIENT)
    np.testing.assert_allclose(c, 0.06, atol=1e-15)


def test_diffuse_is_lambert_with_clamp():
    li = Light(diffuse=(1.0, 0.5, 0.25))
    normals = [[0, math.sin(math.pi / 3), 0.5], [0, 0, -1]]  # n . l = 0.5, then -1
    c = shade([[0, 0, -1]] * 2, normals, [li], Material(ambient=BLACK))
    np.testing.assert_allclose(c, [[0.4, 0.2, 0.1], [0, 0, 0]], atol=1e-15)


def test_lecture_per_channel_product():
    li = Light(diffuse=(1.0, 0.5, 0.5), specular=BLACK)
    m = Material(ambient=BLACK, diffuse=(0.0, 1.0, 0.5))
    np.testing.assert_allclose(shade([0, 0, -1], [0, 0, 1], [li], m), [[0.0, 0.5, 0.25]])


SPEC_ONLY = Material(ambient=BLACK, diffuse=BLACK, specular=(1.0, 1.0, 1.0), shininess=8.0)


def test_specular_needs_n_dot_l_positive():
    li = Light(position=(1.0, 0.0, 0.0, 0.0))  # l = +x, v = +z, h = (1, 0, 1)/sqrt2
    away, toward = unit([-0.1, 0, 1]), unit([0.1, 0, 1])
    assert away @ unit([1, 0, 1]) > 0  # n . h > 0 although n . l < 0
    c = shade([[0, 0, -1]] * 2, [away, toward], [li], SPEC_ONLY, NO_AMBIENT)
    assert c[0].tolist() == [0.0, 0.0, 0.0]
    np.testing.assert_allclose(c[1], (toward @ unit([1, 0, 1])) ** 8, rtol=1e-12)


def test_shininess_zero_gives_exactly_one_where_lit():
    li = Light(position=(1.0, 0.0, 0.0, 0.0))
    m = Material(ambient=BLACK, diffuse=BLACK, specular=(0.5, 0.5, 0.5), shininess=0.0)
    # n . l = 0.707 > 0 but n . h = 0 exactly: 0^0 counts as 1; n . l < 0: 0
    normals = [unit([1, 0, -1]), unit([-1, 0, 1])]
    c = shade([[0, 0, -1]] * 2, normals, [li], m, NO_AMBIENT)
    assert c.tolist() == [[0.5, 0.5, 0.5], [0.0, 0.0, 0.0]]


def test_attenuation_constant_linear_quadratic():
    li = Light(
        position=(0.0, 0.0, 5.0, 1.0),
        ambient=(0.35, 0.35, 0.35),
        attenuation=(1.0, 0.5, 0.25),
        specular=BLACK,
    )
    c = shade([0, 0, 1], [0, 0, 1], [li])  # d = 4: 1 / (1 + 2 + 4) = 1/7
    np.testing.assert_allclose(c, 0.04 + (0.2 * 0.35 + 0.8) / 7, rtol=1e-14)
    directional = Light(position=(0.0, 0.0, 5.0, 0.0), attenuation=(1.0, 0.5, 0.25))
    np.testing.assert_allclose(shade([0, 0, 1], [0, 0, 1], [directional]), 0.84, rtol=1e-14)


def test_spot_inside_outside_and_exponent():
    li = Light(
        position=(0.0, 0.0, 0.0, 1.0),
        spot_direction=(0.0, 0.0, -2.0),
        spot_cutoff=30.0,
        spot_exponent=2.0,
        ambient=(0.5, 0.5, 0.5),
        specular=BLACK,
    )
    inside, outside = math.radians(20), math.radians(40)
    pts = np.array([[math.tan(inside), 0, -1], [math.tan(outside), 0, -1]])
    c = shade(pts, -pts, [li])  # normals face the light: n . l = 1
    spot = math.cos(inside) ** 2
    np.testing.assert_allclose(c[0], 0.04 + spot * (0.2 * 0.5 + 0.8), rtol=1e-13)
    np.testing.assert_allclose(c[1], 0.04, rtol=1e-13)  # not even its ambient outside the cone


def test_local_versus_infinite_viewer():
    li = Light(position=(0.0, 0.0, 1.0, 0.0))
    p, n = [1.0, 0.0, -2.0], [0.0, 0.0, 1.0]
    infinite = shade(p, n, [li], SPEC_ONLY, NO_AMBIENT)
    np.testing.assert_allclose(infinite, 1.0)  # h = l = n
    local = shade(p, n, [li], SPEC_ONLY, LightModel(ambient=BLACK, local_viewer=True))
    v = unit([-1.0, 0.0, 2.0])
    h = unit(v + [0, 0, 1])
    np.testing.assert_allclose(local, h[2] ** 8, rtol=1e-12)
    assert local[0, 0] < 0.9


def test_phong_mirror_versus_blinn_half_vector():
    li = Light(position=(1.0, 0.0, 1.0, 0.0))  # 45 degrees off the normal and the viewer
    m = Material(ambient=BLACK, diffuse=BLACK, specular=(1, 1, 1), shininess=4.0)
    blinn = shade([0, 0, -3], [0, 0, 1], [li], m, NO_AMBIENT)
    phong = shade([0, 0, -3], [0, 0, 1], [li], m, NO_AMBIENT, reflection="phong")
    np.testing.assert_allclose(blinn, math.cos(math.radians(22.5)) ** 4, rtol=1e-13)
    np.testing.assert_allclose(phong, 0.25, rtol=1e-13)  # r . v = cos 45


def test_colours_are_clamped():
    li = Light(diffuse=(5.0, 0.5, 5.0))
    c = shade([[0, 0, -1]] * 2, [[0, 0, 1], [0, 0, -1]], [li], Material(ambient=(9.0, 0, 0)))
    assert c.tolist()[0] == [1.0, 0.4, 1.0] and c[1, 0] == 1.0


def test_three_coloured_lights_add_per_channel():
    dirs = [unit([-1, 0, 1]), unit([1, 0, 1]), unit([0, 1, 1])]
    colours = [(1, 0, 0), (0, 1, 0), (0, 0, 1)]
    lights = [
        Light(position=(*d, 0.0), diffuse=c, specular=BLACK)
        for d, c in zip(dirs, colours, strict=True)
    ]
    n = unit([0.2, -0.1, 1])
    c = shade([0, 0, -1], n, lights, Material(ambient=BLACK, diffuse=(1, 1, 1)))
    np.testing.assert_allclose(c[0], [max(n @ d, 0) for d in dirs], rtol=1e-13)


def test_world_lights_follow_the_view_eye_lights_do_not():
    view = look_at([3.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0])  # eye +z = world +x
    world = Light(space="world", position=(1.0, 0.0, 0.0, 0.0))
    eye = Light(space="eye", position=(1.0, 0.0, 0.0, 0.0))
    spot = Light(
        space="world", position=(3.0, 0.0, 0.0, 1.0), spot_direction=(-1, 0, 0), spot_cutoff=10
    )
    el = eye_space_lights([world, eye, spot], view)
    np.testing.assert_allclose(el.position[0], [0, 0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(el.position[1], [1, 0, 0, 0])
    np.testing.assert_allclose(el.position[2], [0, 0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(el.spot_direction[2], [0, 0, -1], atol=1e-15)
    np.testing.assert_allclose(el.spot_cos_cutoff, [-1, -1, math.cos(math.radians(10))])
    assert [li.kind for li in el] == ["directional", "directional", "spot"]
    # the same world light lights an eye-space normal (0, 0, 1) fully
    np.testing.assert_allclose(shade([0, 0, -3], [0, 0, 1], [world], view=view), 0.84)
    np.testing.assert_allclose(shade([0, 0, -3], [0, 0, 1], [eye], view=view), 0.04)


def test_float32_in_float32_out():
    rng = np.random.default_rng(2)
    p = (rng.normal(size=(200, 3)) - (0, 0, 4)).astype(np.float32)
    n = unit(rng.normal(size=(200, 3))).astype(np.float32)
    lights = eye_space_lights(
        [Light(position=(1, 2, 3, 1), attenuation=(1, 0.1, 0.01)), Light(position=(0, 1, 1, 0))],
        I4,
    )
    m = Material(specular=(1, 1, 1), shininess=20)
    lm = LightModel(local_viewer=True)
    c32 = light(p, n, lights, m, lm)
    c64 = light(p.astype(np.float64), n.astype(np.float64), lights, m, lm)
    assert c32.dtype == np.float32 and c64.dtype == np.float64
    np.testing.assert_allclose(c32, c64, atol=2e-5)


def oracle(p, n, lights, m, lm, reflection):
    """The equation, one point and one light at a time, straight from gl-lighting.md."""
    a_m, d_m, s_m, e_m = (np.array(c[:3]) for c in (m.ambient, m.diffuse, m.specular, m.emission))
    c = e_m + a_m * np.array(lm.ambient[:3])
    v = unit(-p) if lm.local_viewer else np.array([0.0, 0.0, 1.0])
    for li in lights:
        pos = np.array(li.position)
        if pos[3] == 0:
            ldir, att = unit(pos[:3]), 1.0
        else:
            d = np.linalg.norm(pos[:3] - p)
            ldir = (pos[:3] - p) / d
            k0, k1, k2 = li.attenuation
            att = 1.0 / (k0 + k1 * d + k2 * d * d)
        spot = 1.0
        if li.spot_cutoff != 180:
            cs = -ldir @ unit(li.spot_direction)
            spot = cs**li.spot_exponent if cs >= math.cos(math.radians(li.spot_cutoff)) else 0.0
        ndl = n @ ldir
        if reflection == "phong":
            base = (2 * ndl * n - ldir) @ v
        else:
            base = n @ unit(ldir + v)
        f = 1.0 if ndl > 0 else 0.0
        spec = f * (max(base, 0.0) ** m.shininess if m.shininess else 1.0)
        c = c + att * spot * (
            a_m * np.array(li.ambient[:3])
            + max(ndl, 0.0) * d_m * np.array(li.diffuse[:3])
            + spec * s_m * np.array(li.specular[:3])
        )
    return np.clip(c, 0.0, 1.0)


@pytest.mark.parametrize("reflection", ["blinn-phong", "phong"])
@pytest.mark.parametrize("local_viewer", [False, True])
@pytest.mark.parametrize("shininess", [0.0, 1.0, 37.5])
def test_matches_the_scalar_oracle(reflection, local_viewer, shininess):
    rng = np.random.default_rng(3)
    p = rng.uniform(-1, 1, size=(40, 3)) - (0, 0, 3)
    n = unit(rng.normal(size=(40, 3)))
    lights = [
        Light(position=(-1, 1, 1, 0), ambient=(0.1, 0.0, 0.05), diffuse=(0.4, 0.5, 0.6)),
        Light(
            position=(0.5, 0.5, 0.0, 1.0),
            spot_direction=(0, -0.2, -1),
            spot_cutoff=60,
            spot_exponent=3,
            attenuation=(0.5, 0.3, 0.1),
            diffuse=(0.9, 0.2, 0.2),
            specular=(0.3, 0.3, 0.9),
        ),
        Light(position=(0, -2, -1, 1), diffuse=(0.2, 0.7, 0.2), specular=(0.5, 0.5, 0.5)),
    ]
    m = Material(specular=(0.7, 0.6, 0.5), emission=(0.01, 0.02, 0.0), shininess=shininess)
    lm = LightModel(ambient=(0.1, 0.2, 0.3), local_viewer=local_viewer)
    got = light(p, n, eye_space_lights(lights, I4), m, lm, reflection=reflection)
    want = np.array([oracle(p[i], n[i], lights, m, lm, reflection) for i in range(len(p))])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert 0.0 < got.min() and got.max() <= 1.0


def test_bad_inputs_are_errors():
    lights = eye_space_lights([GL_DEFAULT_LIGHT], I4)
    with pytest.raises(MeshlightError, match="reflection"):
        light(np.zeros((1, 3)), np.ones((1, 3)), lights, Material(), LightModel(), "gouraud")
    with pytest.raises(MeshlightError, match=r"\(k, 3\)"):
        light(np.zeros((2, 3)), np.ones((1, 3)), lights, Material(), LightModel())
    with pytest.raises(MeshlightError, match="NaN"):
        light(np.full((1, 3), np.nan), np.ones((1, 3)), lights, Material(), LightModel())
    with pytest.raises(MeshlightError, match="view"):
        eye_space_lights([GL_DEFAULT_LIGHT], np.eye(3))


# -- the peer: Mesa's fixed-function lighting ---------------------------------------------------


def _vertex_pixel_grid(cam, depth, step=4):
    """World vertices projecting exactly onto pixel centres (every step-th pixel).

    depth: (n,) |z_eye| of the vertices, row by row."""
    rows, cols = np.meshgrid(np.arange(0, cam.height, step), np.arange(0, cam.width, step))
    rows, cols = rows.T.ravel(), cols.T.ravel()
    x_ndc = (cols + 0.5) / cam.width * 2 - 1
    y_ndc = 1 - (rows + 0.5) / cam.height * 2
    p_eye = np.stack(
        [
            x_ndc / cam.projection[0, 0] * depth,
            y_ndc / cam.projection[1, 1] * depth,
            -depth + 0 * x_ndc,
        ],
        axis=1,
    )
    R, t = cam.view[:3, :3], cam.view[:3, 3]
    world = (p_eye - t) @ R  # the inverse of the rigid view
    n_side = cam.width // step
    i = np.arange(n_side - 1)
    a = (i[:, None] * n_side + i[None, :]).ravel()
    faces = np.concatenate(
        [np.stack([a, a + n_side, a + 1], 1), np.stack([a + 1, a + n_side, a + n_side + 1], 1)]
    )
    interior = (rows > 0) & (cols > 0) & (rows < rows.max()) & (cols < cols.max())
    return world, p_eye, faces, rows, cols, interior


@pytest.mark.parametrize(
    ("local_viewer", "fog"),
    [(False, None), (True, None), (False, "linear"), (True, "exp"), (False, "exp2")],
)
@pytest.mark.usefixtures("osmesa")
def test_vertex_colours_agree_with_mesa_fixed_function(local_viewer, fog):
    from meshlight.camera import CameraMatrices
    from meshlight.mesh import Mesh
    from meshlight.renderer import gl_replay
    from meshlight.scene import Scene

    fog_table = {"fog": {"mode": fog, "start": 3.5, "end": 6.0, "density": 0.2}} if fog else {}
    scene = Scene.from_dict(
        {
            **fog_table,
            "camera": {"eye": [1.0, 0.5, 4.0], "target": [0.2, 0.0, 0.0]},
            "image": {"width": 64, "height": 64},
            "render": {"shading": "gouraud", "cull_backfaces": False},
            "light_model": {"ambient": [0.1, 0.15, 0.2], "local_viewer": local_viewer},
            "material": {"specular": [0.8, 0.7, 0.6], "shininess": 12.0, "emission": [0.02, 0, 0]},
            "lights": [
                {"position": [-1, 1, 2, 0], "diffuse": [0.6, 0.5, 0.4]},
                {
                    "position": [0.5, 1.0, 2.0, 1.0],
                    "spot_direction": [-0.3, -0.5, -1.0],
                    "spot_cutoff": 22.0,  # about a third of the grid is outside
                    "spot_exponent": 6.0,
                    "attenuation": [0.6, 0.2, 0.05],
                    "ambient": [0.1, 0.1, 0.1],
                    "diffuse": [0.3, 0.6, 0.9],
                    "specular": [0.5, 0.5, 0.5],
                },
                {"space": "eye", "position": [0, 0, 0, 1], "diffuse": [0.3, 0.1, 0.1]},
            ],
        }
    )
    cam = CameraMatrices.from_camera(scene.camera, scene.image.width, scene.image.height)
    rng = np.random.default_rng(7)
    depth = rng.uniform(3.0, 6.0, size=(cam.width // 4) ** 2)
    world, p_eye, faces, rows, cols, interior = _vertex_pixel_grid(cam, depth)
    n_world = unit(rng.normal(size=world.shape) + (0, 0, 1.2))  # mostly towards the eye
    with gl_replay.OpenGLRenderer(scene, Mesh(world, faces, n_world)) as r:
        assert r.path == "fixed-function"
        rgba = r.draw()[rows, cols]
    ours = light(
        p_eye,
        n_world @ cam.view[:3, :3].T,
        eye_space_lights(scene.lights, cam.view),
        scene.material,
        scene.light_model,
    )
    ours = apply_fog(ours, depth, scene.fog)  # Mesa fogs per fragment: at a vertex, by its z
    assert (rgba[interior, 3] == 255).all()
    diff = np.abs(rgba[interior, :3] / 255.0 - ours[interior])
    assert diff.max() <= 1.0 / 255, diff.max() * 255  # 8-bit rounding is half a level
    assert ours[interior].std() > 0.05  # the colours really vary over the grid


def test_every_scene_light_has_a_kind_and_each_kind_reaches_points_as_opengl_says():
    """One function per kind of light (lights.py), one Incidence each: n . l, the direction
    to the light, and the attenuation x spot factor, hand-computed here."""
    assert set(LIGHT_KINDS) == {"directional", "point", "spot", "area"}  # area: test_area_lights
    sun = Light(position=(0.0, 3.0, 4.0, 0.0), attenuation=(1.0, 0.5, 0.25))
    bulb = Light(position=(0.0, 0.0, 3.0, 1.0), attenuation=(1.0, 0.5, 0.25))
    spot = Light(
        position=(0.0, 0.0, 3.0, 1.0), spot_direction=(0.0, 0.0, -1.0), spot_cutoff=30.0,
        spot_exponent=2.0,
    )  # fmt: skip
    lights = eye_space_lights([sun, bulb, spot], I4)
    assert lights.kind == ("directional", "point", "spot") and lights.use_points
    assert not eye_space_lights([sun], I4).use_points  # the normals alone decide
    # two points on z = 1 facing +z: below the lights, and 2 units to the side
    surface = Surface(np.array([[0.0, 0.0, 1.0], [2.0, 0.0, 1.0]]), np.array([[0.0, 0, 1]] * 2))
    inc = lights[0].reach(surface)  # attenuation ignored, one direction for all
    assert inc.factor is None and inc.to_light is None
    np.testing.assert_allclose(inc.direction, [0.0, 0.6, 0.8])
    np.testing.assert_allclose(inc.n_dot_l, [0.8, 0.8])
    inc = lights[1].reach(surface)  # d = 2 and sqrt(8)
    d = np.array([2.0, math.sqrt(8.0)])
    np.testing.assert_allclose(inc.n_dot_l, 2.0 / d)
    np.testing.assert_allclose(inc.to_light[1], [-2.0 / d[1], 0.0, 2.0 / d[1]])
    np.testing.assert_allclose(inc.factor, 1.0 / (1.0 + 0.5 * d + 0.25 * d * d))
    inc = lights[2].reach(surface)  # on the axis: inside; 45 degrees off: outside the cone
    np.testing.assert_allclose(inc.factor, [1.0, 0.0])  # (default attenuation: 1)


@pytest.mark.parametrize(
    ("spot_direction", "cutoff", "exponent", "expect"),
    [
        ((1.0, 0.0, 0.0), 5.0, 10.0, 0.0),  # the light's direction outside the cone: dark
        ((0.0, 0.0, -1.0), 5.0, 10.0, 1.0),  # on the axis: the factor is 1
        ((0.0, -0.1, -1.0), 10.0, 10.0, math.cos(math.atan(0.1)) ** 10),  # inside: c^e
        ((1.0, 0.0, 0.0), 180.0, 10.0, 1.0),  # no cone
    ],
)
def test_a_spot_cone_on_a_directional_light_is_one_factor_as_gl_and_mesa_take_it(
    spot_direction, cutoff, exponent, expect
):
    """The GL 2.1 spot formula takes (-l . s)^e inside the cone for every light, and for
    w = 0 l is the light's direction, the same at every point: one factor (Mesa does so,
    test_against_mesa's spot-directional cases); attenuation stays ignored."""
    coned = Light(
        position=(0, 0, 1, 0), spot_direction=spot_direction, spot_cutoff=cutoff,
        spot_exponent=exponent, attenuation=(2.0, 1.0, 0.0), specular=BLACK,
    )  # fmt: skip
    assert light_kind(coned) == "directional"
    c = shade([[0, 0, -3], [1, 0, -3]], [[0, 0, 1], [0.6, 0, 0.8]], [coned], model=NO_AMBIENT)
    np.testing.assert_allclose(c[:, 0], expect * np.array([0.8, 0.8 * 0.8]), rtol=1e-12)


# ---- per-light visibility (shadows) --------------------------------------------------------

TWO_LIGHTS = [
    Light(position=(1.0, 2.0, 3.0, 1.0), ambient=(0.1, 0.2, 0.3), specular=(0.5, 0.5, 0.5)),
    Light(position=(0.0, 1.0, 1.0, 0.0), ambient=(0.3, 0.1, 0.0), diffuse=(0.2, 0.6, 0.4)),
]
SHINY = Material(specular=(0.7, 0.6, 0.5), shininess=20.0, emission=(0.01, 0.02, 0.03))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_visibility_none_and_all_ones_are_bit_identical(dtype):
    rng = np.random.default_rng(7)
    n = unit(rng.normal(size=(300, 3))).astype(dtype)
    p = (rng.normal(size=(300, 3)) - (0, 0, 5)).astype(dtype)
    lights = eye_space_lights(TWO_LIGHTS, I4)
    plain = light(p, n, lights, SHINY, LightModel())
    ones = light(p, n, lights, SHINY, LightModel(), visibility=np.ones((300, 2)))
    assert plain.dtype == ones.dtype == dtype
    np.testing.assert_array_equal(plain, ones)


def test_visibility_scales_each_lights_diffuse_and_specular_only():
    """c(v) = c_ambient + sum_i v_i direct_i: linear in each light's visibility, and with
    every light in shadow only the ambient terms are left (emission + global ambient +
    each light's ambient, attenuated)."""
    rng = np.random.default_rng(8)
    k = 200
    n = unit(rng.normal(size=(k, 3)))
    p = rng.normal(size=(k, 3)) - (0, 0, 5)
    lights = eye_space_lights(TWO_LIGHTS, I4)
    dim = LightModel(ambient=(0.05, 0.05, 0.05))

    def at(v):
        return light(p, n, lights, SHINY, dim, visibility=v)

    none = at(np.zeros((k, 2)))
    one = at(np.array([[1.0, 0.0]] * k))
    two = at(np.array([[0.0, 1.0]] * k))
    v = rng.uniform(size=(k, 2))
    both = at(v)
    unclamped = none + v[:, :1] * (one - none) + v[:, 1:] * (two - none)
    ok = (one < 1) & (two < 1) & (both < 1)  # away from the clamp, exactly linear
    np.testing.assert_allclose(both[ok], unclamped[ok], rtol=0, atol=1e-12)
    # ambient only: no dependence on the normal
    att = 1.0 / 1.0  # default attenuation
    d = (
        np.array([0.01, 0.02, 0.03])
        + 0.2 * 0.05
        + 0.2 * att * (np.array([0.1, 0.2, 0.3]) + [0.3, 0.1, 0.0])
    )
    np.testing.assert_allclose(none, np.broadcast_to(d, (k, 3)), rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "vis, problem",
    [
        (np.ones((3, 1)), "must be \\(k, L\\)"),
        (np.full((3, 2), 1.5), "\\[0, 1\\]"),
        (np.full((3, 2), np.nan), "\\[0, 1\\]"),
    ],
)
def test_bad_visibility_is_refused(vis, problem):
    with pytest.raises(MeshlightError, match=problem):
        light(
            np.zeros((3, 3)),
            np.tile([0.0, 0.0, 1.0], (3, 1)),
            eye_space_lights(TWO_LIGHTS, I4),
            Material(),
            LightModel(),
            visibility=vis,
        )


# ---- per-point materials (SurfaceMaterial) --------------------------------------------------

PALETTE = (
    Material(),
    Material(ambient=(0.3, 0.1, 0.0), diffuse=(0.9, 0.2, 0.1), specular=(1, 1, 1), shininess=30),
    Material(diffuse=(0.1, 0.6, 0.9), specular=(0.5, 0.5, 0.2), emission=(0.1, 0, 0), shininess=0),
    Material(specular=(0.8, 0.8, 0.8), shininess=128.0),
)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("reflection", ["blinn-phong", "phong"])
@pytest.mark.parametrize("local_viewer", [False, True])
def test_per_point_materials_light_each_point_as_its_own_material(dtype, reflection, local_viewer):
    # one call over points of four materials gives, bit for bit, what four calls give
    from meshlight.renderer.materials import SurfaceMaterial

    rng = np.random.default_rng(5)
    p = (rng.uniform(-1, 1, size=(300, 3)) - (0, 0, 3)).astype(dtype)
    n = unit(rng.normal(size=(300, 3))).astype(dtype)
    lights = eye_space_lights(
        [
            Light(position=(-1, 1, 1, 0), ambient=(0.1, 0.0, 0.05)),
            Light(position=(0.5, 0.5, 0, 1), spot_cutoff=60, spot_exponent=3,
                  spot_direction=(0, -0.2, -1), attenuation=(0.5, 0.3, 0.1)),
        ],
        I4,
    )  # fmt: skip
    lm = LightModel(ambient=(0.1, 0.2, 0.3), local_viewer=local_viewer)
    index = rng.integers(0, len(PALETTE), size=300)
    material = SurfaceMaterial.gather(PALETTE, index)
    assert not material.uniform and material.diffuse.shape == (300, 3)
    got = light(p, n, lights, material, lm, reflection)
    for i, m in enumerate(PALETTE):
        rows = index == i
        want = light(p[rows], n[rows], lights, m, lm, reflection)
        np.testing.assert_array_equal(got[rows], want)
    # and in runs of one material (MaterialRuns: the points grouped, one run empty)
    from meshlight.renderer.materials import MaterialRuns

    order = np.argsort(index, kind="stable")
    counts = np.bincount(index, minlength=len(PALETTE) + 1)
    runs = MaterialRuns((*PALETTE, PALETTE[0]), counts)
    vis = rng.uniform(0, 1, size=(300, 2)).astype(dtype)
    got = light(p[order], n[order], lights, runs, lm, reflection, vis[order])
    want = light(p, n, lights, material, lm, reflection, vis)
    np.testing.assert_array_equal(got, want[order])
    # and in their own order, as runs that repeat materials (MaterialRuns with rows), in
    # blocks of several runs (columns of the terms that differ, a mask where only some
    # materials have a specular term)
    start = np.flatnonzero(np.diff(index, prepend=-1))
    counts = np.diff(start, append=len(index))
    assert len(start) > 100
    runs = MaterialRuns(PALETTE, counts, index[start])
    for chunk in (None, 1, 7, 64):
        got = light(p, n, lights, runs, lm, reflection, vis, chunk=chunk)
        np.testing.assert_array_equal(got, want)
    # and by each point's row of per-material tables (MaterialIndex: products per material)
    from meshlight.renderer.materials import MaterialIndex

    indexed = MaterialIndex.of(PALETTE, index)
    np.testing.assert_array_equal(light(p, n, lights, indexed, lm, reflection, vis), want)
    with pytest.raises(MeshlightError, match=r"MaterialIndex of 299 points needs index \(299,\)"):
        light(p[1:], n[1:], lights, indexed, lm, reflection)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("reflection", ["blinn-phong", "phong"])
@pytest.mark.parametrize("local_viewer", [False, True])
def test_blocks_of_points_change_no_bit(dtype, reflection, local_viewer):
    # Tuning.light_chunk: the points lit in blocks (of 1, of 7, whole) give the same bits,
    # in every form of material, with visibility, jitter and a separate specular colour
    from meshlight.renderer.materials import MaterialIndex, MaterialRuns, SurfaceMaterial
    from meshlight.scene import AreaSpec

    rng = np.random.default_rng(7)
    k = 300
    p = (rng.uniform(-1, 1, size=(k, 3)) - (0, 0, 3)).astype(dtype)
    n = unit(rng.normal(size=(k, 3))).astype(dtype)
    area = AreaSpec(shape="rectangle", size=(0.5, 0.5), samples=4)
    lights = eye_space_lights(
        [
            Light(position=(-1, 1, 1, 0), ambient=(0.1, 0.0, 0.05)),
            Light(position=(0.5, 0.5, 0, 1), spot_cutoff=60, spot_exponent=3,
                  spot_direction=(0, -0.2, -1), attenuation=(0.5, 0.3, 0.1)),
            Light(position=(0, 2, 0, 1), area=area, specular=(0.5, 0.5, 0.5)),
        ],
        I4,
    )  # fmt: skip
    lm = LightModel(ambient=(0.1, 0.2, 0.3), local_viewer=local_viewer)
    index = np.sort(rng.integers(0, len(PALETTE), size=k))
    forms = [
        PALETTE[1],
        SurfaceMaterial.gather(PALETTE, index),
        MaterialIndex.of(PALETTE, index),
        MaterialRuns(PALETTE, np.bincount(index, minlength=len(PALETTE))),
    ]
    vis = rng.uniform(0, 1, size=(k, len(lights))).astype(dtype)
    jitter = rng.uniform(0, 1, size=(k, 2))
    for material in forms:
        for separate in (False, True):
            whole = light(p, n, lights, material, lm, reflection, vis, jitter, separate)
            for chunk in (1, 7, 64):
                got = light(p, n, lights, material, lm, reflection, vis, jitter, separate, chunk)
                np.testing.assert_array_equal(got, whole)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_a_power_by_stretches_gives_each_element_its_exponents_bits(dtype):
    # power_inplace's exponents by stretch (the lighting kernel's runs) give what the float
    # form gives each stretch, 0 ** 0 = 1 and the flush of tiny powers included
    from meshlight.renderer.lights import power_inplace

    rng = np.random.default_rng(3)
    x = rng.uniform(0, 1, size=40).astype(dtype)
    x[[0, 5, 17]] = 0.0
    x[[1, 18]] = 1e-3
    cuts = [0, 5, 6, 17, 30, 40]
    exponents = [30.0, 0.0, 128.0, 0.0, 2.0]
    pairs = zip(cuts[:-1], cuts[1:], exponents, strict=True)
    stretches = [(slice(a, b), dtype(e)) for a, b, e in pairs]
    got = x.copy()
    power_inplace(got, stretches)
    for (s, e), a in zip(stretches, (x[s].copy() for s, _ in stretches), strict=True):
        power_inplace(a, float(e))
        np.testing.assert_array_equal(got[s], a)
    assert got[5] == 1.0 and got[17] == 1.0 and got[0] == 0.0


def test_float64_runs_of_one_shininess_light_as_their_materials():
    # float64 points in runs whose materials share the shininess (one block of several
    # runs: the terms they differ in run by run, or as columns) give each point the bits
    # of its own material
    from meshlight.renderer.materials import MaterialRuns, SurfaceMaterial

    rng = np.random.default_rng(11)
    k = 400
    p = rng.uniform(-1, 1, size=(k, 3)) - (0, 0, 3)
    n = unit(rng.normal(size=(k, 3)))
    lights = eye_space_lights(
        [
            Light(position=(-1, 1, 1, 0), ambient=(0.1, 0.0, 0.05)),
            Light(position=(0.5, 0.5, 0, 1), attenuation=(0.5, 0.3, 0.1)),
        ],
        I4,
    )
    palette = tuple(
        Material(diffuse=(0.1 * i, 0.5, 0.9 - 0.1 * i), emission=(0.01 * i, 0, 0),
                 specular=(0.5, 0.5, 0.5) if i % 2 else (0, 0, 0), shininess=20.0)
        for i in range(5)
    )  # fmt: skip
    index = rng.integers(0, len(palette), size=k)
    want = light(p, n, lights, SurfaceMaterial.gather(palette, index), LightModel())
    start = np.flatnonzero(np.diff(index, prepend=-1))
    runs = MaterialRuns(palette, np.diff(start, append=k), index[start])
    for chunk in (None, 5, 20, 60):
        got = light(p, n, lights, runs, LightModel(), chunk=chunk)
        np.testing.assert_array_equal(got, want)


def test_material_runs_see_a_callers_material_changed_between_calls():
    # the per-palette caches behind MaterialRuns must not keep a caller's SurfaceMaterial
    # values once its (writeable) arrays are overwritten: lit as the plain material is
    from meshlight.renderer.materials import MaterialRuns, SurfaceMaterial

    p, n = np.zeros((4, 3)) - (0, 0, 2), np.tile([0.0, 0.0, 1.0], (4, 1))
    lights = eye_space_lights([GL_DEFAULT_LIGHT], I4)
    m = SurfaceMaterial(*(np.array(c, dtype=np.float64) for c in ([0.2] * 3, [0.8] * 3,
                        [0.0] * 3, [0.0] * 3)), shininess=np.array(0.0))  # fmt: skip
    runs = MaterialRuns((m,), np.array([4]))
    first = light(p, n, lights, runs, LightModel())
    np.testing.assert_array_equal(first, light(p, n, lights, m, LightModel()))
    m.diffuse[:] = 0.1
    again = light(p, n, lights, runs, LightModel())
    np.testing.assert_array_equal(again, light(p, n, lights, m, LightModel()))
    assert not np.array_equal(again, first)


def test_material_runs_must_cover_the_points():
    from meshlight.renderer.materials import MaterialRuns

    p, n = np.zeros((4, 3)), np.tile([0.0, 0.0, 1.0], (4, 1))
    lights = eye_space_lights([GL_DEFAULT_LIGHT], I4)
    runs = MaterialRuns(PALETTE[:2], np.array([1, 2]))
    with pytest.raises(MeshlightError, match="MaterialRuns: 2 runs of 3 points .* the 4 points"):
        light(p, n, lights, runs, LightModel())
    runs = MaterialRuns(PALETTE[:2], np.array([1, 2, 1]), np.array([0, 1, 2]))
    with pytest.raises(MeshlightError, match=r"MaterialRuns: run rows must lie in \[0, 1\]"):
        light(p, n, lights, runs, LightModel())


def test_one_material_gathers_to_the_uniform_form():
    from meshlight.renderer.materials import SurfaceMaterial

    twice = (PALETTE[1], Material(**vars(PALETTE[1])))  # equal materials merge
    m = SurfaceMaterial.gather(twice, np.array([0, 1, 1, 0]))
    assert m.uniform and m.shininess.shape == () and m.diffuse.tolist() == [0.9, 0.2, 0.1]
    assert SurfaceMaterial.gather(PALETTE, None).diffuse.tolist() == [0.8, 0.8, 0.8]
    p, n = np.zeros((4, 3)), np.tile([0.0, 0.0, 1.0], (4, 1))
    lights = eye_space_lights([GL_DEFAULT_LIGHT], I4)
    np.testing.assert_array_equal(
        light(p, n, lights, m, LightModel()), light(p, n, lights, PALETTE[1], LightModel())
    )
    with pytest.raises(MeshlightError, match=r"material.ambient must have shape \(3,\) or \(4, 3"):
        bad = SurfaceMaterial.gather(PALETTE, np.array([0, 1, 2]))
        light(p, n, lights, bad, LightModel())


def test_identity_memo_finds_the_very_objects_only():
    from meshlight.renderer.materials import IdentityMemo

    memo = IdentityMemo(size=2)
    a, b = (Material(),), (Material(),)  # equal tuples, two objects
    memo.put(a, b, "ab")
    assert memo.get(a, b) == "ab" and memo.get(b, a) is None and memo.get(a, a) is None
    memo.put(b, "b")
    memo.put(a, "a")  # full: forgets everything before keeping this one
    assert memo.get(a) == "a" and memo.get(a, b) is None and memo.get(b) is None


def test_a_weak_identity_memo_keeps_nothing_alive():
    import gc
    import weakref

    from meshlight.renderer.materials import IdentityMemo

    memo = IdentityMemo(weak=True)
    rows, key = np.arange(5), np.arange(3)
    made = np.zeros(5)
    memo.put(rows, key, made)
    assert memo.get(rows, key) is made and memo.get(key, rows) is None
    assert memo.get(rows.copy(), key) is None  # equal, but another array
    gone, result = weakref.ref(rows), weakref.ref(made)
    del rows, made
    gc.collect()
    assert gone() is None and result() is None  # the argument, then its result, freed
    assert memo._kept == {}
