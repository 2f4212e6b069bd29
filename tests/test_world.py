"""renderer.world: objects placed by model matrices, normals by the inverse transpose."""

from __future__ import annotations

import numpy as np
import pytest

from meshlight.errors import MeshlightError
from meshlight.geometry.normals import compute_normals
from meshlight.geometry.sphere import sphere
from meshlight.mesh import Mesh
from meshlight.renderer.world import World, WorldObject
from meshlight.scene import Material


def _ball(level=2):
    m = sphere("icosahedron", level=level)
    return m.with_normals(m.vertices / np.linalg.norm(m.vertices, axis=1, keepdims=True))


def test_identity_keeps_the_mesh_itself():
    m = _ball().frozen()
    assert WorldObject(m).world_mesh is m
    assert World.of(m).merged.mesh is m


def test_a_world_keeps_read_only_copies_of_writeable_arrays():
    """A world remembers its merged and placed meshes: it keeps read-only copies of a mesh's
    writeable arrays, so changing them afterwards changes neither what it has built nor
    what it builds later (no stale half of an old mesh beside a new one)."""
    ball = _ball()
    V, N = ball.vertices.copy(), ball.normals.copy()
    m = Mesh(V, ball.faces, N)
    assert m.vertices is V  # (a Mesh keeps a caller's contiguous float64 array as it is)
    model = np.diag([2.0, 1.0, 1.0, 1.0])
    world = World((WorldObject(m), WorldObject(m, model)))
    merged = world.merged.mesh.vertices.copy()
    V *= 0.5
    N[:] = 0.0
    for o in world.objects:
        assert not o.mesh.vertices.flags.writeable and not np.shares_memory(o.mesh.vertices, V)
        assert np.array_equal(o.mesh.vertices, ball.vertices)
        assert np.array_equal(o.mesh.normals, ball.normals)
    assert np.array_equal(world.merged.mesh.vertices, merged)
    assert np.array_equal(world.objects[1].world_mesh.vertices[:, 0], 2.0 * ball.vertices[:, 0])
    # a world for one frame (render's of a mesh) keeps the mesh itself: no copy
    assert World.of(m, snapshot=False).objects[0].mesh is m


def test_non_uniform_scale_turns_sphere_normals_into_ellipsoid_normals():
    a, b, c = 3.0, 1.0, 0.5
    model = np.diag([a, b, c, 1.0])
    w = WorldObject(_ball(), model).world_mesh
    exact = w.vertices / np.array([a, b, c]) ** 2  # gradient of x^2/a^2 + y^2/b^2 + z^2/c^2
    exact /= np.linalg.norm(exact, axis=1, keepdims=True)
    assert np.abs(w.normals - exact).max() < 1e-12
    assert np.allclose(np.linalg.norm(w.normals, axis=1), 1.0, atol=1e-15)


def test_rigid_motion_moves_points_and_turns_normals():
    c, s = np.cos(0.3), np.sin(0.3)
    model = np.array([[c, -s, 0, 1.0], [s, c, 0, 2.0], [0, 0, 1, 3.0], [0, 0, 0, 1]])
    m = _ball(1)
    w = WorldObject(m, model).world_mesh
    assert np.allclose(w.vertices, m.vertices @ model[:3, :3].T + [1, 2, 3], atol=1e-15)
    assert np.allclose(w.normals, m.normals @ model[:3, :3].T, atol=1e-15)
    assert w.surface is None


@pytest.mark.parametrize(
    ("model", "message"),
    [
        (np.diag([1.0, 0.0, 1.0, 1.0]), "singular"),
        (np.eye(3), "4 x 4"),
        (np.full((4, 4), np.nan), "NaN"),
        (np.ones((4, 4)), "affine"),
    ],
)
def test_bad_model_matrices_are_refused_naming_the_object(model, message):
    with pytest.raises(MeshlightError, match=message) as e:
        WorldObject(_ball(0), model, name="objects[2]")
    assert "objects[2]" in str(e.value)


def test_merged_world_offsets_faces_and_normals_per_object():
    a = compute_normals(sphere("octahedron", level=0), "area")
    b = _ball(0)
    t = np.eye(4)
    t[:3, 3] = [5.0, 0.0, 0.0]
    world = World((WorldObject(a, material=Material(shininess=5.0)), WorldObject(b, t)))
    merged = world.merged
    assert merged.mesh.n_faces == a.n_faces + b.n_faces == 28
    assert merged.face_offset.tolist() == [0, 8, 28]
    assert np.bincount(merged.face_object).tolist() == [8, 20]
    np.testing.assert_array_equal(merged.mesh.vertices[a.n_vertices :], b.vertices + [5, 0, 0])
    np.testing.assert_array_equal(merged.mesh.faces[8:], b.faces + a.n_vertices)
    corners = merged.mesh.corner_normal_index()
    np.testing.assert_array_equal(merged.mesh.normals[corners[8:]], b.normals[b.faces])


def test_a_world_needs_objects_and_world_objects_need_meshes():
    with pytest.raises(MeshlightError, match="at least one object"):
        World(())
    with pytest.raises(MeshlightError, match="meshlight Mesh"):
        WorldObject(np.zeros((3, 3)))
    with pytest.raises(MeshlightError, match="Material"):
        WorldObject(Mesh(np.eye(3), [[0, 1, 2]]), material={"diffuse": 1})


def test_palettes_are_the_same_tuples_for_the_same_materials():
    # World.palettes hands a world's frames the same tuples (the shaders' caches find them
    # by identity), and made afresh for other materials, with their values
    red, blue = Material(diffuse=(1, 0, 0, 1)), Material(diffuse=(0, 0, 1, 1))
    w = World((WorldObject(_ball(), material=red), WorldObject(_ball())))
    scene_material = Material()
    first = w.palettes(scene_material)
    assert w.palettes(scene_material) is first
    assert first == ((red, scene_material), (red, scene_material))
    other = w.palettes(blue, back_material=red)
    assert other == ((red, blue), (red, red)) and other is not first
    assert w.palettes(Material()) == first  # equal, not the same: made again
    # (kept by identity for more than the last call: a world rendered in turn with two
    # materials kept making its palettes anew)
    assert w.palettes(scene_material) is first and w.palettes(blue, back_material=red) is other


def test_merged_rows_are_read_only():
    # a world's face and vertex objects are frozen, so the shaders check them once
    from meshlight.mesh import frozen

    merged = World((WorldObject(_ball()), WorldObject(_ball(1)))).merged
    for rows in (merged.face_object, merged.face_offset, merged.vertex_object):
        assert frozen(rows)
