"""render / prepare_mesh / Image: supersampling, files, timings and where inputs fail."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image as PILImage

from meshlight.errors import MeshlightError
from meshlight.mesh import Mesh
from meshlight.render.image import Image, to_uint8
from meshlight.render.pipeline import prepare_mesh, render
from meshlight.scene import Scene


def small(**tables) -> Scene:
    return Scene.from_dict({"image": {"width": 32, "height": 24}, **tables})


def square(x0, x1, y0=-4.0, y1=4.0) -> Mesh:
    """An axis-aligned square in the plane z = 0 facing +z (towards the default eye)."""
    V = np.array([[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]])
    return Mesh(V, np.array([[0, 1, 2], [0, 2, 3]]), normals=np.tile([0.0, 0.0, 1.0], (4, 1)))


def test_render_records_every_stage_and_returns_the_requested_size():
    timings = {}
    img = render(small(), timings=timings)
    assert img.rgb.shape == (24, 32, 3) and img.mask.shape == (24, 32)
    assert set(img.timings) == {"build", "normals", "rasterize", "shade"}
    assert img.timings is timings and all(v >= 0 for v in timings.values())
    assert 0.0 <= img.rgb.min() and img.rgb.max() <= 1.0


def test_empty_scene_is_background_only():
    empty = Mesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), normals=np.zeros((0, 3)))
    img = render(small(image={"width": 8, "height": 6, "background": [0.1, 0.2, 0.3]}), empty)
    assert (img.mask == 0).all()
    assert np.allclose(img.rgb, [0.1, 0.2, 0.3])


def test_supersampling_box_filters_a_half_covered_pixel_column():
    # fovy 90 at distance 4: the plane z = 0 spans x in [-4, 4] over the 4 pixels, one
    # pixel = 2 units; a square from x = -4 to -1 covers columns 0 and the left half of 1
    s = Scene.from_dict(
        {
            "camera": {"fovy": 90.0},
            "image": {"width": 4, "height": 4, "samples": 4, "background": [1.0, 0.0, 0.0]},
        }
    )
    img = render(s, square(-4.0, -1.0))
    assert np.allclose(img.mask, [[1.0, 0.5, 0.0, 0.0]] * 4)
    lit = 0.84  # 0.04 + 0.8 n_z, the headlight on a facing plane
    assert np.allclose(img.rgb[:, 1], 0.5 * lit + 0.5 * np.array([1.0, 0.0, 0.0]))
    assert np.allclose(img.rgb[:, 0], lit) and np.allclose(img.rgb[:, 3], [1.0, 0.0, 0.0])
    one = render(s.with_overrides({"image.samples": 1}), square(-4.0, -1.0))
    assert np.allclose(one.mask, [[1.0, 0.0, 0.0, 0.0]] * 4)  # centre x = 1.5 is outside


def sneak(mesh: Mesh, **fields) -> Mesh:
    """A mesh with invalid arrays that bypass Mesh's own checks (as a buggy caller might)."""
    for k, v in fields.items():
        object.__setattr__(mesh, k, v)
    return mesh


def test_nan_in_positions_or_normals_is_an_error():
    with pytest.raises(MeshlightError, match="NaN"):
        Mesh(np.array([[0.0, 0.0, np.nan]] * 3), np.array([[0, 1, 2]]))
    bad_n = square(-1, 1).normals.copy()
    bad_n[2, 1] = np.nan
    with pytest.raises(MeshlightError, match="normals contain NaN"):
        render(small(), sneak(square(-1, 1), normals=bad_n))
    bad_v = square(-1, 1).vertices.copy()
    bad_v[0, 0] = np.inf
    with pytest.raises(MeshlightError, match="positions contain NaN"):
        render(small(), sneak(square(-1, 1), vertices=bad_v))
    with pytest.raises(MeshlightError, match="no normals"):
        render(small(), Mesh(square(-1, 1).vertices, square(-1, 1).faces))


@pytest.mark.parametrize(
    ("tables", "key"),
    [
        ({"lights": [{"position": [0.0, 0.0, 0.0, 0.0]}]}, "lights[0].position"),
        ({"material": {"shininess": 129.0}}, "material.shininess"),
        ({"material": {"shininess": -1.0}}, "material.shininess"),
        (
            {"lights": [{"position": [0, 0, 3, 1], "spot_cutoff": 95.0}]},
            "lights[0].spot_cutoff",
        ),
        (
            {"lights": [{"position": [0, 0, 3, 1], "spot_cutoff": 30.0, "spot_exponent": 200}]},
            "lights[0].spot_exponent",
        ),
    ],
)
def test_bad_lighting_values_are_errors_naming_the_key(tables, key):
    with pytest.raises(MeshlightError, match=key.replace("[", r"\[").replace("]", r"\]")):
        render(Scene.from_dict(tables))


def test_camera_inside_the_sphere_clips_and_still_renders():
    # the eye inside the sphere, looking at its inside: all faces cross or surround the eye
    s = small(
        camera={"eye": [0.0, 0.0, 0.5], "near": 0.05},
        render={"cull_backfaces": False},
        light_model={"two_side": True},
    )
    img = render(s)
    assert (img.mask == 1).all()
    assert np.isfinite(img.rgb).all() and img.rgb.min() > 0.04


def test_image_files_round_trip(tmp_path):
    rgb = np.linspace(0, 1, 2 * 3 * 3).reshape(2, 3, 3)
    rgb[0, 0] = [0.5, 0.498, 1.0]
    img = Image(rgb=rgb, mask=np.array([[1.0, 0.5, 0.0], [0.25, 1.0, 1.0]]))
    assert to_uint8(rgb)[0, 0].tolist() == [128, 127, 255]  # floor(v * 255 + 0.5)
    png = img.save(tmp_path / "a.png")
    with PILImage.open(png) as im:
        assert im.size == (3, 2) and im.mode == "RGB"
        assert (np.asarray(im) == to_uint8(rgb)).all()
    back = Image.load(png)
    assert np.allclose(back.rgb, to_uint8(rgb) / 255.0) and (back.mask == 1).all()
    npy = Image.load(img.save(tmp_path / "a.npy"))
    assert np.array_equal(npy.rgb, rgb) and np.array_equal(npy.mask, img.mask)
    with pytest.raises(MeshlightError, match="unknown image format"):
        img.save(tmp_path / "a.jpg")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.npy", "a.png"]  # no temp files


def test_prepare_mesh_builds_spheres_and_loads_relative_paths(tmp_path, monkeypatch):
    from meshlight.geometry.sphere import sphere
    from meshlight.io import save_mesh

    timings = {}
    mesh = prepare_mesh(Scene.from_dict({"mesh": {"sphere": {"level": 2}}}), timings)
    assert mesh.n_faces == 320 and mesh.normals is not None
    assert set(timings) == {"build", "normals"}
    save_mesh(sphere("octahedron", level=2), tmp_path / "ball.ply")
    monkeypatch.chdir(tmp_path)
    s = Scene.from_dict({"mesh": {"path": "ball.ply"}, "image": {"width": 16, "height": 16}})
    img = render(s)
    assert img.mask.sum() > 50


def test_prepare_mesh_simplifies_when_asked():
    s = Scene.from_dict({"mesh": {"sphere": {"level": 4}, "simplify": {"faces": 500}}})
    mesh = prepare_mesh(s)
    assert 400 <= mesh.n_faces <= 500 and mesh.normals is not None


def test_prepare_mesh_refines_the_silhouette_before_or_after_the_normals():
    tables = {"image": {"width": 256, "height": 256}}
    for crease in (180.0, 40.0):
        mesh = {"sphere": {"level": 1}, "refine_silhouette": {"max_error_px": 0.5}}
        s = Scene.from_dict({**tables, "mesh": {**mesh, "crease_angle": crease}})
        refined = prepare_mesh(s)
        assert refined.n_faces > 80 and refined.normals is not None
        # creases need per-corner normals, computed after refining
        assert (refined.normal_faces is not None) == (crease < 180.0)
        assert render(s, refined).mask.sum() > 1000
