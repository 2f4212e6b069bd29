"""The command line's one voice: exit status 2 for usage, 1 at run time, 130 interrupted;
one ``error:`` line, ``warning:`` lines without Python file paths, never a traceback."""

import os
import signal
import subprocess
import sys

import pytest

import meshlight_cli.info

PILLOW = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 3 2\n"  # a triangle and its reverse


@pytest.mark.parametrize(
    "argv, status, words",
    [
        (["shade", "--size", "8x8"], 2, "the following arguments are required: -o/--output"),
        (["shade", "-o", "x.png", "--shading", "toon"], 2, "invalid choice: 'toon'"),
        (["shade", "-o", "x.png", "--size", "8by8"], 2, "--size: expected WIDTHxHEIGHT"),
        (["shade", "-o", "x.jpg"], 2, "unknown image format '.jpg'"),
        (["shade", "-o", "x.png", "--samples", "0"], 2, "image.samples: must lie in [1, 16]"),
        (["info", "icosahedron:" + "9" * 5000], 2, "a count of 5,000 digits"),
        (["normals", "octahedron", "-o", "x.xyz"], 2, "unknown mesh format .xyz"),
        (["refine", "x.ply", "--max-error-px", "nan", "-o", "y.ply"], 2, "must be > 0 pixels"),
        # (it said the refinement 'would grow to about 414 faces', past max_faces = 0: exit 1)
        (["refine", "x.ply", "--max-faces", "0", "-o", "y.ply"], 2, "--max-faces must be an"),
        (["info", "{tmp}/missing.obj"], 1, "no such mesh file"),
        (["info", "icosahedron:99999999999999999999"], 1, "more than 2**62"),  # issue 10.3
        (["shade", "-o", "{tmp}/no/x.png"], 1, "no does not exist; create it first"),
        (["shade", "-o", "{tmp}"], 1, "is a folder; give a file name"),
        (["normals", "octahedron", "-o", "{tmp}"], 1, "is a folder; give a file name"),
        (["subdivide", "octahedron", "-o", "/sys/x.ply"], 1, "cannot write it"),
        (["study", "--out", "{tmp}/f", "--level", "1"], 1, "is a file, not a folder"),
    ],
)
def test_errors_are_one_line_with_their_status(tmp_path, cli, monkeypatch, argv, status, words):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "f").write_text("")
    code, out, err = cli(*(a.format(tmp=tmp_path) for a in argv))
    assert (code, out) == (status, "")
    assert err.startswith("error: ") and words in err and len(err.splitlines()) == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]  # nothing written


def test_shade_checks_its_output_before_rendering(tmp_path, cli, monkeypatch):
    import meshlight.assembly

    def never(*args, **kwargs):
        raise AssertionError("rendered before checking the output")

    monkeypatch.setattr(meshlight.assembly, "render", never)
    monkeypatch.setattr(meshlight.assembly, "prepare_mesh", never)
    for target in (tmp_path, "/sys/x.png", tmp_path / "no" / "x.png"):
        code, _, err = cli("shade", "-o", target)
        assert code == 1 and err.startswith("error: ")


def test_warnings_are_one_formatted_line_without_file_paths(tmp_path, cli):
    # issue 10, item 11: shade printed raw Python warnings ("...normals.py:300: Normal...")
    mesh = tmp_path / "pillow.obj"
    mesh.write_text(PILLOW)
    code, out, err = cli("shade", "--mesh", mesh, "-o", tmp_path / "x.png", "--size", "16x16")
    assert code == 0, err
    lines = err.splitlines()
    assert lines and all(line.startswith("warning: ") for line in lines), err
    assert "had no usable average" in err and ".py:" not in err and "warnings.warn" not in err


def test_messages_do_not_name_a_scene_the_user_never_gave(tmp_path, cli):
    code, _, err = cli("shade", "--mesh", tmp_path / "none.obj", "-o", tmp_path / "x.png")
    assert code == 1 and "default.toml" not in err and "none.obj: no such mesh file" in err
    code, _, err = cli("shade", "-o", tmp_path / "x.png", "--samples", "99")
    assert code == 2 and err.startswith("error: command line: image.samples")


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_an_interrupt_swallowed_by_a_finaliser_still_ends_with_130(cli, monkeypatch):
    # issue 10, item 10: Ctrl-C while a study drew its charts landed in a finaliser,
    # Python printed "Exception ignored ... KeyboardInterrupt", and the study exited 0
    class Finaliser:
        def __del__(self):
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(10**6):  # the handler runs here, inside the finaliser
                pass

    def command(args):
        Finaliser()  # collected at once: its __del__ swallows the KeyboardInterrupt
        print("done")
        return 0

    monkeypatch.setattr(meshlight_cli.info, "run", command)
    code, out, err = cli("info", "octahedron")
    assert code == 130 and out == "done\n" and err.splitlines()[-1] == "interrupted"
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # put back


def test_an_interrupt_ends_a_command_with_130(cli, monkeypatch):
    def command(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(meshlight_cli.info, "run", command)
    code, _, err = cli("info", "octahedron")
    assert code == 130 and err == "interrupted\n"


_SIGTERM_MID_WRITE = """
import os, signal, sys
import meshlight_cli.info
from meshlight.files import atomic_write
from meshlight_cli.main import main

def writer(tmp):
    tmp.write_bytes(b"half")
    os.kill(os.getpid(), signal.SIGTERM)
    for _ in range(10**6):  # the handler runs here
        pass
    tmp.write_bytes(b"all of it")

def command(args):
    atomic_write(sys.argv[1], writer)
    return 0

meshlight_cli.info.run = command
code = main(["info", "octahedron"])
assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # put back
sys.exit(code)
"""


def test_sigterm_ends_a_command_with_130_and_no_temporary_file(tmp_path):
    """SIGTERM killed every command but a study at once (exit 143 by the signal), an atomic
    write's temporary file left behind when it landed mid-write; now it is Ctrl-C's
    KeyboardInterrupt for every command: the write is abandoned cleanly, status 130. (In a
    process of its own: a SIGTERM not handled would end pytest.)"""
    run = subprocess.run(
        [sys.executable, "-c", _SIGTERM_MID_WRITE, str(tmp_path / "out.png")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 130 and run.stderr == "interrupted\n", run.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "size, samples, words",
    [
        ("16384x16384", "1", "268,435,456 samples (about 20.0 GiB of memory to render)"),
        ("8192x8192", "8", "4,294,967,296 samples (about 320.0 GiB"),  # issue 10, item 4
    ],
)
def test_images_past_their_sample_limit_are_refused_before_any_work(
    tmp_path, cli, monkeypatch, size, samples, words
):
    import meshlight.assembly

    def never(*args, **kwargs):
        raise AssertionError("built the mesh before checking the image size")

    monkeypatch.setattr(meshlight.assembly, "prepare_mesh", never)
    argv = ["shade", "--size", size, "--samples", samples, "-o", tmp_path / "x.png"]
    code, _, err = cli(*argv)
    assert code == 1 and words in err and "--max-samples" in err
    from meshlight import memory

    monkeypatch.setattr(memory, "available_bytes", lambda: 2**30)  # raised, the memory refuses
    code, _, err = cli(*argv, "--max-samples", 10**12)
    assert code == 1 and "more than the 1.0 GiB of memory available" in err
    # a limit below 1 refused every image as too big (exit 1): the flag's usage error
    code, _, err = cli(*argv, "--max-samples", 0)
    assert code == 2 and "--max-samples: give a number of samples >= 1, got 0" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("source", ["mesh", "scene"])
def test_refine_refuses_a_far_too_small_bound_in_the_first_passes(tmp_path, cli, source):
    from meshlight import io
    from meshlight.geometry.sphere import sphere

    if source == "mesh":
        io.save_mesh(sphere("icosahedron", level=3), tmp_path / "in.ply")
        given = tmp_path / "in.ply"
    else:  # a scene's own sphere, refined through its camera: the same prediction holds
        given = tmp_path / "scene.toml"
        given.write_text("[image]\nwidth = 4096\nheight = 4096\n")
    argv = ["refine", given, "--max-error-px", "1e-9", "-o", tmp_path / "r.ply"]
    code, _, err = cli(*argv)
    assert code == 1 and "refine passes: 0/40" in err and "refine passes: 3/40" not in err
    line = err.strip().splitlines()[-1]
    assert line.startswith("error: refine_silhouette: ") and "--max-error-px" in line
    assert "more than max_faces = 16,777,216" in line and "GiB of memory" in line
    assert not (tmp_path / "r.ply").exists()


def test_refine_predicts_each_pass_and_shows_its_progress(tmp_path, cli):
    from meshlight import io
    from meshlight.geometry.sphere import sphere

    io.save_mesh(sphere("icosahedron", level=1), tmp_path / "ico.ply")
    argv = ["refine", tmp_path / "ico.ply", "--max-error-px", "1e-9", "--max-faces", "5000"]
    code, _, err = cli(*argv, "-o", tmp_path / "r.ply")
    assert code == 1 and "refine passes: 0/40" in err
    assert "would grow to" in err and "more than max_faces = 5,000" in err
    assert not (tmp_path / "r.ply").exists()
