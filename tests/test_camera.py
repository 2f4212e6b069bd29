"""transform_rows: the per-row products give a matrix product's values, and leaving out the
zero entries' products (finite points) gives the same bits, signs of zero included."""

import numpy as np
import pytest

from meshlight.assembly import default_scene, fit_camera, render
from meshlight.camera import CameraMatrices, perspective, transform_rows
from meshlight.errors import MeshlightError
from meshlight.geometry.sphere import sphere
from meshlight.mesh import Mesh
from meshlight.scene import Scene


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a).view(np.uint64)


def _points(n: int) -> np.ndarray:
    rng = np.random.default_rng(7)
    p = rng.normal(size=(3, n))
    p[:, ::5] = 0.0  # zeros of both signs, whose sums' signs the terms decide
    p[:, 1::5] = -0.0
    p[0, 2::7] = -0.0
    return p


@pytest.mark.parametrize("n", [40, 5000, 40000])  # broadcast, one block, several blocks
def test_leaving_out_zero_terms_gives_the_same_bits(n):
    rng = np.random.default_rng(n)
    p = _points(n)
    cam = CameraMatrices.from_camera(Scene.from_dict({}).camera, 64, 48)
    sparse = rng.normal(size=(4, 4))
    sparse[rng.random((4, 4)) < 0.5] = 0.0
    sparse[1, :3] = -0.0  # a row of zeros: its translation alone
    sparse[2, 3] = -0.0  # a -0 translation: every term kept
    sparse[3, 1] = -0.0
    for m in (cam.projection @ cam.view, sparse, rng.normal(size=(4, 4))):
        for rows in (3, 4):
            full = transform_rows(m, p, rows)
            assert np.allclose(full, (m[:rows, :3] @ p) + m[:rows, 3:4], rtol=1e-12, atol=1e-12)
            for points in (p, np.ascontiguousarray(p.T).T):  # contiguous and strided rows
                fast = transform_rows(m, points, rows, finite=True)
                assert np.array_equal(_bits(fast), _bits(full))


def test_a_negative_zero_translation_keeps_every_term():
    # x = -0 times 1, plus y times +0 (+0), plus the translation -0: +0; without the
    # y term the sum would be -0 + -0 = -0
    m = np.zeros((4, 4))
    m[0, 0] = 1.0
    m[0, 3] = -0.0
    p = np.zeros((3, 1000))
    p[0] = -0.0
    p[1] = 1.0
    full = transform_rows(m, p, 1)
    assert not np.signbit(full).any()
    assert np.array_equal(_bits(transform_rows(m, p, 1, finite=True)), _bits(full))


def test_a_tiny_scene_keeps_its_depth_range():
    """gluPerspective's 2 f n / (n - f) of a camera 1e-170 from its target: f n underflows
    float64, which put the whole mesh beyond the far plane (a blank image). A mesh 2^-600
    across, fitted, renders as the same mesh at unit size, bit for bit."""
    m = perspective(30.0, 1.0, 1e-171, 1e-168)
    assert m[2, 3] == 2.0 * 1e-171 * (1e-168 / (1e-171 - 1e-168)) and m[2, 3] < 0.0
    ball = sphere("icosahedron", level=2)
    base = default_scene().with_overrides({"image": {"width": 32, "height": 32}})
    images = []
    for k in (0, -600):
        mesh = Mesh(np.ldexp(ball.vertices, k), ball.faces)
        images.append(render(fit_camera(base, mesh), mesh))
    assert images[0].mask.sum() > 500
    assert np.array_equal(images[0].rgb, images[1].rgb)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_a_scene_too_small_for_float32_eye_space_says_so():
    """Phong lights in float32 eye space: a scene 2^-140 (1e-42) across has no eye-space
    points left there; the one-line error says it may be the scene's size. (NumPy's
    warnings of the float32 weights before it, in fragments.py and phong.py, are not fixed.)"""
    ball = sphere("icosahedron", level=2)
    base = default_scene().with_overrides({"image": {"width": 16, "height": 16}})
    mesh = Mesh(np.ldexp(ball.vertices, -140), ball.faces)
    scene = fit_camera(base.with_overrides({"render.shading": "phong"}), mesh)
    with pytest.raises(MeshlightError, match="eye space is float32: is the scene far smaller"):
        render(scene, mesh)
