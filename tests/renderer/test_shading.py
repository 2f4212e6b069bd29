"""Flat, Gouraud and Phong shading through the pipeline, against hand-computed colours."""

from __future__ import annotations

import numpy as np
import pytest

from meshlight.assembly import render
from meshlight.camera import CameraMatrices
from meshlight.geometry.normals import compute_normals, vertex_normals
from meshlight.geometry.sphere import sphere
from meshlight.mesh import Mesh
from meshlight.renderer.shaders import SHADERS
from meshlight.scene import Scene
from meshlight.vocabulary import SHADINGS


def test_the_shader_registry_covers_the_vocabulary_exactly():
    assert list(SHADERS) == list(SHADINGS)  # one shader per mode, in the vocabulary's order
    assert all(callable(shade) for shade in SHADERS.values())


def scene(**tables) -> Scene:
    return Scene.from_dict(tables)


def with_vertex_normals(mesh: Mesh) -> Mesh:
    return mesh.with_normals(vertex_normals(mesh.vertices, mesh.faces))


def ray_hit(cam: CameraMatrices, V, F, row, col):
    """(face, barycentrics) of the nearest triangle hit by the ray through pixel (row, col)."""
    origin, d = cam.pixel_rays()
    d = d[row, col]
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    e1, e2 = b - a, c - a
    p = np.cross(d, e2)
    det = np.einsum("ij,ij->i", p, e1)
    s = origin - a
    u = np.einsum("ij,ij->i", p, s) / det
    q = np.cross(s, e1)
    v = q @ d / det
    t = np.einsum("ij,ij->i", q, e2) / det
    ok = (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    f = np.flatnonzero(ok)[np.argmin(t[ok])]
    return f, np.array([1 - u[f] - v[f], u[f], v[f]])


def test_default_scene_centre_pixel_is_the_headlight_equation():
    """Scene(): GL's default light and material light a unit normal as 0.04 + 0.8 n_z."""
    s = scene(image={"width": 64, "height": 64})
    mesh = with_vertex_normals(sphere("icosahedron", level=3))
    cam = CameraMatrices.from_camera(s.camera, 64, 64)
    r = c = 32
    f, b = ray_hit(cam, mesh.vertices, mesh.faces, r, c)
    n = cam.normals_to_eye(mesh.normals[mesh.faces[f]])  # (3, 3) corner normals, eye space
    gouraud = b @ (0.04 + 0.8 * np.maximum(n[:, 2], 0.0))
    m = b @ n
    phong = 0.04 + 0.8 * m[2] / np.linalg.norm(m)
    img_g = render(s, mesh)
    img_p = render(s.with_overrides({"render.shading": "phong"}), mesh)
    assert np.allclose(img_g.rgb[r, c], gouraud, atol=2e-5)
    assert np.allclose(img_p.rgb[r, c], phong, atol=2e-5)
    assert abs(phong - 0.84) < 0.01  # and the sphere's own normal there is (0, 0, 1)
    assert img_g.mask[r, c] == 1.0 and img_g.mask[0, 0] == 0.0


def test_shadings_agree_on_a_flat_triangle_lit_by_a_directional_light():
    V = np.array([[-1.0, -1.0, 0.2], [1.2, -0.8, -0.3], [0.1, 1.1, 0.0]])
    F = np.array([[0, 1, 2]])
    n = np.cross(V[1] - V[0], V[2] - V[0])
    n /= np.linalg.norm(n)
    mesh = Mesh(V, F, normals=np.tile(n, (3, 1)))
    for reflection in ("blinn-phong", "phong"):
        base = scene(
            image={"width": 48, "height": 40},
            lights=[{"position": [0.3, 0.5, 1.0, 0.0], "specular": [1, 1, 1]}],
            material={"specular": [0.7, 0.7, 0.7], "shininess": 20.0},
            render={"reflection": reflection},
        )
        imgs = [render(base.with_overrides({"render.shading": sh}), mesh) for sh in SHADINGS]
        assert imgs[0].mask.sum() > 200
        for img in imgs[1:]:
            assert (img.mask == imgs[0].mask).all()
            assert np.allclose(img.rgb, imgs[0].rgb, atol=2e-6)


@pytest.mark.parametrize("shading", SHADINGS)
def test_two_sided_lighting_of_an_open_hemisphere_seen_from_inside(shading):
    full = sphere("icosahedron", level=4)
    V, F = full.vertices, full.faces
    back_half = F[V[F].mean(axis=1)[:, 2] < 0.0]  # the far half: we look into its inside
    used, F_half = np.unique(back_half, return_inverse=True)
    mesh = with_vertex_normals(Mesh(V[used], F_half.reshape(-1, 3)))
    s = scene(image={"width": 64, "height": 64}, render={"shading": shading})
    culled = render(s, mesh)
    assert culled.mask.sum() == 0  # every face is a back face here
    one_sided = render(s.with_overrides({"render.cull_backfaces": False}), mesh)
    two_sided = render(s.with_overrides({"light_model.two_side": True}), mesh)
    mid = (slice(28, 36), slice(28, 36))
    assert (one_sided.mask[mid] == 1).all() and (two_sided.mask[mid] == 1).all()
    # one-sided: +n points away from the headlight, only ambient is left
    assert np.allclose(one_sided.rgb[mid], 0.04, atol=1e-6)
    # two-sided: -n faces the viewer, lit as a front face: 0.04 + 0.8 (-n)_z, and in the
    # middle 8 x 8 pixels the far wall's (-n)_z is above 0.97
    assert (two_sided.rgb[mid] > 0.04 + 0.8 * 0.97).all() and (two_sided.rgb[mid] <= 0.84).all()


def test_crease_normals_through_normal_faces_shade_like_the_same_per_vertex_normals():
    mesh = with_vertex_normals(sphere("icosahedron", level=2))
    split = mesh.with_normals(mesh.normals, normal_faces=mesh.faces.copy())
    for shading in ("gouraud", "phong"):
        for two in (False, True):
            s = scene(
                image={"width": 48, "height": 48},
                render={"shading": shading, "cull_backfaces": not two},
                light_model={"two_side": two},
            )
            a, b = render(s, mesh), render(s, split)
            assert np.allclose(a.rgb, b.rgb, atol=1e-6)


def test_linear_fog_uses_the_eye_plane_distance_and_spares_the_background():
    # a square facing the camera at z_eye = -4: linear fog from 0 to 8 gives f = 1 / 2
    V = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]])
    F = np.array([[0, 1, 2], [0, 2, 3]])
    mesh = Mesh(V, F, normals=np.tile([0.0, 0.0, 1.0], (4, 1)))
    base = dict(image={"width": 32, "height": 32, "background": [0.2, 0.3, 0.4]})
    plain = render(scene(**base), mesh)
    fogged = render(
        scene(**base, fog={"mode": "linear", "start": 0.0, "end": 8.0, "color": [1.0, 0.0, 0.5]}),
        mesh,
    )
    inside = plain.mask == 1
    assert np.allclose(plain.rgb[inside], 0.84)
    assert np.allclose(fogged.rgb[inside], 0.5 * 0.84 + 0.5 * np.array([1.0, 0.0, 0.5]))
    assert np.allclose(fogged.rgb[~inside], [0.2, 0.3, 0.4])
    exp2 = render(scene(**base, fog={"mode": "exp2", "density": 0.25, "color": [0, 0, 0]}), mesh)
    assert np.allclose(exp2.rgb[inside], 0.84 * np.exp(-1.0))


def test_screen_linear_gouraud_differs_from_perspective_on_a_receding_strip():
    # colours vary along a strip receding in depth: screen-linear interpolation shifts them
    V = np.array([[-1.0, -1.0, 2.0], [1.0, -1.0, 2.0], [1.0, 1.0, -6.0], [-1.0, 1.0, -6.0]])
    F = np.array([[0, 1, 2], [0, 2, 3]])
    n = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    mesh = Mesh(V, F, normals=n)
    s = scene(image={"width": 40, "height": 40}, render={"cull_backfaces": False})
    persp = render(s, mesh)
    screen = render(s.with_overrides({"render.interpolation": "screen"}), mesh)
    both = (persp.mask == 1) & (screen.mask == 1)
    diff = screen.rgb[both] - persp.rgb[both]
    # the near (bright) end covers more of the screen than of the surface: at a pixel the
    # true, perspective-correct point lies nearer to it than screen-linear weights say
    assert (diff <= 1e-6).all() and diff.min() < -0.05


# ---- a palette of materials, one row per face (ShadingInputs.materials / face_material) ----


@pytest.mark.parametrize("two_side", [False, True])
@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
@pytest.mark.parametrize("creased", [False, True])
def test_each_face_is_drawn_in_its_palette_material_bit_for_bit(shading, two_side, creased):
    # faces of three materials (and back materials of their own): every pixel equals the
    # render with that face's material for the whole mesh (the side it shows, two-sided)
    from meshlight.renderer.pipeline import render_mesh
    from meshlight.scene import Material

    s = scene(
        image={"width": 72, "height": 64},
        camera={"eye": [0.4, 0.3, 2.6], "near": 1.8},  # the near plane opens the sphere
        render={"shading": shading, "cull_backfaces": False},
        light_model={"two_side": two_side, "local_viewer": True},
        lights=[{"position": [0.5, 1.0, 1.5, 1.0], "attenuation": [1, 0.2, 0]}, {"space": "eye"}],
    )
    mesh = with_vertex_normals(sphere("icosahedron", level=2))
    if creased:
        mesh = compute_normals(mesh, "uniform", 30.0)
        assert mesh.normal_faces is not None
    front = (
        Material(diffuse=(0.9, 0.2, 0.1), specular=(1, 1, 1), shininess=25),
        Material(diffuse=(0.1, 0.8, 0.3), emission=(0.05, 0, 0.1)),
        Material(ambient=(0.5, 0.5, 0.0), specular=(0.6, 0.6, 0.9), shininess=5),
    )
    back = (front[2], Material(diffuse=(0.2, 0.2, 0.9)), front[0])
    face_material = np.arange(len(mesh.faces)) % 3
    img = render_mesh(s, mesh, materials=front, back_materials=back, face_material=face_material)
    whole = {}
    for side, palette in (("front", front), ("back", back)):
        for i, m in enumerate(palette):
            whole[side, i] = render_mesh(s, mesh, materials=(m,), back_materials=(m,))
    ids = _face_ids(s, mesh)
    facing = _front_facing(s, mesh)
    assert (ids >= 0).sum() > 1500 and (~facing[ids >= 0]).sum() > 100
    for (side, i), ref in whole.items():
        on = (ids >= 0) & (face_material[np.maximum(ids, 0)] == i)
        if two_side:
            on &= facing if side == "front" else ~facing
        elif side == "back":
            continue
        assert on.sum() > 30
        np.testing.assert_array_equal(img.rgb[on], ref.rgb[on])


def test_frozen_face_rows_are_checked_and_lit_as_writeable_ones():
    # ShadingInputs keeps what it found of frozen face rows (their largest, the faces'
    # material keys: a world's, the same every frame): the same images as writeable rows,
    # frame after frame, and a bad row is refused every time
    from meshlight.errors import MeshlightError
    from meshlight.renderer.pipeline import render_mesh
    from meshlight.scene import Material

    s = scene(image={"width": 48, "height": 40}, render={"shading": "phong"})
    mesh = with_vertex_normals(sphere("icosahedron", level=2))
    front = (Material(diffuse=(0.9, 0.2, 0.1)), Material(diffuse=(0.1, 0.8, 0.3)))
    rows = np.arange(len(mesh.faces)) % 2
    fixed = rows.copy()
    fixed.flags.writeable = False
    want = render_mesh(s, mesh, materials=front, face_material=rows).rgb
    for _ in range(2):
        got = render_mesh(s, mesh, materials=front, face_material=fixed).rgb
        np.testing.assert_array_equal(got, want)
    bad = rows.copy()
    bad[7] = 2
    bad.flags.writeable = False
    for _ in range(2):
        with pytest.raises(MeshlightError, match="face_material rows must lie"):
            render_mesh(s, mesh, materials=front, face_material=bad)


def _fragments(s, mesh):
    from meshlight.camera import transform_rows
    from meshlight.renderer.raster import rasterize

    cam = CameraMatrices.from_camera(s.camera, s.image.width, s.image.height)
    clip = transform_rows(cam.projection @ cam.view, mesh.vertices.T, 4)
    return rasterize(clip.T, mesh.faces, s.image.width, s.image.height, cull_backfaces=False)


def _face_ids(s, mesh):
    return _fragments(s, mesh).face_id


def _front_facing(s, mesh):
    return _fragments(s, mesh).front_facing


@pytest.mark.parametrize("two_side", [False, True])
def test_flat_from_the_provoking_vertex_is_its_lit_colour(two_side):
    # GL_FLAT: the whole triangle takes its last corner's colour, lit with that corner's
    # normal; under the headlight 0.04 + 0.8 n_z (two-sided, the back: 0.04 + 0.8 (-n)_z)
    V = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0]])
    N = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.0, -0.28, 0.96]])
    F = np.array([[0, 1, 2]])
    n_z = 0.96  # the last corner's
    if two_side:  # the same triangle wound clockwise (a back face), its normals away
        F, N, n_z = np.array([[0, 2, 1]]), -N, 0.8
    s = scene(
        image={"width": 40, "height": 40},
        render={"shading": "flat", "flat_source": "provoking", "cull_backfaces": False},
        light_model={"two_side": two_side},
    )
    img = render(s, Mesh(V, F, N))
    covered = img.mask == 1.0
    assert covered.sum() > 300
    np.testing.assert_allclose(img.rgb[covered], 0.04 + 0.8 * n_z, atol=1e-6)
    centroid = render(s.with_overrides({"render.flat_source": "centroid"}), Mesh(V, F, N))
    np.testing.assert_allclose(centroid.rgb[covered], 0.84, atol=1e-6)  # the face normal


# ---- vertex colours through GL_COLOR_MATERIAL ([color_material]) ---------------------------


def _coloured_quad(colours) -> Mesh:
    V = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]])
    return Mesh(V, np.array([[0, 1, 2], [0, 2, 3]]), np.tile([0.0, 0.0, 1.0], (4, 1)),
                colors=colours)  # fmt: skip


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
@pytest.mark.parametrize(
    ("mode", "expect"),
    [  # one colour c at every vertex, the headlight (n . l = 1), the default material
        ("ambient_and_diffuse", lambda c: 0.2 * c + c),
        ("ambient", lambda c: 0.2 * c + 0.8),
        ("diffuse", lambda c: 0.04 + c),
        ("emission", lambda c: c + 0.84),
        ("specular", lambda c: 0.84 + c),  # shininess 0: the specular factor is 1
    ],
)
def test_color_material_puts_the_vertex_colour_in_place_of_its_term(shading, mode, expect):
    c = np.array([0.3, 0.1, 0.05])
    s = scene(
        image={"width": 40, "height": 40},
        render={"shading": shading},
        color_material={"mode": mode},
    )
    img = render(s, _coloured_quad(np.tile(c, (4, 1))))
    covered = img.mask == 1.0
    assert covered.sum() > 300
    want = np.broadcast_to(np.minimum(expect(c), 1.0), img.rgb[covered].shape)
    np.testing.assert_allclose(img.rgb[covered], want, atol=2e-6)
    plain = render(s.replace(color_material=None), _coloured_quad(np.tile(c, (4, 1))))
    np.testing.assert_allclose(plain.rgb[covered], 0.84, atol=2e-6)  # ignored without it


def test_color_material_face_picks_the_side_under_two_sided_lighting():
    # the back of the quad, two-sided: face "front" leaves it the back material, "back" and
    # "front_and_back" colour it; one-sided lighting lights it as a front (+n: 0.2 * 0.2)
    flipped = _coloured_quad(np.tile([0.5, 0.5, 0.5], (4, 1)))
    flipped = Mesh(flipped.vertices, flipped.faces[:, ::-1], -flipped.normals,
                   colors=flipped.colors)  # fmt: skip
    base = {"image": {"width": 40, "height": 40}, "render": {"cull_backfaces": False}}
    want = {"front": 0.84, "back": 0.6, "front_and_back": 0.6}  # 0.2 * 0.5 + 0.5 = 0.6
    for face, value in want.items():
        s = scene(**base, light_model={"two_side": True}, color_material={"face": face})
        img = render(s, flipped)
        np.testing.assert_allclose(img.rgb[img.mask == 1.0], value, atol=2e-6)
    one_sided = render(scene(**base, color_material={"face": "back"}), flipped)
    np.testing.assert_allclose(one_sided.rgb[one_sided.mask == 1.0], 0.04, atol=2e-6)


def test_colours_are_interpolated_and_flat_takes_the_provoking_or_mean_colour():
    red, green = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    quad = _coloured_quad(np.array([red, red, green, green]))  # bottom red, top green
    s = scene(image={"width": 40, "height": 40}, color_material={"mode": "emission"},
              lights=[])  # fmt: skip
    for shading in ("gouraud", "phong"):
        img = render(s.with_overrides({"render.shading": shading}), quad)
        column = img.rgb[3:37, 20]  # red rises from top (green) to bottom (red)
        assert (np.diff(column[:, 0]) > 0).all() and (np.diff(column[:, 1]) < 0).all()
    flat = s.with_overrides({"render.shading": "flat", "render.flat_source": "provoking"})
    img = render(flat, quad)  # both faces' last corners are green (vertices 2 and 3)
    got = img.rgb[img.mask == 1.0]
    np.testing.assert_allclose(got, np.broadcast_to([0.04, 1.0, 0.04], got.shape), atol=2e-6)
    img = render(flat.with_overrides({"render.flat_source": "centroid"}), quad)
    means = {tuple(np.round(v, 6)) for v in img.rgb[img.mask == 1.0]}
    assert means == {tuple(np.round(0.04 + (2 * red + green) / 3, 6)),
                     tuple(np.round(0.04 + (red + 2 * green) / 3, 6))}  # fmt: skip


def test_vertex_colours_asked_of_a_mesh_without_them_is_one_line_naming_the_key():
    from meshlight.errors import MeshlightError

    with pytest.raises(MeshlightError, match=r"^color_material: needs vertex colours .*sphere"):
        render(scene(image={"width": 16, "height": 16}, color_material={}))


@pytest.mark.parametrize("two_side", [False, True])
@pytest.mark.parametrize("shadows", ["none", "map"])
@pytest.mark.parametrize("model", ["sphere", "objects", "box"])
@pytest.mark.parametrize("color_control", ["single_color", "separate_specular_color"])
def test_a_gouraud_frame_with_nothing_in_view_is_the_background(
    two_side, shadows, model, color_control
):
    """No visible triangle: Gouraud's colour table of no vertex (one material, the objects'
    materials per vertex, crease normals per corner) comes from the same lighting as any
    other table. (A box's under shadows was a ValueError: its split colours of no corner
    were reshaped with an ambiguous -1.)"""
    tables = {
        "camera": {"eye": [0.0, 0.0, 4.0], "target": [0.0, 0.0, 8.0]},  # looks away
        "image": {"width": 8, "height": 8, "background": [0.1, 0.2, 0.3, 1.0]},
        "render": {"shading": "gouraud", "cull_backfaces": False, "shadows": shadows},
        "light_model": {"two_side": two_side, "color_control": color_control},
        "lights": [{"position": [0.0, 1.0, 1.0, 0.0]}, {"position": [0, 2, 0, 1]}],
    }
    ball = {"sphere": {"level": 1}}
    if model == "objects":
        red, blue = ({"diffuse": c} for c in ([0.9, 0.1, 0.1], [0.1, 0.1, 0.9]))
        tables["objects"] = [
            {"mesh": ball, "material": red},
            {"mesh": ball, "translate": [2.0, 0.0, 0.0], "material": blue},
        ]
    else:
        tables["mesh"] = {"box": {"size": [1.0, 1.0, 1.0]}} if model == "box" else ball
    image = render(Scene.from_dict(tables))
    assert not image.mask.any() and (image.rgb == [0.1, 0.2, 0.3]).all()
