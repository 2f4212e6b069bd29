"""``mesh.surface``: ellipsoid and torus scenes, from the file to the rendered image."""

import numpy as np
import pytest

from meshlight.errors import MeshlightError
from meshlight.scene import Scene
from meshlight.shapes import Ellipsoid, Torus

TORUS = {"kind": "torus", "major": 1.0, "minor": 0.3, "base": "lattice", "slices": 48}


def test_surface_tables_validate_fill_defaults_and_round_trip(tmp_path):
    s = Scene.from_dict({"mesh": {"surface": TORUS, "normals": "exact"}})
    assert s.mesh.sphere is None and s.mesh.surface.record() == Torus(major=1.0, minor=0.3)
    assert s.mesh.surface.stacks is None  # the lattice's rows follow from the radii
    e = Scene.from_dict({"mesh": {"surface": {"kind": "ellipsoid", "axes": [2, 1, 0.5]}}})
    assert (e.mesh.surface.base, e.mesh.surface.level) == ("icosahedron", 3)
    assert e.mesh.surface.record() == Ellipsoid(axes=(2.0, 1.0, 0.5))
    uv = Scene.from_dict({"mesh": {"surface": {"kind": "torus"}}}).mesh.surface
    assert (uv.base, uv.major, uv.minor, uv.stacks, uv.slices) == ("uv", 1.0, 0.25, 16, 32)
    for scene in (s, e):
        assert Scene.from_dict(scene.to_dict()) == scene
        assert Scene.from_toml(scene.save(tmp_path / "s.toml")) == scene
    # a source replaces the others
    assert s.with_overrides({"mesh.sphere": {"level": 2}}).mesh.surface is None
    assert Scene().with_overrides({"mesh.surface": TORUS}).mesh.sphere is None


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"kind": "ellipsoid", "axes": [1, 0, 1]}, r"axes: semi-axes must lie in \(0, "),
        ({"kind": "ellipsoid", "axes": [1, -2, 1]}, r"axes: semi-axes must lie in \(0, "),
        ({"kind": "ellipsoid"}, r"axes: an ellipsoid needs its semi-axes"),
        (
            {"kind": "ellipsoid", "axes": [1e308, 1, 1]},
            r"axes: semi-axes must lie in \(0, 1e\+15\]",
        ),
        ({"kind": "torus", "major": 1e308}, r"major: must lie in \(0, 1e\+15\]"),
        ({"kind": "torus", "minor": 0}, r"minor: must lie in \(0, 1e\+15\]"),
        ({"kind": "torus", "major": 1.0, "minor": 1.0}, r"minor: .*self-intersecting.*allow_s"),
        ({"kind": "torus", "axes": [1, 1, 1]}, r"axes: not used with kind = \"torus\""),
        ({"kind": "ellipsoid", "axes": [1, 1, 1], "major": 2.0}, r"major: not used"),
        ({"kind": "torus", "base": "lattice", "stacks": 4}, r"stacks: not used with base"),
        ({"kind": "cube"}, r"kind: must be one of \"ellipsoid\" \| \"torus\""),
    ],
)
def test_bad_surface_tables_are_one_line_errors(table, message):
    with pytest.raises(MeshlightError, match=message) as e:
        Scene.from_dict({"mesh": {"surface": table}})
    assert "\n" not in str(e.value) and "mesh.surface." in str(e.value)


def test_one_source_only_and_exact_normals():
    with pytest.raises(MeshlightError, match="give mesh.sphere or mesh.surface, not both"):
        Scene.from_dict({"mesh": {"surface": TORUS, "sphere": {"level": 1}}})
    spindle = {"kind": "torus", "major": 1.0, "minor": 1.2, "allow_self_intersection": True}
    assert Scene.from_dict({"mesh": {"surface": spindle}}).mesh.surface.minor == 1.2


def test_a_torus_scene_renders_and_measures_against_its_exact_reference():
    from meshlight.analysis.metrics import compare
    from meshlight.assembly import build_mesh, render
    from meshlight.renderer.reference import reference_surface, render_reference

    scene = Scene.from_dict(
        {
            "mesh": {"surface": {**TORUS, "slices": 256}, "normals": "exact"},
            "camera": {"eye": [0.0, -3.0, 2.0]},
            "image": {"width": 96, "height": 96},
            "render": {"shading": "phong"},
        }
    )
    mesh, original = build_mesh(scene)
    assert original is None and mesh.surface == reference_surface(scene)
    assert mesh.name.startswith("torus-1-0.3-lattice-")
    out = compare(render(scene), render_reference(scene), scene)
    assert out["shading_rms"] < 0.5 and out["silhouette_mean_px"] < 0.1


def test_shade_renders_a_torus_scene(tmp_path):
    from meshlight_cli.main import main

    path = Scene.from_dict({"mesh": {"surface": TORUS}}).save(tmp_path / "torus.toml")
    out = tmp_path / "torus.png"
    assert main(["shade", str(path), "-o", str(out), "--size", "48x40", "--fit"]) == 0
    from PIL import Image

    img = np.asarray(Image.open(out))
    assert img.shape == (40, 48, 3) and img.max() > 0


@pytest.mark.parametrize(
    ("mesh", "message"),
    [
        ({"plane": {}}, "not mesh.plane; put the plane in an [[objects]] entry"),
        ({"box": {}}, "not mesh.box; put the box in an [[objects]] entry"),
        ({"path": "ball.ply"}, "this scene has mesh.path = '"),
    ],
)
def test_a_scene_without_an_analytic_surface_is_refused_naming_its_source(mesh, message):
    from meshlight.renderer.reference import reference_surface

    with pytest.raises(MeshlightError) as e:
        reference_surface(Scene.from_dict({"mesh": mesh}))
    assert message in str(e.value)
