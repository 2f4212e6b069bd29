import numpy as np
import pytest

from meshlight import io
from meshlight.geometry.sphere import sphere
from meshlight.geometry.subdivide import subdivide_loop, subdivide_midpoint
from meshlight_cli.main import main


def run(capsys, *argv):
    try:
        code = main(["subdivide", *argv])
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    out, err = capsys.readouterr()
    return code, dict(line.split(": ", 1) for line in out.splitlines()), err


@pytest.mark.parametrize(
    "args, expected",
    [
        (["icosahedron", "--level", "2"], sphere("icosahedron", level=2, radius=2.0)),
        (["octahedron", "--frequency", "3"], sphere("octahedron", frequency=3, radius=2.0)),
        (["uv", "--stacks", "5", "--slices", "7"], sphere("uv", stacks=5, slices=7, radius=2.0)),
    ],
)
def test_sphere_round_trip(tmp_path, capsys, args, expected):
    path = tmp_path / "sphere.obj"  # OBJ keeps 17 significant digits: exact round trip
    code, out, err = run(capsys, *args, "--radius", "2", "-o", str(path))
    assert code == 0, err
    n_edges = 3 * expected.n_faces // 2
    assert out == {
        "mesh": expected.name,
        "V": str(expected.n_vertices),
        "E": str(n_edges),
        "F": str(expected.n_faces),
        "euler_characteristic": "2",
        "output": str(path.resolve()),
    }
    loaded = io.load_mesh(path)
    np.testing.assert_array_equal(loaded.faces, expected.faces)
    np.testing.assert_allclose(loaded.vertices, expected.vertices, rtol=0, atol=1e-12)


@pytest.mark.parametrize("scheme", ["midpoint", "loop"])
def test_mesh_file_round_trip(tmp_path, capsys, scheme):
    src, dst = tmp_path / "in.obj", tmp_path / "out.obj"
    base = sphere("icosahedron", level=1)
    io.save_mesh(base, src)
    code, out, err = run(
        capsys, "--mesh", str(src), "--levels", "2", "--scheme", scheme, "-o", str(dst)
    )
    assert code == 0, err
    loaded = io.load_mesh(src)
    fn = subdivide_loop if scheme == "loop" else subdivide_midpoint
    V, F = fn(loaded.vertices, loaded.faces, levels=2)
    assert (out["V"], out["F"], out["euler_characteristic"]) == (str(len(V)), str(len(F)), "2")
    result = io.load_mesh(dst)
    np.testing.assert_array_equal(result.faces, F)
    np.testing.assert_allclose(result.vertices, V, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "args, message, status",
    [
        (["icosahedron", "--level", "11"], "--max-faces", 1),  # a request past a limit
        (["icosahedron", "--level", "3", "--max-faces", "100"], "1,280 faces", 1),
        (["dodecahedron"], "invalid choice: 'dodecahedron'", 2),  # the command line is wrong
        (["icosahedron", "--stacks", "4"], "--stacks only applies to the uv base", 2),
        (["icosahedron", "--levels", "2"], "--levels only applies to --mesh", 2),
        (["uv", "--level", "2"], "--level only applies to the polyhedra", 2),
        (["icosahedron", "--stacks", "4", "--slices", "8"], "--stacks, --slices only apply", 2),
        ([], "exactly one", 2),
        (["icosahedron", "--mesh", "x.ply"], "exactly one", 2),
        (["icosahedron", "--level", "10000"], "more than 2**62", 1),  # issue 10, item 3
        (["icosahedron", "--level", "40"], "more than 2**62", 1),  # well-formed, too big
        # a count below its least, a radius not > 0: the flag's usage error (they said
        # 'sphere: level must be >= 0, got -1' and exited 1)
        (["icosahedron", "--level", "-1"], "subdivide: --level must be an integer >= 0", 2),
        (["octahedron", "--frequency", "0"], "--frequency must be an integer >= 1, got 0", 2),
        (["uv", "--stacks", "1"], "--stacks must be an integer >= 2, got 1", 2),
        (["uv", "--slices", "2"], "--slices must be an integer >= 3, got 2", 2),
        (["icosahedron", "--radius", "nan"], "--radius must be a finite number > 0", 2),
        (["icosahedron", "--max-faces", "0"], "--max-faces must be an integer >= 1", 2),
        (["--mesh", "x.ply", "--levels", "-1"], "--levels must be an integer >= 0, got -1", 2),
        # a flag that does not apply is named so even when its value is also out of range
        # (the range was checked first: '--stacks must be an integer >= 2, got 1')
        (["--mesh", "x.ply", "--stacks", "1"], "--stacks only applies to BASE", 2),
        (["--mesh", "x.ply", "--level", "-1"], "--level only applies to BASE", 2),
        (["icosahedron", "--stacks", "1"], "--stacks only applies to the uv base", 2),
        (["uv", "--frequency", "0"], "--frequency only applies to the polyhedra", 2),
        (["icosahedron", "--levels", "-1"], "--levels only applies to --mesh", 2),
    ],
)
def test_user_errors_are_one_line_without_output(tmp_path, capsys, args, message, status):
    path = tmp_path / "never.ply"
    code, out, err = run(capsys, *args, "-o", str(path))
    assert code == status
    assert err.startswith("error: ") and message in err and "Traceback" not in err
    assert len(err.splitlines()) == 1
    assert out == {}
    assert not path.exists()


def test_output_format_from_extension(tmp_path, capsys):
    path = tmp_path / "ico.ply"
    code, out, err = run(capsys, "icosahedron", "--level", "1", "-o", str(path))
    assert code == 0, err
    assert path.read_bytes().startswith(b"ply\n")
    expected = sphere("icosahedron", level=1)
    loaded = io.load_mesh(path)
    np.testing.assert_array_equal(loaded.faces, expected.faces)
    np.testing.assert_allclose(loaded.vertices, expected.vertices, rtol=0, atol=1e-6)


def test_mesh_options_reject_sphere_arguments(tmp_path, capsys):
    src = tmp_path / "in.ply"
    io.save_mesh(sphere("tetrahedron"), src)
    code, _, err = run(capsys, "--mesh", str(src), "--radius", "2", "-o", str(tmp_path / "o.ply"))
    assert code == 2 and "--radius only applies to BASE" in err


def test_a_100_gb_sphere_is_refused_with_its_prediction(tmp_path, capsys):
    path = tmp_path / "huge.ply"
    code, out, err = run(capsys, "icosahedron", "--level", "13", "-o", str(path))
    assert code == 1 and out == {} and not path.exists()
    assert "1,342,177,280 faces" in err and "GiB of memory" in err and "--max-faces" in err


def test_raising_max_faces_past_the_memory_is_still_refused(tmp_path, capsys, monkeypatch):
    from meshlight import memory

    monkeypatch.setattr(memory, "available_bytes", lambda: 2**30)  # 1 GiB free
    path = tmp_path / "huge.obj"
    code, out, err = run(
        capsys, "icosahedron", "--level", "10", "--max-faces", str(10**12), "-o", str(path)
    )
    assert code == 1 and out == {} and not path.exists()
    assert "20,971,520 faces" in err and "more than the 1.0 GiB of memory available" in err
    src = tmp_path / "in.ply"
    io.save_mesh(sphere("icosahedron"), src)
    code, out, err = run(
        capsys, "--mesh", str(src), "--levels", "9", "--scheme", "loop", "--max-faces",
        str(10**12), "-o", str(path),
    )  # fmt: skip
    assert code == 1 and "loop levels of 20 faces" in err and "1.0 GiB" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.ply"]
