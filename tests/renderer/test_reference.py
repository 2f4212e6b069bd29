"""The exact reference renderer against hand-computed geometry and lighting."""

import math

import numpy as np
import pytest

from meshlight.errors import MeshlightError
from meshlight.renderer.reference import render_reference
from meshlight.scene import Scene

N = 65  # odd: the centre pixel's ray is the view axis


def small(**tables):
    return Scene().replace(image={"width": N, "height": N, **tables.pop("image", {})}, **tables)


def hand_geometry(width, height, fovy_deg=30.0, eye_z=4.0, radius=1.0, samples=1):
    """For the on-axis default camera: per sample, does the ray hit, and the unit normal there.

    A ray through image point (x, y) has eye direction (X, Y, -1) with
    X = (2x/W - 1) tan(fovy/2) W/H and Y = (1 - 2y/H) tan(fovy/2); the sphere sits at
    (0, 0, -eye_z) in eye space.
    """
    t = math.tan(math.radians(fovy_deg) / 2.0)
    xs = (np.arange(width * samples) + 0.5) / samples
    ys = (np.arange(height * samples) + 0.5) / samples
    X = (2.0 * xs / width - 1.0) * t * width / height
    Y = (1.0 - 2.0 * ys / height) * t
    d = np.stack(np.broadcast_arrays(X[None, :], Y[:, None], -np.ones((1, 1))), axis=-1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    c = np.array([0.0, 0.0, -eye_z])
    b = d @ c
    disc = b * b - (eye_z**2 - radius**2)
    hit = disc >= 0.0
    tt = b - np.sqrt(np.maximum(disc, 0.0))
    n = (tt[..., None] * d - c) / radius
    return hit, n, d


def test_centre_pixel_is_the_lighting_kernel_at_the_view_normal():
    ref = render_reference(small())
    # GL defaults: 0.2 * 0.2 ambient + 0.8 * (n . l) with the headlight l = n = (0, 0, 1)
    np.testing.assert_allclose(ref.rgb[N // 2, N // 2], [0.84, 0.84, 0.84], atol=1e-12)
    assert ref.n_dot_v[N // 2, N // 2] == pytest.approx(1.0, abs=1e-12)
    assert ref.depth[N // 2, N // 2] == pytest.approx(3.0, abs=1e-12)  # |z_eye| of (0, 0, 1)


def test_coverage_colour_and_n_dot_v_are_the_exact_sphere():
    w, h = 48, 40
    ref = render_reference(Scene().replace(image={"width": w, "height": h}))
    hit, n, d = hand_geometry(w, h)
    np.testing.assert_array_equal(ref.mask, hit.astype(float))
    lit = 0.04 + 0.8 * np.maximum(n[..., 2], 0.0)  # headlight: n . l = n_z (eye = world here)
    np.testing.assert_allclose(ref.rgb[..., 0][hit], lit[hit], atol=1e-12)
    np.testing.assert_array_equal(ref.rgb[~hit], 0.0)  # black background
    np.testing.assert_allclose(ref.n_dot_v[hit], -np.sum(n * d, axis=-1)[hit], atol=1e-12)
    assert (ref.n_dot_v[~hit] == 0.0).all()


def test_coverage_is_the_analytic_disc():
    scene = Scene().replace(image={"width": 200, "height": 200}, mesh={"sphere": {"radius": 0.8}})
    ref = render_reference(scene)
    f_px = 100.0 / math.tan(math.radians(15.0))
    r_px = f_px * math.tan(math.asin(0.8 / 4.0))  # the outline circle of the on-axis sphere
    y, x = np.mgrid[0:200, 0:200] + 0.5
    np.testing.assert_array_equal(ref.mask > 0, np.hypot(x - 100, y - 100) <= r_px)
    assert ref.outline.radius_px == pytest.approx(r_px, rel=1e-12)
    assert ref.mask.sum() == pytest.approx(math.pi * r_px**2, abs=2 * r_px**0.5)


def test_supersampled_mask_is_the_fraction_of_hitting_samples():
    s, w = 3, 40
    ref = render_reference(Scene().replace(image={"width": w, "height": w, "samples": s}))
    hit, n, d = hand_geometry(w, w, samples=s)
    np.testing.assert_allclose(ref.mask, hit.reshape(w, s, w, s).mean(axis=(1, 3)), atol=1e-12)
    colour = np.where(hit, 0.04 + 0.8 * np.maximum(n[..., 2], 0.0), 0.0)
    box = colour.reshape(w, s, w, s).mean(axis=(1, 3))
    np.testing.assert_allclose(ref.rgb[..., 1], box, atol=1e-12)
    # n . v is that of the pixel centre (the middle sample for odd s)
    centre = -np.sum(n * d, axis=-1)[1::3, 1::3]
    centre_hit = hit[1::3, 1::3]
    np.testing.assert_allclose(ref.n_dot_v[centre_hit], centre[centre_hit], atol=1e-12)


def test_linear_fog_by_eye_plane_distance():
    fog = {"mode": "linear", "start": 2.0, "end": 5.0, "color": [0.0, 0.0, 1.0]}
    ref = render_reference(small(fog=fog))
    f = (5.0 - 3.0) / (5.0 - 2.0)  # the centre point is 3 from the eye plane
    np.testing.assert_allclose(
        ref.rgb[N // 2, N // 2], [f * 0.84, f * 0.84, f * 0.84 + (1 - f)], atol=1e-12
    )
    np.testing.assert_array_equal(ref.rgb[0, 0], 0.0)  # the background is not fogged


def test_background_colour_and_one_sided_back_faces():
    # the near plane cuts the front cap away: the inside of the back is seen, back facing
    cut = {"near": 3.5, "far": 10.0}
    culled = render_reference(small(camera=cut, image={"background": [0.1, 0.2, 0.3]}))
    np.testing.assert_array_equal(culled.rgb[N // 2, N // 2], [0.1, 0.2, 0.3])
    assert culled.mask[N // 2, N // 2] == 0.0
    shown = render_reference(small(camera=cut, render={"cull_backfaces": False}))
    # one-sided: lit with +n = (0, 0, -1) at (0, 0, -1): only the ambient 0.04
    np.testing.assert_allclose(shown.rgb[N // 2, N // 2], 0.04, atol=1e-12)
    assert shown.n_dot_v[N // 2, N // 2] == pytest.approx(-1.0)
    assert shown.depth[N // 2, N // 2] == pytest.approx(5.0)


def test_eye_inside_the_sphere_two_sided():
    inside = {"eye": [0.0, 0.0, 0.0], "target": [0.0, 0.0, -1.0]}
    culled = render_reference(small(camera=inside))
    assert culled.mask.max() == 0.0 and culled.outline is None
    two = render_reference(
        small(camera=inside, render={"cull_backfaces": False}, light_model={"two_side": True})
    )
    # the inside at (0, 0, -1) lit with the flipped normal (0, 0, 1): the full 0.84
    np.testing.assert_allclose(two.rgb[N // 2, N // 2], 0.84, atol=1e-12)
    assert two.mask.min() == 1.0


def test_two_sided_lighting_shows_the_inside_as_the_rasterizer_does():
    """The rasterizer culls back faces only with one-sided lighting (``cull_backfaces and
    not two_side``, as the world reference does): with two_side and the default culling the
    reference of an eye inside the sphere (or of a near-plane cut) was empty where the
    rasterizer drew the whole inside (mask 0 against 1 on every pixel)."""
    from meshlight.assembly import render

    for camera in ({"eye": [0.0, 0.0, 0.0], "target": [0.0, 0.0, -1.0]}, {"near": 3.5}):
        sc = small(camera=camera, light_model={"two_side": True}, render={"shading": "phong"})
        assert sc.render.cull_backfaces
        ref = render_reference(sc)
        drawn = render(sc.replace(mesh={"sphere": {"level": 4}}))
        # (the same pixels but on the outline, where the polygon lies inside the circle)
        assert np.mean((ref.mask > 0.5) != (drawn.mask > 0.5)) < 0.01
        # the inside at (0, 0, -1) lit with the flipped normal (0, 0, 1): the full 0.84
        np.testing.assert_allclose(ref.rgb[N // 2, N // 2], 0.84, atol=1e-12)
        unculled = render_reference(sc.replace(render={"cull_backfaces": False}))
        np.testing.assert_array_equal(ref.rgb, unculled.rgb)


def test_mesh_scenes_have_no_exact_reference(tmp_path):
    scene = Scene.from_dict({"mesh": {"path": "bunny.ply"}}, base_dir=tmp_path)
    with pytest.raises(MeshlightError, match=r"mesh\.sphere.*bunny\.ply"):
        render_reference(scene)


def test_outline_distance_matches_a_brute_force_conic():
    # an off-axis view: the outline is an ellipse, not a circle
    scene = Scene().replace(
        image={"width": 160, "height": 120},
        camera={"eye": [0.3, 0.2, 3.0], "target": [1.0, 0.6, 0.0], "fovy": 50.0},
    )
    ref = render_reference(scene)
    outline, cam = ref.outline, ref.outline.camera
    # the tangent cone from the eye, sampled densely and projected by hand
    c = cam.to_eye(np.zeros((1, 3)))[0]
    axis = c / np.linalg.norm(c)
    alpha = math.asin(1.0 / np.linalg.norm(c))
    e1 = np.cross(axis, [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    phi = np.linspace(0.0, 2.0 * math.pi, 100_000, endpoint=False)[:, None]
    rays = math.cos(alpha) * axis + math.sin(alpha) * (np.cos(phi) * e1 + np.sin(phi) * e2)
    p = cam.projection
    x = (-rays[:, 0] / rays[:, 2] * p[0, 0] + 1.0) * 80.0
    y = (1.0 + rays[:, 1] / rays[:, 2] * p[1, 1]) * 60.0
    rng = np.random.default_rng(7)
    q = rng.uniform([0.0, 0.0], [160.0, 120.0], (100, 2))
    brute = np.min(np.hypot(q[:, :1] - x[None, :], q[:, 1:] - y[None, :]), axis=1)
    np.testing.assert_allclose(outline.distance(q[:, 0], q[:, 1]), brute, atol=1e-3)
    # inside the outline exactly where the pixel centre's ray hits the sphere
    yy, xx = np.mgrid[0:120, 0:160] + 0.5
    np.testing.assert_array_equal(outline.contains(xx, yy), ref.mask > 0)
    # the silhouette circle is tangent: its points are at distance r from the centre and
    # their direction from the eye is perpendicular to the normal there
    a = np.cross(outline.circle_normal, [0.0, 0.0, 1.0])
    point = outline.circle_center + outline.circle_radius * a / np.linalg.norm(a)
    assert np.linalg.norm(point) == pytest.approx(1.0)
    assert (cam.eye_position - point) @ point == pytest.approx(0.0, abs=1e-12)


def lit_sphere(level, normals="max"):
    return Scene.from_dict(
        {
            "mesh": {"sphere": {"base": "icosahedron", "level": level}, "normals": normals},
            "image": {"width": 200, "height": 200},
            "render": {"shading": "phong"},
            "lights": [{"position": [1.0, 1.0, 2.0, 0.0]}],
            "material": {"specular": [0.5, 0.5, 0.5], "shininess": 32.0},
        }
    )


def test_level7_phong_icosphere_agrees_with_the_reference():
    from meshlight.analysis.metrics import compare
    from meshlight.assembly import render

    scene = lit_sphere(7, normals="exact")
    out = compare(render(scene), render_reference(scene), scene)
    assert out["interior_px"] > 0.8 * math.pi * out["radius_px"] ** 2
    assert out["shading_rms"] < 1.0  # 1/255; measured about 0.003
    assert out["shading_max"] < 1.0


def test_phong_with_max_normals_converges_at_order_two():
    from meshlight.analysis.metrics import compare
    from meshlight.assembly import render

    rms = []
    for level in (4, 5):
        scene = lit_sphere(level)
        rms.append(compare(render(scene), render_reference(scene), scene)["shading_rms"])
    # edges halve per level: an O(h^2) error falls by 4 (measured 4.0)
    assert 3.5 < rms[0] / rms[1] < 4.5


def test_reference_agrees_with_mesa_to_8_bit_rounding():
    from meshlight.analysis.metrics import compare
    from meshlight.assembly import prepare_mesh
    from meshlight.renderer.gl_replay import opengl_available, opengl_required, render_opengl

    ok, why = opengl_available()
    if not ok:
        if opengl_required():
            pytest.fail(f"MESHLIGHT_REQUIRE_OSMESA is set but OSMesa is not usable: {why}")
        pytest.skip(f"Mesa's OSMesa is not available: {why}")
    # an independent implementation of the GL equation (Mesa's GLSL Phong on a fine mesh):
    # camera, lights in both spaces, local viewer, spot-free point light and fog conventions
    scene = Scene.from_dict(
        {
            "mesh": {"sphere": {"level": 6}, "normals": "exact"},
            "image": {"width": 160, "height": 160},
            "render": {"shading": "phong"},
            "lights": [
                {"position": [1.0, 1.0, 2.0, 0.0]},
                {"position": [-2.0, 0.5, 3.0, 1.0], "diffuse": [0.3, 0.2, 0.1]},
            ],
            "material": {"diffuse": [0.7, 0.5, 0.3], "specular": [0.5] * 3, "shininess": 32.0},
            "light_model": {"local_viewer": True},
            "fog": {"mode": "linear", "start": 2.0, "end": 6.0, "color": [0.1, 0.1, 0.3]},
        }
    )
    out = compare(render_opengl(scene, prepare_mesh(scene)), render_reference(scene), scene)
    assert out["shading_rms"] < 0.35  # 8-bit rounding alone: 1 / sqrt(12) = 0.29
    assert out["shading_max"] < 0.6  # half a level, and the mesh's own error (~0.01)
    assert out["silhouette_mean_px"] < 0.1  # measured 0.03: the fine mesh's inscribed outline


def test_saves_as_an_image(tmp_path):
    from meshlight.renderer.image import Image

    ref = render_reference(small())
    loaded = Image.load(ref.save(tmp_path / "ref.npy"))
    np.testing.assert_array_equal(loaded.rgb, ref.rgb)
    np.testing.assert_array_equal(loaded.mask, ref.mask)
    np.testing.assert_array_equal(ref.to_image().extras["n_dot_v"], ref.n_dot_v)


# ---------------------------------------------------------------------------- other surfaces


def test_equal_axes_ellipsoid_renders_the_sphere():
    from meshlight.shapes import Ellipsoid

    scene = lit_sphere(1).replace(image={"width": 64, "height": 64, "samples": 2})
    sphere = render_reference(scene)
    ell = render_reference(scene, surface=Ellipsoid(axes=(1.0, 1.0, 1.0)))
    np.testing.assert_array_equal(ell.mask, sphere.mask)
    np.testing.assert_allclose(ell.rgb, sphere.rgb, atol=1e-12)
    np.testing.assert_allclose(ell.n_dot_v, sphere.n_dot_v, atol=1e-12)
    assert ell.outline.length_px == pytest.approx(sphere.outline.length_px, rel=1e-5)
    assert ell.outline.radius_px == pytest.approx(sphere.outline.radius_px, rel=1e-12)


def test_torus_seen_along_its_axis_is_the_analytic_annulus():
    from meshlight.analysis.metrics import silhouette_error
    from meshlight.shapes import Torus

    R, r, h, size = 1.0, 0.3, 6.0, 161
    scene = Scene().replace(image={"width": size, "height": size}, camera={"eye": [0, 0, h]})
    ref = render_reference(scene, surface=Torus(major=R, minor=r))
    # the tube's tangent rays from the eye (0, 0, h), at gamma +- beta from the axis
    f_px = 0.5 * size / math.tan(math.radians(15.0))
    gamma, beta = math.atan2(R, h), math.asin(r / math.hypot(R, h))
    outer, inner = f_px * math.tan(gamma + beta), f_px * math.tan(gamma - beta)
    y, x = np.mgrid[0:size, 0:size] + 0.5
    rho = np.hypot(x - size / 2, y - size / 2)
    np.testing.assert_array_equal(ref.mask > 0, (rho >= inner) & (rho <= outer))
    o = ref.outline
    assert o.length_px == pytest.approx(2 * math.pi * (outer + inner), rel=1e-4)
    q = np.array([[80.5, 20.0], [30.0, 90.0], [100.0, 70.0]])
    qr = np.hypot(q[:, 0] - size / 2, q[:, 1] - size / 2)
    want = np.minimum(np.abs(qr - outer), np.abs(qr - inner))
    np.testing.assert_allclose(o.distance(q[:, 0], q[:, 1]), want, atol=1e-3)
    assert len(o.interior) == 0  # nothing hides anything, seen along the axis
    assert silhouette_error(ref.mask, o)["silhouette_max_px"] == 0.0
    # the hit points are on the torus, lit as the kernel says (headlight: 0.04 + 0.8 n_z)
    hit = ref.mask > 0
    nz = ref.n_dot_v  # eye-space n . v; for the headlight n . l = n_z (eye) per pixel
    assert (nz[hit] > -1e-12).all() and nz[~hit].max() == 0.0


def test_oblique_torus_hides_part_of_itself():
    from meshlight.analysis.metrics import silhouette_error
    from meshlight.shapes import Torus

    scene = Scene().replace(image={"width": 160, "height": 120, "samples": 2},
                            camera={"eye": [0.0, -5.0, 1.2]})  # fmt: skip
    ref = render_reference(scene, surface=Torus(major=1.0, minor=0.4))
    o = ref.outline
    assert o.interior.length_px > 20.0  # the near tube's rim over the far tube
    # across the inner contour the depth jumps: the near tube stands in front of the far one
    seg = o.interior.ends
    mid = seg.mean(axis=1)
    normal = np.column_stack([-(seg[:, 1, 1] - seg[:, 0, 1]), seg[:, 1, 0] - seg[:, 0, 0]])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    a, b = (np.floor(mid + k * 2.0 * normal).astype(int) for k in (1, -1))
    ok = ((a >= 0) & (a < [160, 120]) & (b >= 0) & (b < [160, 120])).all(axis=1)
    jump = np.abs(ref.depth[a[ok, 1], a[ok, 0]] - ref.depth[b[ok, 1], b[ok, 0]])
    assert np.median(jump) > 0.3
    np.testing.assert_array_equal(o.coverage(2), ref.mask)
    assert silhouette_error(ref.mask, o, 2)["silhouette_max_px"] == 0.0
    # a pixel shift of the exact coverage: the silhouette error is at most the shift
    shifted = np.roll(o.coverage(2), 1, axis=1)
    err = silhouette_error(shifted, o, 2)
    assert 0.3 < err["silhouette_mean_px"] < 1.0 and err["silhouette_max_px"] <= 1.0 + 1e-9


def test_reference_refuses_what_is_not_a_surface():
    with pytest.raises(MeshlightError, match="Sphere, Ellipsoid or Torus"):
        render_reference(small(), surface="torus")


def test_loop_limit_reference_and_how_close_it_is():
    from meshlight.geometry.loop_limit import limit_accuracy
    from meshlight.geometry.sphere import sphere
    from meshlight.renderer.reference import render_limit_reference

    scene = lit_sphere(1).replace(
        image={"width": 96, "height": 96, "samples": 2}, camera={"eye": [1.0, 2.0, 3.5]}
    )
    control = sphere("octahedron")
    ref = render_limit_reference(scene, control, max_error_px=0.05)
    acc = ref.accuracy
    assert acc["sagitta_max_px"] <= 0.05 and acc["faces"] == 8 * 4 ** acc["levels"]
    cam = ref_camera(scene)
    assert limit_accuracy(control, acc["levels"] - 1, cam)[1]["sagitta_max_px"] > 0.05
    finer = render_limit_reference(scene, control, levels=acc["levels"] + 1)
    m = (ref.mask >= 1) & (finer.mask >= 1) & (ref.n_dot_v >= 0.3)
    d = np.abs(ref.rgb - finer.rgb)[m] * 255
    # measured 0.15 RMS, 1.6 max: the normal error near the valence-4 vertices falls slowly
    assert np.sqrt(np.mean(d**2)) < 0.3 and d.max() < 2.5
    assert np.abs(ref.mask - finer.mask).sum() < 3.0  # px^2 over a 300 px outline
    assert ref.outline is None and 0.0 <= ref.n_dot_v.min() and ref.n_dot_v.max() <= 1.0
    np.testing.assert_allclose(ref.depth[m], finer.depth[m], atol=2e-3)
    with pytest.raises(MeshlightError, match="open"):
        render_limit_reference(scene, open_mesh(control))


def ref_camera(scene):
    from meshlight.camera import CameraMatrices

    return CameraMatrices.from_camera(scene.camera, scene.image.width, scene.image.height)


def open_mesh(mesh):
    from meshlight.mesh import Mesh

    return Mesh(mesh.vertices, mesh.faces[1:], name="open")
