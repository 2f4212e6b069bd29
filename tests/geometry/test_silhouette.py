import warnings
from pathlib import Path

import numpy as np
import pytest

from meshlight.camera import CameraMatrices
from meshlight.errors import MeshlightError
from meshlight.geometry import topology as topo
from meshlight.geometry.pn_triangles import pn_edge_point
from meshlight.geometry.silhouette import (
    crossing_faces,
    facing,
    refine_silhouette,
    silhouette_edges,
)
from meshlight.geometry.sphere import sphere
from meshlight.mesh import Mesh, Sphere
from meshlight.scene import Scene

OCTA_V = np.array([[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
OCTA_F = np.array(
    [[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4], [1, 0, 5], [2, 1, 5], [3, 2, 5], [0, 3, 5]]
)


@pytest.fixture(scope="module")
def camera() -> CameraMatrices:
    """The default scene's camera: eye (0, 0, 4) looking at the origin, 30 degrees, 512 x 512."""
    s = Scene()
    return CameraMatrices.from_camera(s.camera, s.image.width, s.image.height)


def _assert_crack_free(mesh: Mesh, euler: int = 2) -> None:
    _, count = topo.edge_face_counts(mesh.faces)
    assert (count == 2).all()  # every edge still has exactly two faces: no T-junction
    assert topo.is_closed_manifold(mesh.faces)
    assert topo.is_consistently_oriented(mesh.faces)
    assert topo.euler_characteristic(mesh.vertices, mesh.faces) == euler


def _signed_volume(mesh: Mesh) -> float:
    a, b, c = (mesh.vertices[mesh.faces[:, k]] for k in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def test_facing_sign_convention():
    p = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    n = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    np.testing.assert_allclose(facing(p, n, [0.0, 0.0, 4.0]), [3.0, -5.0])


def test_octahedron_silhouette_from_above_is_its_equator():
    sil = silhouette_edges((OCTA_V, OCTA_F), [0.0, 0.0, 10.0])
    np.testing.assert_array_equal(sil, [[0, 1], [0, 3], [1, 2], [2, 3]])
    # from far along +x the silhouette is the square through +-y, +-z
    sil = silhouette_edges(Mesh(OCTA_V, OCTA_F), [10.0, 0.0, 0.0])
    np.testing.assert_array_equal(sil, [[1, 4], [1, 5], [3, 4], [3, 5]])


def test_sphere_silhouette_edges_lie_on_the_analytic_circle():
    m = sphere("icosahedron", level=4)
    eye = np.array([0.0, 0.0, 4.0])
    sil = silhouette_edges(m, eye)
    # the silhouette circle of a unit sphere seen from distance d: the plane z = 1 / d
    V = m.vertices
    h = np.linalg.norm(V[m.faces[:, 0]] - V[m.faces[:, 1]], axis=1).max()
    z = V[sil.ravel(), 2]
    assert len(sil) >= 60
    assert np.abs(z - 0.25).max() < h
    # they form closed curves: every silhouette vertex has an even number of them
    deg = np.bincount(sil.ravel(), minlength=len(V))
    assert (deg % 2 == 0).all()
    # ... and wrap all the way around the view axis
    az = np.arctan2(V[sil.ravel(), 1], V[sil.ravel(), 0])
    assert np.histogram(az, bins=12, range=(-np.pi, np.pi))[0].min() > 0


def test_crossing_faces_of_the_sphere_straddle_the_plane_of_tangency():
    m = sphere("icosahedron", level=3)
    eye = np.array([0.0, 0.0, 4.0])
    crossing = crossing_faces(m.vertices, m.faces, m.vertices, eye)
    # exact normals: n . (e - p) = 4 z - 1 on the unit sphere
    g = 4.0 * m.vertices[m.faces, 2] - 1.0
    np.testing.assert_array_equal(crossing, (g.min(axis=1) <= 0) & (g.max(axis=1) >= 0))
    assert 0 < crossing.sum() < m.n_faces // 4


@pytest.mark.parametrize("level", [0, 1, 2])
def test_refinement_is_crack_free_and_new_vertices_are_on_the_sphere(camera, level):
    m = sphere("icosahedron", level=level, radius=1.5)
    r = refine_silhouette(m, camera, max_error_px=0.5)
    assert r.n_faces > m.n_faces
    _assert_crack_free(r)
    assert _signed_volume(r) > 0  # still counter-clockwise from outside
    np.testing.assert_array_equal(r.vertices[: m.n_vertices], m.vertices)  # old ones stay
    np.testing.assert_allclose(np.linalg.norm(r.vertices, axis=1), 1.5, rtol=0, atol=1e-12)
    # normals follow the sphere exactly
    np.testing.assert_allclose(r.normals, r.vertices / 1.5, atol=1e-12)
    assert r.surface == m.surface


def test_only_the_faces_near_the_silhouette_are_refined(camera):
    m = sphere("icosahedron", level=3)
    r = refine_silhouette(m, camera, max_error_px=0.5)
    new = r.vertices[m.n_vertices :]
    # every new vertex is near the circle of tangency z = 1/4: within 2.5 level-3 edges
    # (the longest-edge closure reaches at most about two edges beyond the crossing faces)
    h = np.linalg.norm(m.vertices[m.faces[:, 0]] - m.vertices[m.faces[:, 1]], axis=1).max()
    assert np.abs(new[:, 2] - 0.25).max() < 2.5 * h
    # the front cap and the back are left as they were
    old = {tuple(f) for f in np.sort(m.faces, axis=1)}
    kept = {tuple(f) for f in np.sort(r.faces, axis=1)} & old
    z = m.vertices[m.faces, 2]
    far = np.sort(m.faces[(np.abs(z - 0.25) > 2.5 * h).all(axis=1)], axis=1)
    assert len(far) > m.n_faces // 2
    assert {tuple(f) for f in far} <= kept


def test_refined_silhouette_is_within_the_bound_in_the_render(camera):
    """Rendered (R2) and measured against the exact outline (A1): the outline of the refined
    sphere lies within max_error_px at every bound, and the mesh stays inside the sphere."""
    from meshlight.analysis.metrics import silhouette_error
    from meshlight.renderer.reference import SphereOutline

    outline = SphereOutline(camera=camera, center=np.zeros(3), radius=1.0)
    exact = outline.coverage(1)
    m = sphere("icosahedron", level=1)
    for bound in (4.0, 2.0, 1.0, 0.5):
        r = refine_silhouette(m, camera, max_error_px=bound)
        mask = _mask(Scene(), r)
        assert silhouette_error(mask, outline)["silhouette_max_px"] <= bound
        assert (mask <= exact).all()  # inscribed: never outside the true outline


def _uncovered_inside(mask: np.ndarray, exact: np.ndarray, margin_px: int) -> int:
    """Pixels farther than ``margin_px`` inside the exact outline that the render leaves
    uncovered: cracks (back faces are culled, so a gap shows the background)."""
    from scipy.ndimage import binary_erosion

    inside = binary_erosion(exact > 0, iterations=margin_px)
    return int((inside & (mask == 0)).sum())


def test_refined_coverage_is_watertight(camera):
    from meshlight.renderer.reference import SphereOutline

    exact = SphereOutline(camera=camera, center=np.zeros(3), radius=1.0).coverage(1)
    scene = Scene()
    for bound in (1.0, 0.5, 0.25):
        r = refine_silhouette(sphere("icosahedron", level=1), camera, max_error_px=bound)
        mask = _mask(scene, r)
        assert _uncovered_inside(mask, exact, 2) == 0
        assert set(np.unique(mask)) == {0.0, 1.0}
    # the check sees a crack: drop the refined faces nearest the eye
    front = np.argsort(-r.vertices[r.faces].mean(axis=1)[:, 2])[:4]
    cracked = Mesh(r.vertices, np.delete(r.faces, front, axis=0), normals=r.normals)
    assert _uncovered_inside(_mask(scene, cracked), exact, 2) > 100


def _camera_at(eye, target=(0.0, 0.0, 0.0)) -> CameraMatrices:
    s = Scene.from_dict({"camera": {"eye": list(eye), "target": list(target)}})
    return CameraMatrices.from_camera(s.camera, s.image.width, s.image.height)


def test_only_the_outline_in_view_is_refined(camera):
    m = sphere("icosahedron", level=2)
    # eye 1.15 from the centre: the outline (60 degrees off the axis) lies outside the 30
    # degree view, and parts of it just past the eye; nothing in the image to refine
    # (3016 faces before the view test, refining the invisible outline at huge magnification)
    assert refine_silhouette(m, _camera_at((0.0, 0.0, 1.15)), max_error_px=0.5).n_faces == 320
    # the sphere half out of the image on the left: only the part in view (and its margin)
    full = refine_silhouette(m, camera, max_error_px=0.5)
    r = refine_silhouette(m, _camera_at((0.0, 0.0, 4.0), (0.55, 0.0, 0.0)), max_error_px=0.5)
    _assert_crack_free(r)
    assert m.n_faces < r.n_faces < full.n_faces
    cam = _camera_at((0.0, 0.0, 4.0), (0.55, 0.0, 0.0))
    x = cam.clip_to_window(cam.eye_to_clip(cam.to_eye(r.vertices[m.n_vertices :])))[:, 0]
    assert x.min() > -0.2 * cam.width  # the view margin (0.1 of the half-width) plus an edge


def test_refinement_onto_a_fine_mesh_puts_new_vertices_on_it(camera):
    import igl

    fine = sphere("icosahedron", level=5)
    coarse = Mesh(sphere("icosahedron", level=1).vertices, sphere("icosahedron", level=1).faces)
    r = refine_silhouette(coarse, camera, max_error_px=0.5, surface=fine)
    _assert_crack_free(r)
    moved = ~np.isclose(np.linalg.norm(r.vertices, axis=1), 1.0, atol=0, rtol=0)
    d2, _, _ = igl.point_mesh_squared_distance(r.vertices, fine.vertices, fine.faces)
    new = np.arange(r.n_vertices) >= coarse.n_vertices
    assert new.sum() > 0
    assert np.sqrt(d2[new | moved]).max() < 1e-12
    # normals follow the fine mesh: its area-weighted vertex normals interpolated at the
    # closest point, within 1.5 degrees of the radial direction there (measured 0.98; the
    # refined mesh's own area normals are off by up to 8.9 degrees)
    on = new | moved
    cos = np.einsum("ij,ij->i", r.normals[on], r.vertices[on] / 1.0)
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 1.5
    np.testing.assert_allclose(np.linalg.norm(r.normals, axis=1), 1.0, atol=1e-12)


def test_pn_edge_point_reproduces_circles_closely_and_lines_exactly():
    t = np.radians(30.0)
    p1 = np.array([[1.0, 0.0, 0.0]])
    p2 = np.array([[np.cos(t), np.sin(t), 0.0]])
    p, n = pn_edge_point(p1, p1, p2, p2)
    # by hand: b210 = p1 + (0, sin t / 3), so the midpoint lies on the bisector u at radius
    # cos(t/2) + sin(t) sin(t/2) / 4, and the normal is u exactly (n110 = u, the chord is
    # perpendicular to n1 + n2)
    u = np.array([np.cos(t / 2), np.sin(t / 2), 0.0])
    radius = np.cos(t / 2) + np.sin(t) * np.sin(t / 2) / 4
    np.testing.assert_allclose(p[0], radius * u, atol=1e-15)
    np.testing.assert_allclose(n[0], u, atol=1e-15)

    # fourth order: the radial error falls 16x when the arc halves (the chord's only 4x)
    def pn_error(a):
        return 1.0 - (np.cos(a / 2) + np.sin(a) * np.sin(a / 2) / 4)

    assert pn_error(t) / pn_error(t / 2) == pytest.approx(16.0, rel=0.02)
    assert pn_error(t) < 0.06 * (1.0 - np.cos(t / 2))
    # a flat pair (normals perpendicular to the chord): the chord's midpoint
    q1, q2 = np.array([[0.0, 0.0, 0.0]]), np.array([[2.0, 1.0, 0.0]])
    up = np.array([[0.0, 0.0, 1.0]])
    p, n = pn_edge_point(q1, up, q2, up, 0.25)
    np.testing.assert_allclose(p, [[0.5, 0.25, 0.0]], atol=1e-15)
    np.testing.assert_allclose(n, up, atol=1e-15)


def test_pn_refinement_is_crack_free_and_rounder_than_the_chords(camera):
    base = sphere("icosahedron", level=1)
    m = Mesh(base.vertices, base.faces, normals=base.vertices.copy(), name="no-surface")
    r = refine_silhouette(m, camera, max_error_px=0.5)  # no surface known: PN triangles
    _assert_crack_free(r)
    new = r.vertices[m.n_vertices :]
    # the PN curve stays much closer to the sphere than the level-1 chord sagitta
    sag = 1.0 - np.linalg.norm(base.vertices[base.faces[:, :2]].mean(axis=1), axis=1).min()
    assert np.abs(np.linalg.norm(new, axis=1) - 1.0).max() < 0.1 * sag
    # PN normals at the new vertices: the quadratic normal field, close to radial
    n_new = r.normals[m.n_vertices :]
    cos = np.einsum("ij,ij->i", n_new, new / np.linalg.norm(new, axis=1, keepdims=True))
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 2.0
    np.testing.assert_allclose(r.normals[: m.n_vertices], m.normals)  # old ones kept


def test_refinement_errors_name_the_problem(camera):
    m = sphere("icosahedron", level=1)
    with pytest.raises(MeshlightError, match="max_error_px must be > 0"):
        refine_silhouette(m, camera, max_error_px=0.0)
    with pytest.raises(MeshlightError, match="camera must be a CameraMatrices.*got Camera"):
        refine_silhouette(m, Scene().camera)
    with pytest.raises(MeshlightError, match="surface must be"):
        refine_silhouette(m, camera, surface="bezier")
    creased = m.with_normals(np.tile([[0.0, 0.0, 1.0]], (m.n_faces * 3, 1)), m.faces * 0 + 0)
    with pytest.raises(MeshlightError, match="crease"):
        refine_silhouette(creased, camera)
    with pytest.raises(MeshlightError, match="more passes .* than max_passes = 1"):
        refine_silhouette(m, camera, max_error_px=0.1, max_passes=1)
    assert refine_silhouette(m, camera, surface=Sphere()).n_faces > m.n_faces


# ------------------------------------------------------------ what issue 5 must show
# Silhouette error as metrics.md defines it (A1's metrics) on the coverage of R2's renderer:
# against the exact outline for the sphere, against the original mesh's render for the scan.


def _mask(scene: Scene, mesh: Mesh) -> np.ndarray:
    from meshlight.assembly import render
    from meshlight.geometry.normals import compute_normals

    if mesh.normals is None:
        mesh = compute_normals(mesh, "area")
    return render(scene, mesh=mesh).mask


def test_adaptive_sphere_beats_uniform_subdivision_4x(camera):
    from meshlight.analysis.metrics import silhouette_error
    from meshlight.renderer.reference import SphereOutline

    scene = Scene()  # 512 x 512, the default camera
    outline = SphereOutline(camera=camera, center=np.zeros(3), radius=1.0)
    uniform = None
    for level in range(7):
        m = sphere("icosahedron", level=level)
        if silhouette_error(_mask(scene, m), outline)["silhouette_max_px"] <= 0.5:
            uniform = m
            break
    assert uniform is not None and uniform.n_faces == 5120  # level 4 (level 3: 0.89 px)
    adaptive = refine_silhouette(sphere("icosahedron", level=1), camera, max_error_px=0.5)
    err = silhouette_error(_mask(scene, adaptive), outline)
    assert err["silhouette_max_px"] <= 0.5
    assert 4 * adaptive.n_faces <= uniform.n_faces


def test_simplified_scan_refined_against_the_original_halves_the_silhouette_error():
    from meshlight.analysis.metrics import coverage_difference
    from meshlight.analysis.simplify_rows import framing_scene, load_source
    from meshlight.geometry.simplify import simplify

    original = load_source("bunny.obj")  # pymeshlab's sample scan, 56172 faces
    scene = framing_scene(original)  # the default camera's framing of a unit sphere
    camera = CameraMatrices.from_camera(scene.camera, scene.image.width, scene.image.height)
    coarse = simplify(original, ratio=0.05).mesh  # the default backend, "fast"
    refined = refine_silhouette(coarse, camera, max_error_px=0.5, surface=original)
    fine_mask = _mask(scene, original)
    before = coverage_difference(_mask(scene, coarse), fine_mask)["silhouette_mean_px"]
    after = coverage_difference(_mask(scene, refined), fine_mask)["silhouette_mean_px"]
    assert after <= 0.5 * before
    assert refined.n_faces <= 3 * coarse.n_faces
    assert refined.n_faces < original.n_faces / 4
    _assert_crack_free(refined, euler=topo.euler_characteristic(coarse.vertices, coarse.faces))


def test_study_rows_and_report_state_the_sphere_finding():
    from meshlight.analysis.runner import run_task
    from meshlight.analysis.simplify_report import render_report
    from meshlight.analysis.simplify_study import SimplifySpec

    spec = SimplifySpec(
        (
            {"kind": "uniform_sphere", "level": 3},
            {"kind": "uniform_sphere", "level": 4},
            {"kind": "adaptive_sphere", "level": 1, "max_error_px": 0.5},
        ),
        timeout_s=60.0,
    )
    rows = [run_task(t.to_dict()).flat() for t in spec.rows()]  # in this process
    assert [r["status"] for r in rows] == ["ok"] * 3
    assert [r["faces"] for r in rows[:2]] == [1280, 5120]
    assert rows[0]["silhouette_max_px"] > 0.5 >= rows[1]["silhouette_max_px"]
    text = render_report(rows, {}, Path("out"), 60.0)
    ratio = 5120 / rows[2]["faces"]
    assert "is level 4: 5120 triangles" in text
    assert f"{ratio:.2f}x fewer triangles" in text


def test_sphere_scenes_with_refine_silhouette_prepare_refined_meshes():
    from meshlight.assembly import prepare_mesh

    def faces(bound):
        table = {"sphere": {"base": "icosahedron", "level": 1}}
        if bound is not None:
            table["refine_silhouette"] = {"max_error_px": bound}
        return prepare_mesh(Scene.from_dict({"mesh": table})).n_faces

    assert faces(None) == 80 < faces(1.0) < faces(0.5)


# bone.ply has 359 vertices no face uses: their area normals fall back, with a warning
@pytest.mark.filterwarnings("ignore::meshlight.geometry.normals.NormalFallbackWarning")
def test_scene_with_simplified_file_refines_onto_the_loaded_original():
    """prepare_mesh (what `meshlight shade` runs) refines a simplified file onto the file's
    mesh, not onto PN triangles."""
    import igl

    from meshlight.analysis.simplify_rows import framing_scene
    from meshlight.assembly import prepare_mesh
    from meshlight.data import sample_path
    from meshlight.geometry.simplify import simplify
    from meshlight.io import load_mesh

    path = sample_path("mesh/bone")
    original = load_mesh(path)
    cam = framing_scene(original).camera
    scene = Scene.from_dict(
        {
            "mesh": {
                "path": str(path),
                "normals": "area",
                "simplify": {"ratio": 0.05},
                "refine_silhouette": {"max_error_px": 0.5},
            },
            "camera": {"eye": list(cam.eye), "target": list(cam.target)},
        }
    )
    coarse = simplify(original, ratio=0.05).mesh
    refined = prepare_mesh(scene)
    new = refined.vertices[coarse.n_vertices :]
    assert len(new) > 0
    d2, _, _ = igl.point_mesh_squared_distance(new, original.vertices, original.faces)
    assert np.sqrt(d2).max() < 1e-9


def test_the_size_prediction_never_refuses_a_refinement_that_fits():
    # the prediction stays below the outcome: a limit of exactly the outcome's faces passes
    camera = CameraMatrices.from_camera(Scene().camera, 256, 256)
    for base in ("icosahedron", "tetrahedron"):
        mesh = sphere(base, level=1)
        for bound in (0.5, 0.05, 0.005):
            done = refine_silhouette(mesh, camera, max_error_px=bound)
            again = refine_silhouette(mesh, camera, max_error_px=bound, max_faces=done.n_faces)
            np.testing.assert_array_equal(again.faces, done.faces)
            with pytest.raises(MeshlightError, match="max_faces"):
                refine_silhouette(mesh, camera, max_error_px=bound, max_faces=done.n_faces - 1)


def test_a_far_too_small_bound_is_refused_before_the_third_pass():
    passes = []
    camera = CameraMatrices.from_camera(Scene().camera, 512, 512)
    with pytest.raises(MeshlightError, match=r"would grow to about [\d,]+ faces .*--max-error-px"):
        refine_silhouette(
            sphere("icosahedron", level=3),
            camera,
            max_error_px=1e-9,
            progress=lambda done, most: passes.append(done),
        )
    assert passes == [0, 1]


def test_a_face_repeating_a_corner_is_a_one_line_error_without_numpy_warnings(camera):
    """An OBJ face ``f 0 1 2`` (index 0, which trimesh wraps) gives a face with one corner
    twice: its zero-length edge has no PN midpoint. One error, no RuntimeWarning first."""
    V = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    N = V - V.mean(axis=0)  # (the normals' fallback there: in the plane, a silhouette)
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    mesh = Mesh(V, [[0, 1, 2], [2, 1, 0], [0, 0, 1]], N, name="repeated")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(MeshlightError, match="repeated is undefined .* zero length"):
            refine_silhouette(mesh, camera, 0.5)
