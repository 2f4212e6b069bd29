"""The Mesh and Sphere records refuse what NumPy would coerce silently."""

import numpy as np
import pytest

from meshlight.errors import MeshlightError
from meshlight.mesh import Mesh, Sphere, unsigned_max
from meshlight.mesh import frozen as is_frozen

V = np.eye(3)


@pytest.mark.parametrize(
    "faces, match",
    [
        (
            [[0.4, 1.6, 2.2]],
            "faces must be integer vertex indices, got dtype float64",
        ),  # issue 10.9
        ([[0.0, 1.0, 2.0]], "convert with np.rint"),  # whole floats too: say how
        ([["0", "1", "2"]], "faces must be integer vertex indices, got dtype <U1"),
        ([[True, False, True]], "faces must be integer vertex indices, got dtype bool"),
        (np.array([[0, 1.5, 2]], dtype=object), "got dtype object"),
        ([[0, 1], [2]], "faces must be a rectangular array of numbers"),
    ],
)
def test_faces_that_are_not_integers_are_refused(faces, match):
    with pytest.raises(MeshlightError, match=match):
        Mesh(V, faces)


@pytest.mark.parametrize(
    "vertices, match",
    [
        ([["0", "0", "1"]], "vertices must be real numbers, got dtype <U1"),
        ([[1j, 0, 0]], "got dtype complex128"),
        ([[True, False, True]], "got dtype bool"),
    ],
)
def test_vertices_that_are_not_real_numbers_are_refused(vertices, match):
    with pytest.raises(MeshlightError, match=match):
        Mesh(vertices, np.empty((0, 3), dtype=np.int64))
    with pytest.raises(MeshlightError, match=match.replace("vertices", "normals")):
        Mesh(V, [[0, 1, 2]], normals=vertices * 3 if isinstance(vertices, list) else vertices)


def test_what_is_accepted_keeps_its_values():
    for faces in (
        [[0, 1, 2]],
        np.array([[0, 1, 2]], dtype=np.uint8),
        np.array([[0, 1, 2]], dtype=object),
    ):
        mesh = Mesh(V, faces)
        assert mesh.faces.dtype == np.int64 and mesh.faces.tolist() == [[0, 1, 2]]
    assert Mesh(V, np.empty((0, 3))).n_faces == 0  # an empty float array is no coercion
    assert Mesh(V.astype(np.float32), [[0, 1, 2]]).vertices.dtype == np.float64


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"radius": 0.0}, "radius must be finite and > 0"),
        ({"radius": float("nan")}, "radius must be finite and > 0"),
        ({"radius": "1"}, "radius must be a number"),
        ({"center": (0.0, 0.0)}, "center must be 3 finite numbers"),
        ({"center": (0.0, 0.0, float("inf"))}, "center must be 3 finite numbers"),
    ],
)
def test_bad_spheres_are_refused(kwargs, match):
    with pytest.raises(MeshlightError, match=match):
        Sphere(**kwargs)


def test_sphere_normals_at_any_scale_and_none_at_the_centre():
    s = Sphere(radius=1e300)
    points = [[1e300, 0, 0], [0, -1e308, 1e308], [1e-320, 0, 0], [0, 3e-200, 4e-200]]
    expected = [[1, 0, 0], [0, -np.sqrt(0.5), np.sqrt(0.5)], [1, 0, 0], [0, 0.6, 0.8]]
    np.testing.assert_allclose(s.normals_at(points), expected, rtol=0, atol=2e-16)
    with pytest.raises(MeshlightError, match="point 1 .* lies at the centre"):
        Sphere(center=(1.0, 2.0, 3.0)).normals_at([[0, 0, 0], [1, 2, 3]])


def test_vertex_colours_are_checked_and_get_alpha_one():
    V, F = np.eye(3), np.array([[0, 1, 2]])
    m = Mesh(V, F, colors=[[1, 0, 0], [0, 1, 0], [0, 0, 1]])
    assert m.colors.shape == (3, 4) and (m.colors[:, 3] == 1.0).all()
    assert m.with_normals(np.eye(3)).colors is m.colors  # carried by copies
    for bad, words in (([[1, 0, 0]] * 2, r"\(3, 3\) or \(3, 4\)"), ([[2, 0, 0]] * 3, r"\[0, 1\]"),
                       ([[np.nan, 0, 0]] * 3, r"\[0, 1\]")):  # fmt: skip
        with pytest.raises(MeshlightError, match=words):
            Mesh(V, F, colors=bad)


def _square(**fields) -> Mesh:
    V = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]])
    F = np.array([[0, 1, 2], [2, 1, 3]])
    return Mesh(V, F, normals=np.tile([0.0, 0.0, 1.0], (4, 1)), **fields)


def test_a_frozen_mesh_is_read_only_and_checked_once():
    mesh = _square()
    views = Mesh(mesh.vertices, np.concatenate([mesh.faces] * 2)[:2], mesh.normals)
    frozen = views.frozen()
    assert (
        all(is_frozen(a) for a in (frozen.vertices, frozen.faces, frozen.normals))
        and frozen.frozen() is frozen
    )
    assert np.array_equal(frozen.faces, mesh.faces) and frozen.faces.base is None  # a copy
    with pytest.raises(ValueError, match="read-only"):
        frozen.vertices[0, 0] = np.nan
    # remembered: the check reads nothing (an array changed behind its flag is not seen)
    frozen.vertices.flags.writeable = True
    frozen.vertices[0, 0] = np.nan
    frozen.vertices.flags.writeable = False
    frozen.check()
    # but an array made writeable (and changed), or another one put in its place, is
    frozen.vertices.flags.writeable = True
    with pytest.raises(MeshlightError, match="mesh: 1 vertices have NaN or infinite"):
        frozen.check()
    other = _square().frozen()
    object.__setattr__(other, "faces", np.array([[0, 1, 2], [2, 1, 4]]))
    with pytest.raises(MeshlightError, match=r"face indices must lie in \[0, 3\]"):
        other.check()


def test_a_writeable_mesh_is_checked_every_time():
    mesh = _square()
    mesh.check()
    mesh.normals[1, 2] = np.inf
    with pytest.raises(MeshlightError, match="normals contain NaN or infinite"):
        mesh.check()
    mesh.normals[1, 2] = 1.0
    mesh.faces[0, 0] = -1
    with pytest.raises(MeshlightError, match="face indices"):
        mesh.check()


@pytest.mark.parametrize(
    "field, row, column, value",
    [
        ("vertices", 1, 0, np.nan),
        ("vertices", 3, 2, -np.inf),
        ("normals", 2, 1, np.inf),
        ("faces", 1, 2, -1),
        ("faces", 0, 0, 4),
    ],
)
def test_check_refuses_what_construction_refuses_in_the_same_words(field, row, column, value):
    """(check had its own copies of the checks, in other words: "vertex positions contain
    NaN", "face indices must lie in [0, 3]" without what was found.)"""
    arrays = {k: getattr(_square(), k).copy() for k in ("vertices", "faces", "normals")}
    arrays[field][row, column] = value
    with pytest.raises(MeshlightError) as built:
        Mesh(**arrays)
    mesh = _square()
    getattr(mesh, field)[row, column] = value
    with pytest.raises(MeshlightError) as checked:
        mesh.check()
    assert str(checked.value) == str(built.value)
    assert str(built.value).startswith("mesh: ") and "\n" not in str(built.value)


def test_unsigned_max_takes_negative_indices_as_huge():
    assert unsigned_max(np.array([[0, 5], [2, 1]])) == 5
    assert unsigned_max(np.array([3, -1])) == 2**64 - 1
    assert unsigned_max(np.array([3, -2], dtype=np.int32)) == 2**32 - 2
    assert unsigned_max(np.arange(6)[::2]) == 4  # (a strided view)
    assert unsigned_max(np.empty((0, 3), dtype=np.int64)) == -1  # within every range


def test_frozen_needs_every_base_read_only():
    a = np.zeros((4, 3))
    view = a[1:]
    view.flags.writeable = False
    assert not is_frozen(view)  # a is writeable: view's values can change
    a.flags.writeable = False
    assert is_frozen(view) and is_frozen(a)


def test_preparing_a_callers_mesh_leaves_its_arrays_writeable():
    import meshlight
    from meshlight.geometry.sphere import sphere

    built = sphere("icosahedron", 1)
    V, F = built.vertices.copy(), built.faces.copy()
    theirs = Mesh(V, F)
    assert theirs.vertices is V  # (a contiguous float64 array is kept, not copied)
    prepared = meshlight.prepare_mesh(meshlight.default_scene(), built=(theirs, None))
    assert V.flags.writeable and F.flags.writeable  # the caller's arrays as they were
    assert all(is_frozen(a) for a in (prepared.vertices, prepared.faces, prepared.normals))
    assert np.array_equal(prepared.vertices, V) and np.array_equal(prepared.faces, F)
    V[0] = 0.0  # the caller may change theirs; the prepared mesh keeps its values
    assert not np.array_equal(prepared.vertices, V)


def test_arrays_over_a_memory_map_are_never_taken_as_frozen(tmp_path):
    # a read-only memory map's values change when the file does (here through a second,
    # writeable map of it): a mesh over it is checked every time, and frozen() copies it
    path = tmp_path / "v.f64"
    _square().vertices.tofile(path)
    mine = np.memmap(path, dtype=np.float64, mode="r", shape=(4, 3))
    theirs = np.memmap(path, dtype=np.float64, mode="r+", shape=(4, 3))
    mesh = Mesh(mine, _square().faces, _square().normals)
    assert not mine.flags.writeable and not is_frozen(mesh.vertices)
    prepared = mesh.frozen()
    mesh.check()
    theirs[0, 0] = np.nan
    theirs.flush()
    with pytest.raises(MeshlightError, match="1 vertices have NaN or infinite"):
        mesh.check()
    prepared.check()  # (its own copy, made before)
    assert np.isfinite(prepared.vertices).all()


def test_subclass_and_buffer_views_are_frozen_only_down_to_a_read_only_owner():
    class Tracked(np.ndarray):
        pass

    a = np.zeros((4, 3))
    t = a.view(Tracked)
    t.flags.writeable = False
    mesh = Mesh(t, [[0, 1, 2]])
    assert not is_frozen(mesh.vertices)  # (a, its owner, is writeable)
    a.flags.writeable = False
    assert is_frozen(Mesh(t, [[0, 1, 2]]).vertices)
    raw = np.frombuffer(bytes(96), dtype=np.float64).reshape(4, 3)
    assert not raw.flags.writeable and not is_frozen(raw)  # memory of a bytes object


def test_a_view_made_before_freezing_cannot_change_a_checked_mesh():
    V = _square().vertices.copy()
    early = V[:]  # writeable, and stays so when V is made read-only
    mesh = Mesh(V, _square().faces, _square().normals).frozen()
    mesh.check()
    early[0, 0] = np.nan  # changes V, not the frozen mesh's copy
    assert np.isnan(V[0, 0]) and V.flags.writeable and np.isfinite(mesh.vertices).all()
    mesh.check()


def test_coordinates_held_as_objects_convert_when_they_are_real_numbers():
    """Vertices as Python objects that convert (Fraction, Decimal) are read as raycast's
    origins are (one check for both: mesh.as_array); booleans and text among them are not."""
    from decimal import Decimal
    from fractions import Fraction

    exact = np.array([[Fraction(1, 2), Decimal("0.25"), 0], [1, 0, 0], [0, 1, 0]], dtype=object)
    assert Mesh(exact, [[0, 1, 2]]).vertices[0].tolist() == [0.5, 0.25, 0.0]
    for bad in (True, "1"):
        mixed = exact.copy()
        mixed[1, 1] = bad
        with pytest.raises(MeshlightError, match="vertices must be real numbers, got dtype object"):
            Mesh(mixed, [[0, 1, 2]])
