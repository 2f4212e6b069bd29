"""The study's surface axis: sphere, ellipsoid, torus and Loop limit surfaces as rows, their
scenes, ids and errors, and measured rows against each surface's reference."""

from __future__ import annotations

import argparse

import pytest

import meshlight
from meshlight.analysis.convergence import series_order
from meshlight.analysis.rows import METRICS, series
from meshlight.analysis.study import study
from meshlight.analysis.study_spec import StudySpec
from meshlight.errors import MeshlightError
from meshlight.io import save_mesh
from meshlight_cli import study as cli

SURFACES = ["sphere", "ellipsoid:1.5:1:0.75", "torus:1:0.25"]


@pytest.fixture(scope="module")
def octahedron(tmp_path_factory):
    path = tmp_path_factory.mktemp("loop") / "octa.obj"
    save_mesh(meshlight.sphere("octahedron", level=0), path)
    return path


def _axes(**more):
    return {
        "base": ["icosahedron", "uv", "lattice"],
        "level": [1, 2],
        "uv": [[8, 16], [16, 32]],
        "normals": ["max"],
        "shading": ["phong"],
        **more,
    }


def test_each_surface_sweeps_the_bases_it_takes_and_keeps_the_sphere_ids(octahedron):
    surfaces = [*SURFACES, f"loop:{octahedron}"]
    spec = StudySpec.from_dict({"kind": "synthetic", "axes": _axes(surface=surfaces)})
    rows = spec.rows()
    got = [(r.params["surface"].partition(":")[0], r.params["base"]) for r in rows]
    # sphere, ellipsoid: icosahedron levels 1, 2 + two UV grids; torus: two UV grids + the
    # lattice at each distinct slices; loop: Loop levels 1, 2
    assert got == [
        *[("sphere", "icosahedron")] * 2, *[("sphere", "uv")] * 2,
        *[("ellipsoid", "icosahedron")] * 2, *[("ellipsoid", "uv")] * 2,
        *[("torus", "uv")] * 2, *[("torus", "lattice")] * 2,
        *[("loop", "loop")] * 2,
    ]  # fmt: skip
    assert len({r.id for r in rows}) == len(rows) == 14
    assert [r.params["slices"] for r in rows if r.params["base"] == "lattice"] == [16, 32]
    assert rows[-1].params["surface"] == f"loop:{octahedron}"
    assert rows[-1].scene["mesh"]["path"] == str(octahedron)
    assert "sphere" not in rows[-1].scene["mesh"]
    torus = next(r for r in rows if r.params["base"] == "lattice")
    assert torus.scene["mesh"]["surface"] == {
        "kind": "torus", "major": 1.0, "minor": 0.25, "base": "lattice", "slices": 16
    }  # fmt: skip
    # the sphere's rows are the rows of the same study without the axis
    plain = StudySpec.from_dict({"kind": "synthetic", "axes": _axes(base=["icosahedron", "uv"])})
    assert [r.id for r in plain.rows()] == [r.id for r in rows[:4]]
    assert {r.params["surface"] for r in plain.rows()} == {"sphere"}


def test_the_surface_flag_reads_as_the_study_file_does(octahedron):
    parser = argparse.ArgumentParser()
    cli.add_arguments(parser)
    text = f"sphere,torus:1:0.25,loop:{octahedron}"
    args = parser.parse_args(["--out", "x", "--surface", text, "--base", "uv,icosahedron"])
    spec = cli.build_spec(args)
    assert spec.axes["surface"] == ["sphere", "torus:1:0.25", f"loop:{octahedron}"]
    from_file = StudySpec.from_dict(
        {"axes": {"surface": text.split(","), "base": ["uv", "icosahedron"]}}
    )
    assert from_file.axes == spec.axes


@pytest.mark.parametrize(
    "axes, words",
    [
        ({"surface": ["ellipse:1"]}, "axes.surface: 'ellipse:1' is not one of sphere, "
         "ellipsoid:A:B:C (three semi-axes), torus:R:r (major and minor radius), loop:PATH"),
        ({"surface": ["torus:1"]}, "axes.surface: 'torus:1': write torus:R:r"),
        ({"surface": [3]}, "axes.surface: entries are sphere, ellipsoid:A:B:C"),
        ({"surface": ["ellipsoid:1:0:1"]}, "axes.surface.axes: semi-axes must lie in (0, 1e+15]"),
        ({"surface": ["torus:1:1.5"], "base": ["uv"]},
         "axes.surface.minor: minor 1.5 >= major 1 makes a self-intersecting torus"),
        ({"surface": ["loop:nothing.obj"]}, "axes.surface: loop:nothing.obj:"),
        ({"surface": ["loop:"]}, "axes.surface: 'loop:': write loop:PATH"),
        ({"surface": ["sphere"], "base": ["lattice"]},
         "axes.base: 'lattice' tessellates none of the surfaces swept (sphere takes "
         "tetrahedron, octahedron, icosahedron, uv)"),
        ({"surface": ["sphere", "torus:1:0.25"], "base": ["icosahedron"]},
         "axes.surface: torus:1:0.25 has no tessellation; give axes.base one of uv, lattice"),
        ({"surface": ["torus:1:0.25"], "base": ["uv"], "uv": [[2, 8]]},
         "axes.uv: stacks must lie in [3, 4096], got 2"),
    ],
)  # fmt: skip
def test_bad_surfaces_name_the_key(axes, words):
    with pytest.raises(MeshlightError) as info:
        StudySpec.from_dict({"axes": axes}, source="study.toml")
    assert str(info.value).startswith("study.toml: ")
    assert words in str(info.value)


def test_a_loop_surface_needs_a_closed_manifold_mesh_and_sane_levels(tmp_path, octahedron):
    m = meshlight.sphere("octahedron", level=0)
    save_mesh(meshlight.Mesh(m.vertices, m.faces[1:]), tmp_path / "open.obj")
    with pytest.raises(MeshlightError, match=r"axes.surface: loop:open.obj: the mesh is open"):
        StudySpec.from_dict({"axes": {"surface": ["loop:open.obj"]}}, base_dir=tmp_path)
    with pytest.raises(MeshlightError, match=r"axes.level: Loop levels of loop:.* must lie in"):
        StudySpec.from_dict({"axes": {"surface": [f"loop:{octahedron}"], "level": [9]}})
    with pytest.raises(MeshlightError, match='mesh.normals: "exact" needs mesh.sphere'):
        StudySpec.from_dict({"axes": {"surface": [f"loop:{octahedron}"], "normals": ["exact"]}})


def test_rows_on_each_surface_are_measured_against_its_reference(tmp_path, octahedron):
    """A torus (tilted, so the tube hides itself), an ellipsoid and a Loop surface at 64 px:
    every row measured; the torus's outline has inner contours the silhouette error leaves to
    the shading error; Max normals are exact on the sphere only; a Loop surface's silhouette
    is the coverage difference against its limit render."""
    spec = StudySpec.from_dict(
        {
            "repeats": 1,
            "images": False,
            "scene": {"image": {"width": 64, "height": 64}, "camera": {"eye": [0, 3.4, 0.6]}},
            "axes": {
                "surface": ["sphere", "ellipsoid:1.2:1:0.7", "torus:1:0.4", f"loop:{octahedron}"],
                "base": ["icosahedron", "uv"],
                "level": [2],
                "uv": [[8, 24]],
                "normals": ["max"],
                "shading": ["phong"],
            },
        }
    )
    rows = [r.flat() for r in study(spec, tmp_path / "out").rows]
    assert [r["status"] for r in rows] == ["ok"] * len(rows) == ["ok"] * 6
    by = {(r["surface"].partition(":")[0], r["base"]): r for r in rows}
    sphere, torus = by["sphere", "icosahedron"], by["torus", "uv"]
    assert sphere["normal_error_max_deg"] < 1e-6  # Max's weighting is exact on a sphere
    assert by["ellipsoid", "icosahedron"]["normal_error_max_deg"] > 0.1
    assert torus["inner_contour_px"] > 10 and torus["outline_px"] > 100
    assert by["ellipsoid", "uv"]["inner_contour_px"] == 0.0  # convex: no inner contour
    loop = by["loop", "loop"]
    assert loop["silhouette_max_px"] is None and 0 < loop[METRICS["silhouette"]] < 2
    assert loop["n_faces"] == 8 * 4**2


def test_torus_convergence_orders_flat_one_phong_two_with_exact_normals(tmp_path):
    spec = StudySpec.from_dict(
        {
            "repeats": 1,
            "images": False,
            "scene": {"image": {"width": 128, "height": 128}, "camera": {"eye": [0, 2.2, 2.6]}},
            "axes": {
                "surface": ["torus:1:0.4"],
                "base": ["uv"],
                "uv": [[6, 16], [12, 32], [24, 64]],
                "normals": ["exact"],
                "shading": ["flat", "phong"],
            },
        }
    )
    rows = [r.flat() for r in study(spec, tmp_path / "out", jobs=2).rows]
    orders = {g[0]["shading"]: series_order(g, METRICS["rms"]).order for g in series(rows).values()}
    assert 0.8 <= orders["flat"] <= 1.2
    assert 1.7 <= orders["phong"] <= 2.3
