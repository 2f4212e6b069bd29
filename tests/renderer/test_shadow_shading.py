"""Shaders with a light's visibility (``ShadingInputs.shadow``): all lit is the unshadowed
frame, all shadowed is the ambient-only frame, and a shadow edge splits pixels exactly
between the two, in every shading mode."""

from __future__ import annotations

import numpy as np
import pytest

from meshlight.camera import CameraMatrices, transform_rows
from meshlight.geometry.normals import vertex_normals
from meshlight.geometry.sphere import sphere
from meshlight.renderer.lights import eye_space_lights
from meshlight.renderer.raster import rasterize
from meshlight.renderer.shaders import SHADERS
from meshlight.renderer.shaders.inputs import EyeMesh, ShadingInputs
from meshlight.scene import Light, Scene
from meshlight.vocabulary import SHADINGS

W = H = 64
LIGHTS = [
    {"position": [1.0, 2.0, 3.0, 1.0], "ambient": [0.1, 0.1, 0.2], "specular": [0.6] * 3},
    {"position": [-1.0, 0.5, 1.0, 0.0], "diffuse": [0.3, 0.5, 0.2], "ambient": [0.05] * 3},
]


def _scene(shading: str, lights=LIGHTS) -> Scene:
    return Scene.from_dict(
        {
            "image": {"width": W, "height": H},
            "render": {"shading": shading},
            "lights": lights,
            "material": {"specular": [0.5, 0.5, 0.5], "shininess": 16.0},
        }
    )


def _colours(scene: Scene, shadow):
    m = sphere(level=2)
    mesh = m.with_normals(vertex_normals(m.vertices, m.faces))
    cam = CameraMatrices.from_camera(scene.camera, W, H)
    clip = transform_rows(cam.projection @ cam.view, mesh.vertices.T, 4)
    frags = rasterize(clip.T, mesh.faces, W, H)
    eye = EyeMesh(mesh.vertices, mesh.faces, mesh.normals, mesh.normal_faces, cam.view)
    lights = eye_space_lights(scene.lights, cam.view)
    inputs = ShadingInputs(
        frags, eye, lights, scene.material, scene.light_model, scene.render, shadow
    )
    return SHADERS[scene.render.shading](inputs), inputs


def _ambient_only() -> list[dict]:
    return [{**li, "diffuse": [0.0] * 3, "specular": [0.0] * 3} for li in LIGHTS]


@pytest.mark.parametrize("shading", SHADINGS)
def test_all_lit_is_the_unshadowed_frame_and_all_shadowed_the_ambient_only_one(shading):
    plain, _ = _colours(_scene(shading), None)
    lit, _ = _colours(_scene(shading), lambda p: np.ones((len(p), 2)))
    dark, _ = _colours(_scene(shading), lambda p: np.zeros((len(p), 2)))
    ambient, _ = _colours(_scene(shading, _ambient_only()), None)
    if shading == "phong":  # lit per pixel: the same kernel, visibility 1 multiplies exactly
        np.testing.assert_array_equal(lit, plain)
    else:  # A + (C - A): float32 rounding only
        np.testing.assert_allclose(lit, plain, rtol=0, atol=2e-7)
    np.testing.assert_allclose(dark, ambient, rtol=0, atol=2e-7)


@pytest.mark.parametrize("shading", SHADINGS)
def test_a_shadow_edge_splits_pixels_between_lit_and_ambient_per_pixel(shading):
    """The last light shadowed where the surface point has x_eye > 0.1: those pixels take
    the colour with that light ambient-only, the others the unshadowed colour, pixel by
    pixel (so the edge is not smeared over faces, even in flat and Gouraud shading)."""

    def half(p):
        v = np.ones((len(p), 2))
        v[p[:, 0] > 0.1, 1] = 0.0
        return v

    out, inputs = _colours(_scene(shading), half)
    plain, _ = _colours(_scene(shading), None)
    one_dark = [LIGHTS[0], {**LIGHTS[1], "diffuse": [0.0] * 3, "specular": [0.0] * 3}]
    dark, _ = _colours(_scene(shading, one_dark), None)
    shadowed = inputs.pixel_visibility[:, 1] == 0.0
    assert 0.2 < shadowed.mean() < 0.5
    np.testing.assert_allclose(out[~shadowed], plain[~shadowed], rtol=0, atol=2e-7)
    np.testing.assert_allclose(out[shadowed], dark[shadowed], rtol=0, atol=2e-7)


def test_pixel_visibility_is_asked_at_the_surface_points():
    """The points given to the visibility function are the eye-space surface points of
    the covered pixels: on the unit sphere (up to the tessellation's chord error)."""
    seen = []
    scene = _scene("gouraud", [Light(position=(0.0, 0.0, 1.0, 0.0))])

    def record(p):
        seen.append(p)
        return np.ones((len(p), 1))

    _, inputs = _colours(scene, record)
    assert inputs.pixel_visibility.shape == (len(inputs.frags.pixels), 1)
    cam = CameraMatrices.from_camera(scene.camera, W, H)
    world = (np.linalg.inv(cam.view) @ np.c_[seen[0], np.ones(len(seen[0]))].T)[:3].T
    r = np.linalg.norm(world, axis=1)
    assert r.max() <= 1.0 + 1e-9 and r.min() > 0.95


def test_a_separate_specular_colour_is_split_and_combined_like_the_primary_one():
    # Gouraud, GL_SEPARATE_SPECULAR_COLOR, a bright light that saturates the primary colour:
    # all lit is the unshadowed frame, all shadowed the ambient-only one
    bright = [{**LIGHTS[0], "diffuse": [2.0, 1.5, 1.0]}, LIGHTS[1]]
    scene = _scene("gouraud", bright).with_overrides(
        {"light_model.color_control": "separate_specular_color"}
    )
    plain, _ = _colours(scene, None)
    single, _ = _colours(scene.with_overrides({"light_model.color_control": "single_color"}), None)
    assert np.abs(plain - single).max() > 0.05  # the highlight survives the clamp
    lit, _ = _colours(scene, lambda p: np.ones((len(p), 2)))
    np.testing.assert_allclose(lit, plain, atol=2e-6)
    dark, _ = _colours(scene, lambda p: np.zeros((len(p), 2)))
    ambient, _ = _colours(_scene("gouraud", _ambient_only()), None)
    np.testing.assert_allclose(dark, ambient, atol=2e-6)


@pytest.mark.parametrize("shading", SHADINGS)
@pytest.mark.parametrize("color_control", ["single_color", "separate_specular_color"])
def test_a_shadowed_frame_with_nothing_in_view_is_the_background(shading, color_control):
    # (Gouraud's split colours of no pixel were reshaped with an ambiguous -1: ValueError)
    from meshlight import render

    for shadows in ("map", "ray"):
        scene = Scene.from_dict(
            {
                "mesh": {"sphere": {"level": 1}},
                "camera": {"eye": [0.0, 0.0, 4.0], "target": [0.0, 0.0, 8.0]},  # looks away
                "image": {"width": 8, "height": 8, "background": [0.1, 0.2, 0.3, 1.0]},
                "render": {"shading": shading, "shadows": shadows},
                "light_model": {"color_control": color_control},
                "lights": [{"position": [0.0, 1.0, 1.0, 0.0]}, {"position": [0, 2, 0, 1]}],
            }
        )
        image = render(scene)
        assert not image.mask.any() and (image.rgb == [0.1, 0.2, 0.3]).all()
