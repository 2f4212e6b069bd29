"""render / prepare_mesh / Image: supersampling, files, timings and where inputs fail."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image as PILImage

from meshlight.assembly import prepare_mesh, render
from meshlight.errors import MeshlightError
from meshlight.geometry.normals import compute_normals
from meshlight.mesh import Mesh
from meshlight.renderer.image import Image, to_uint8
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


@pytest.mark.parametrize("samples", [1, 2])
@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_empty_scene_is_background_only(shading, samples):
    empty = Mesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), normals=np.zeros((0, 3)))
    image = {"width": 8, "height": 6, "background": [0.1, 0.2, 0.3], "samples": samples}
    scene = small(image=image, render={"shading": shading}, fog={"mode": "exp"})
    img = render(scene, empty)
    assert img.rgb.shape == (6, 8, 3) and (img.mask == 0).all()
    assert np.allclose(img.rgb, [0.1, 0.2, 0.3])  # the background is never fogged


@pytest.mark.parametrize("background", [[0.1, 0.2, 0.3], [0.0, 0.0, 0.0]])
@pytest.mark.parametrize("mesh", ["sphere", "empty"])
def test_the_gathered_and_the_scattered_compose_are_the_same_image(mesh, background):
    # (a black background: the scatter's image is zeroed memory, not filled)
    from meshlight.renderer.context import Renderer
    from meshlight.renderer.tuning import Tuning

    image = {"width": 40, "height": 30, "background": background}
    scene = small(image=image)
    if mesh == "empty":
        m = Mesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), normals=np.zeros((0, 3)))
    else:
        m = prepare_mesh(scene)
    gathered = render(scene, m, renderer=Renderer(poison=True))
    scattered = render(scene, m, renderer=Renderer(Tuning(gathered_compose=0), poison=True))
    assert np.array_equal(gathered.rgb, scattered.rgb)
    assert np.array_equal(gathered.mask, scattered.mask)
    assert (gathered.mask.sum() > 100) == (mesh == "sphere")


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
    with pytest.raises(MeshlightError, match="1 vertices have NaN or infinite coordinates"):
        render(small(), sneak(square(-1, 1), vertices=bad_v))
    # a mesh without normals is given the scene's (mesh.normals weighting)
    bare = Mesh(square(-1, 1).vertices, square(-1, 1).faces)
    weighted = compute_normals(bare, small().mesh.normals)
    assert np.array_equal(render(small(), bare).rgb, render(small(), weighted).rgb)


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


def test_refined_sphere_keeps_its_normals_and_puts_exact_ones_on_new_vertices():
    tables = {"image": {"width": 256, "height": 256}}
    mesh = {"sphere": {"level": 2}, "normals": "uniform"}
    base = prepare_mesh(Scene.from_dict({**tables, "mesh": mesh}))
    refine = {**mesh, "refine_silhouette": {"max_error_px": 0.5}}
    refined = prepare_mesh(Scene.from_dict({**tables, "mesh": refine}))
    n = base.n_vertices
    assert refined.n_faces > 2 * base.n_faces and refined.normal_faces is None
    # the old vertices and their uniform normals are untouched (the shading away from the
    # outline does not change); the new vertices lie on the sphere with its exact normals
    assert np.array_equal(refined.vertices[:n], base.vertices)
    assert np.array_equal(refined.normals[:n], base.normals)
    new = refined.vertices[n:]
    assert np.allclose(np.linalg.norm(new, axis=1), 1.0, atol=1e-12)
    assert np.allclose(refined.normals[n:], new, atol=1e-12)
    assert np.abs(base.normals - base.vertices).max() > 1e-2  # level 2: uniform is not exact


def test_refined_sphere_with_creases_gets_crease_normals_of_the_refined_mesh():
    from meshlight.geometry.normals import compute_normals

    mesh = {"sphere": {"level": 1}, "crease_angle": 40.0, "refine_silhouette": {}}
    s = Scene.from_dict({"image": {"width": 256, "height": 256}, "mesh": mesh})
    refined = prepare_mesh(s)
    assert refined.n_faces > 160 and refined.normal_faces is not None
    bare = Mesh(refined.vertices, refined.faces, surface=refined.surface)
    again = compute_normals(bare, "uniform", crease_angle_deg=40.0)
    assert np.array_equal(refined.normals, again.normals)
    assert np.array_equal(refined.normal_faces, again.normal_faces)
    assert render(s, refined).mask.sum() > 1000


def test_a_simplified_file_is_refined_onto_the_original_mesh(tmp_path):
    # a fine polyhedral ball saved to a file (no analytic surface), simplified, refined: the
    # new vertices go onto the original fine mesh (closest point), not onto PN triangles
    import igl

    from meshlight.camera import CameraMatrices
    from meshlight.geometry.silhouette import refine_silhouette
    from meshlight.geometry.sphere import sphere
    from meshlight.io import load_mesh, save_mesh

    save_mesh(sphere("icosahedron", level=3), tmp_path / "ball.ply")
    fine = load_mesh(tmp_path / "ball.ply")
    mesh = {"path": str(tmp_path / "ball.ply"), "normals": "area", "simplify": {"faces": 160}}
    tables = {"image": {"width": 200, "height": 200}}
    coarse = prepare_mesh(Scene.from_dict({**tables, "mesh": mesh}))
    scene = Scene.from_dict({**tables, "mesh": {**mesh, "refine_silhouette": {}}})
    refined = prepare_mesh(scene)
    n = coarse.n_vertices
    assert refined.n_vertices > n and refined.normal_faces is None

    def off_fine(points):
        return np.sqrt(igl.point_mesh_squared_distance(points, fine.vertices, fine.faces)[0])

    assert off_fine(refined.vertices[n:]).max() < 1e-9
    moved = (refined.vertices[:n] != coarse.vertices).any(axis=1)
    assert off_fine(refined.vertices[:n][moved]).max(initial=0.0) < 1e-9
    assert np.allclose(np.linalg.norm(refined.normals, axis=1), 1.0)
    # PN triangles from the coarse mesh would bulge off the fine mesh (the test can fail)
    camera = CameraMatrices.from_camera(scene.camera, 200, 200)
    pn = refine_silhouette(coarse, camera, surface="pn")
    assert off_fine(pn.vertices[n:]).max() > 1e-4


@pytest.mark.parametrize("extent", [20.0, 1e6])  # 1e6: huge triangles, clipped at the far plane
@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_fog_on_a_floor_reaching_behind_the_eye_uses_each_pixels_own_depth(shading, extent):
    # the floor y = -1 from z = -extent to +extent (behind the eye at z = 4): both triangles
    # cross the eye plane and are clipped at the near plane. Emission 1 alone and linear
    # fog 0..10 towards black: a pixel shows (10 - |z_eye|) / 10, where the pixel centre's
    # ray (X, Y, -1), Y = (1 - 2 (row + 0.5) / H) tan 15deg, meets the floor: |z_eye| = -1 / Y.
    # (Interpolating the corners' |z_eye| instead, as Mesa does, gives 16..24 here: black.)
    V = np.array([[-extent, -1, -extent], [extent, -1, -extent], [extent, -1, extent],
                  [-extent, -1, extent]])  # fmt: skip
    floor = Mesh(V, np.array([[0, 2, 1], [0, 3, 2]]), normals=np.tile([0.0, 1.0, 0.0], (4, 1)))
    scene = small(
        render={"shading": shading},
        lights=[],
        light_model={"ambient": [0.0, 0.0, 0.0]},
        material={"emission": [1.0, 1.0, 1.0]},
        fog={"mode": "linear", "start": 0.0, "end": 10.0},
    )
    img = render(scene, floor)
    Y = (1.0 - 2.0 * (np.arange(24) + 0.5) / 24) * np.tan(np.radians(15.0))
    z = np.full(24, np.inf)
    z[Y < 0] = -1.0 / Y[Y < 0]
    covered = z <= min(extent + 4.0, 100.0)  # the floor's far edge, or the far plane
    assert (img.mask == covered[:, None]).all()
    expect = np.clip((10.0 - z[covered]) / 10.0, 0.0, 1.0)
    assert np.abs(img.rgb[covered] - expect[:, None, None]).max() < 1.5 / 255


def test_degenerate_triangles_in_a_mesh_draw_nothing_and_make_no_nan():
    # a square plus a collinear triangle, one with a repeated vertex and a point triangle
    V = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0], [0, 0, 0.5], [0.5, 0.5, 0.5],
                  [1, 1, 0.5]], dtype=float)  # fmt: skip
    F = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 4, 5], [0, 0, 0]])
    mesh = Mesh(V, F, normals=np.tile([0.0, 0.0, 1.0], (7, 1)))
    square_only = Mesh(V, F[:2], normals=mesh.normals)
    for shading in ("flat", "gouraud", "phong"):
        s = small(render={"shading": shading})
        img, ref = render(s, mesh), render(s, square_only)
        assert np.isfinite(img.rgb).all() and img.mask.sum() > 100
        assert np.array_equal(img.mask, ref.mask) and np.array_equal(img.rgb, ref.rgb)
        assert np.allclose(img.rgb[img.mask == 1], 0.84)  # 0.04 + 0.8 n_z


def test_a_mesh_wholly_behind_the_eye_draws_nothing():
    behind = square(-1.0, 1.0)
    behind = Mesh(behind.vertices + [0.0, 0.0, 10.0], behind.faces, normals=behind.normals)
    img = render(small(image={"width": 8, "height": 8, "background": [0.0, 0.5, 0.0]}), behind)
    assert (img.mask == 0).all() and np.allclose(img.rgb, [0.0, 0.5, 0.0])


def test_supersampled_compose_is_the_box_filter_of_the_sample_grid():
    from meshlight.renderer.context import Renderer
    from meshlight.renderer.pipeline import _compose

    rng = np.random.default_rng(3)
    W, H, s = 7, 5, 3
    pixels = np.sort(rng.choice(H * s * W * s, 200, replace=False))
    colours = rng.random((200, 3)).astype(np.float32)
    bg = (0.1, 0.6, 0.3)
    grid = np.tile(np.array(bg), (H * s * W * s, 1))
    grid[pixels] = colours
    cover = np.zeros(H * s * W * s)
    cover[pixels] = 1.0
    rgb, mask = _compose(pixels, colours, bg, W, H, s, Renderer(poison=True))
    assert np.allclose(rgb, grid.reshape(H, s, W, s, 3).mean(axis=(1, 3)), atol=1e-12)
    assert np.array_equal(mask, cover.reshape(H, s, W, s).mean(axis=(1, 3)))


def test_any_number_of_lights():
    # twelve headlights of diffuse 0.05 on a facing square: 0.04 + 12 * 0.8 * 0.05 = 0.52
    headlight = {"space": "eye", "position": [0.0, 0.0, 1.0, 0.0], "diffuse": [0.05] * 3}
    for shading in ("flat", "gouraud", "phong"):
        img = render(small(lights=[headlight] * 12, render={"shading": shading}), square(-1, 1))
        assert img.mask.sum() > 50 and np.allclose(img.rgb[img.mask == 1], 0.52, atol=1e-6)


def test_a_missing_mesh_file_names_the_scene_key_and_both_files(tmp_path):
    scene_file = tmp_path / "s.toml"
    scene_file.write_text('[mesh]\npath = "gone.ply"\n')
    with pytest.raises(MeshlightError) as err:
        render(Scene.from_toml(scene_file))
    assert str(err.value) == f"{scene_file}: mesh.path: {tmp_path / 'gone.ply'}: no such mesh file"
