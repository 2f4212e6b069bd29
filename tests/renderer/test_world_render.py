"""Rendering a World: one rasterization of the merged objects, each face lit with its object's
materials. Exact invariants: the one-object world is render_mesh bit for bit, and objects
apart in the picture look exactly as each rendered alone in its own material."""

from __future__ import annotations

import numpy as np
import pytest

from meshlight.assembly import build_world, prepare_mesh, render
from meshlight.errors import MeshlightError
from meshlight.mesh import Mesh
from meshlight.renderer.pipeline import render_mesh, render_world
from meshlight.renderer.world import World, WorldObject
from meshlight.scene import Material, Scene
from meshlight.transforms import model_matrix

RED = {"diffuse": [0.9, 0.2, 0.1], "specular": [0.7, 0.7, 0.7], "shininess": 20.0}
BLUE = {"diffuse": [0.1, 0.3, 0.9], "emission": [0.05, 0.0, 0.0]}
GREEN = {"diffuse": [0.2, 0.9, 0.3], "ambient": [0.4, 0.4, 0.4]}


def _scene(shading, **more):
    return Scene.from_dict(
        {
            "image": {"width": 96, "height": 64},
            "camera": {"eye": [0.0, 0.5, 5.0]},
            "render": {"shading": shading},
            "lights": [{"position": [0.5, 1.0, 1.0, 0.0]}, {"position": [1, 1, 2, 1]}],
            "objects": [
                {
                    "mesh": {"sphere": {"level": 2}},
                    "translate": [-1.1, 0.0, 0.0],
                    "scale": [0.8, 0.6, 0.7],
                    "material": RED,
                },
                {
                    "mesh": {"box": {"subdivisions": 2}},
                    "translate": [1.1, 0.0, 0.0],
                    "rotate": [[30, 0, 1, 0], [20, 1, 0, 0]],
                    "scale": 0.6,
                    "material": BLUE,
                    "back_material": GREEN,
                },
            ],
            **more,
        }
    )


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_the_one_object_world_is_render_mesh(shading):
    scene = Scene.from_dict(
        {"image": {"width": 64, "height": 64}, "render": {"shading": shading}, "mesh": {}}
    )
    mesh = prepare_mesh(scene)
    a = render_mesh(scene, mesh)
    b = render_world(scene, World((WorldObject(mesh),)))
    c = render(scene)
    for im in (b, c):
        assert np.array_equal(a.rgb, im.rgb) and np.array_equal(a.mask, im.mask)


def test_a_world_renders_its_meshes_as_they_were_when_it_was_made():
    """A world of meshes with writeable arrays renders them as they were when it was made,
    before and after the caller changes those arrays in place (it keeps copies: its merged
    and placed meshes, built on first use, are never of the changed arrays, nor of both)."""
    scene = _scene("gouraud")
    built = build_world(scene)
    expected = render(scene, built)
    arrays = [(o.mesh.vertices.copy(), o.mesh.normals.copy()) for o in built.objects]
    world = World(
        tuple(
            WorldObject(mesh, o.model, o.material, o.back_material)
            for o, (V, N) in zip(built.objects, arrays, strict=True)
            for mesh in [Mesh(V, o.mesh.faces, N, o.mesh.normal_faces)]
        )
    )
    for step in range(2):
        arrays[step][0][:] *= 0.5
        im = render(scene, world)
        assert np.array_equal(im.rgb, expected.rgb) and np.array_equal(im.mask, expected.mask)


@pytest.mark.parametrize("two_side", [False, True])
@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_objects_apart_look_as_each_alone_in_its_material(shading, two_side):
    scene = _scene(shading, light_model={"two_side": two_side})
    world = build_world(scene)
    together = render(scene, world)
    assert np.array_equal(together.rgb, render(scene).rgb)
    covered = 0
    for o in world.objects:  # closed objects seen from outside: front faces only
        alone = scene.replace(objects=(), material=o.material)
        im = render_mesh(alone, o.world_mesh)
        mask = im.mask == 1
        assert np.array_equal(together.mask[mask], im.mask[mask])
        assert np.array_equal(together.rgb[mask], im.rgb[mask])
        covered += mask.sum()
    assert covered > 1000 and together.mask.sum() == covered


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_back_material_shows_on_back_faces_with_two_sided_lighting(shading):
    # a quad turned half round turns its back to the camera: GL_BACK's colour
    obj = {
        "mesh": {"plane": {}},
        "rotate": [180.0, 0.0, 1.0, 0.0],
        "material": {"diffuse": [1.0, 0.0, 0.0], "ambient": [0, 0, 0]},
        "back_material": {"diffuse": [0.0, 0.5, 0.0], "ambient": [0, 0, 0]},
    }
    d = {
        "image": {"width": 64, "height": 64},
        "render": {"shading": shading},
        "light_model": {"two_side": True, "ambient": [0, 0, 0]},
        "objects": [obj],
    }
    im = render(Scene.from_dict(d))
    lit = im.rgb[im.mask == 1]
    assert len(lit) == 60 * 60
    assert np.abs(lit - [0.0, 0.5, 0.0]).max() < 1e-6  # the headlight, straight on: n . l = 1
    d["light_model"]["two_side"] = False  # one-sided: culled (back faces are not drawn)
    assert render(Scene.from_dict(d)).mask.sum() == 0


def test_refinement_is_for_the_view_of_the_placed_object():
    # a small sphere far off-centre refined for where it is: as refining the same sphere
    # built in place (world coordinates) would, within the silhouette bound
    d = {
        "image": {"width": 96, "height": 96},
        "objects": [
            {
                "mesh": {"sphere": {"level": 1}, "refine_silhouette": {"max_error_px": 0.5}},
                "translate": [0.8, 0.5, 0.0],
                "scale": 0.3,
            }
        ],
    }
    scene = Scene.from_dict(d)
    (o,) = build_world(scene).objects
    plain = build_world(scene.with_overrides({"objects.0.mesh.refine_silhouette": None}))
    assert o.mesh.n_faces > plain.objects[0].mesh.n_faces
    assert np.array_equal(o.model, model_matrix((0.8, 0.5, 0.0), (), (0.3, 0.3, 0.3)))


def test_a_world_object_without_normals_is_refused_by_name():
    from meshlight.geometry.sphere import sphere

    bare = WorldObject(sphere("icosahedron", level=1), name="bare")
    with pytest.raises(MeshlightError, match="has no normals"):
        render_world(Scene(), World((bare,)))


def test_a_material_palette_row_per_object():
    scene = _scene("gouraud")
    world = build_world(scene)
    front, back = world.palettes(scene.material)
    assert front == (Material(**RED), Material(**BLUE))
    assert back == (Material(**RED), Material(**GREEN))


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_lighting_a_material_at_a_time_is_lighting_each_point_in_its_own(shading, monkeypatch):
    # the palette lit in runs of one material (many points) or by each point's row (few)
    from meshlight.renderer.shaders import inputs

    scene = _scene(shading, light_model={"two_side": True})
    world = build_world(scene)
    monkeypatch.setattr(inputs, "RUN_POINTS", 0)
    runs = render(scene, world)
    monkeypatch.setattr(inputs, "RUN_POINTS", 10**9)
    arrays = render(scene, world)
    assert np.array_equal(runs.mask, arrays.mask) and runs.mask.sum() > 1000
    assert np.array_equal(runs.rgb, arrays.rgb)


@pytest.mark.parametrize("two_side", [False, True])
def test_a_worlds_vertex_rows_are_those_its_faces_give(two_side):
    # render_world says each vertex's object (MergedWorld.vertex_object), which Gouraud
    # shading otherwise finds from the visible faces' corners
    scene = _scene("gouraud", light_model={"two_side": two_side})
    world = build_world(scene)
    merged = world.merged
    assert np.array_equal(
        merged.vertex_object[merged.mesh.faces], np.tile(merged.face_object, (3, 1)).T
    )
    front, back = world.palettes(scene.material)
    found = render_mesh(
        scene, merged.mesh, materials=front, back_materials=back, face_material=merged.face_object
    )
    given = render_world(scene, world)
    assert np.array_equal(found.rgb, given.rgb) and found.mask.sum() > 1000


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_objects_in_one_material_are_their_merged_mesh_bit_for_bit(shading):
    scene = _scene(shading)
    objects = [{**o, "material": RED} for o in scene.to_dict()["objects"]]
    objects[1].pop("back_material")
    scene = Scene.from_dict({**scene.to_dict(), "objects": objects})
    world = build_world(scene)
    a = render_world(scene, world)
    b = render_mesh(scene.replace(objects=(), material=Material(**RED)), world.merged.mesh)
    assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.mask, b.mask)


@pytest.mark.parametrize("samples", [1, 2])
@pytest.mark.parametrize("two_side", [False, True])
def test_pixels_lit_in_runs_of_one_material_light_bit_for_bit_as_one_by_one(
    two_side, samples, monkeypatch
):
    # Phong lights the rasterizer's runs of one material (ShadingInputs.pixel_runs: a
    # specular and two matte materials, so some runs have no specular term, shininesses 20
    # and 0), blocks of several runs at a time (light_chunk 37: many of them), the same
    # bits as each pixel with its own material's row
    from meshlight.renderer.context import Renderer
    from meshlight.renderer.shaders.inputs import ShadingInputs
    from meshlight.renderer.tuning import Tuning

    scene = _scene("phong", light_model={"two_side": two_side})
    scene = scene.with_overrides({"image.samples": samples})
    world = build_world(scene)
    runs = render_world(scene, world)
    small = render_world(scene, world, renderer=Renderer(Tuning(light_chunk=37), poison=True))
    monkeypatch.setattr(ShadingInputs, "pixel_runs", None)
    one_by_one = render_world(scene, world)
    assert np.array_equal(runs.rgb, one_by_one.rgb) and runs.mask.sum() > 1000
    assert np.array_equal(small.rgb, one_by_one.rgb)


def test_a_rendered_worlds_face_rows_go_with_it():
    import gc
    import weakref

    scene = Scene.from_dict(
        {
            "image": {"width": 16, "height": 12},
            "render": {"shading": "phong"},
            "objects": [
                {"mesh": {"sphere": {"level": 1}}, "material": RED},
                {"mesh": {"sphere": {"level": 1}}, "translate": [1.0, 0.0, 0.0]},
            ],
        }
    )
    world = build_world(scene)
    render(scene, world)
    rows = weakref.ref(world.merged.face_object)
    del world
    gc.collect()
    assert rows() is None


def test_a_simplify_error_names_the_object_and_its_key(tmp_path):
    """An object whose mesh has only zero-area faces said 'simplify: flat has only
    zero-area faces': which object of the scene, from which key, it did not say (a file's
    errors are told at its mesh.path)."""
    from meshlight.io import save_mesh

    flat = Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]]), np.array([[0, 1, 2]]))
    save_mesh(flat, tmp_path / "flat.obj")
    path = tmp_path / "objects.toml"
    path.write_text(
        '[[objects]]\nmesh = { sphere = {} }\n[[objects]]\nmesh = { path = "flat.obj", '
        "simplify = { ratio = 0.5 } }\n"
    )
    words = rf"^{path}: objects\[1\]\.mesh\.simplify: flat has only zero-area faces, nothing "
    with pytest.raises(MeshlightError, match=words):
        build_world(Scene.from_toml(path))
    one = tmp_path / "one.toml"
    one.write_text('[mesh]\npath = "flat.obj"\nsimplify = { faces = 4 }\n')
    with pytest.raises(MeshlightError, match=rf"^{one}: mesh\.simplify: flat has only"):
        prepare_mesh(Scene.from_toml(one))
