"""gluLookAt + gluPerspective, and the window convention every renderer shares.

Coordinate systems (OpenGL's): right-handed world and eye space, the eye at the origin of eye
space looking down -z with +y up. clip = P @ V @ [x, y, z, 1]; NDC = clip.xyz / clip.w in
[-1, 1]^3 inside the view volume.

Window/image coordinates (the one place the y flip happens): x_img = (x_ndc + 1) / 2 * W and
y_img = (1 - y_ndc) / 2 * H, so image row 0 is the top of the picture (as image files are);
GL's window y is H - y_img. Pixel (row r, column c) samples at (x_img, y_img) = (c + 0.5, r + 0.5).
Depth is GL's window z = (z_ndc + 1) / 2 in [0, 1] (glDepthRange(0, 1)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import MeshlightError


def _unit(v: np.ndarray, what: str) -> np.ndarray:
    """v / |v| at any scale (a distance of 4e-15 is as good a direction as one of 4); only
    an exactly zero or a non-finite vector has none."""
    if not np.isfinite(v).all():
        raise MeshlightError(f"{what} is not finite: {v.tolist()}")
    biggest = float(np.abs(v).max())
    if biggest == 0.0:
        raise MeshlightError(f"{what} is the zero vector: {v.tolist()}")
    n = float(np.linalg.norm(v))
    if not (1e-150 < n < 1e150):  # its square under- or overflows: measure it scaled
        v = v / biggest
        n = float(np.linalg.norm(v))
    return v / n


def look_at(eye, target, up) -> np.ndarray:
    """The (4, 4) view matrix of gluLookAt(eye, target, up)."""
    eye, target, up = (np.asarray(a, dtype=np.float64) for a in (eye, target, up))
    if (eye == target).all():
        raise MeshlightError(
            f"camera: eye and target are the same point {eye.tolist()}; move one of them"
        )
    with np.errstate(over="ignore"):
        view = target - eye
    if not np.isfinite(view).all():  # both finite, but so far apart the difference overflows
        view = target / 2 - eye / 2
    f = _unit(view, "camera: target - eye")
    s = np.cross(f, _unit(up, "camera.up"))
    if np.linalg.norm(s) < 1e-9:
        raise MeshlightError("camera.up is parallel to the viewing direction; choose another up")
    s = s / np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fovy_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """The (4, 4) projection matrix of gluPerspective (fovy in degrees, aspect = W / H)."""
    if not (0.0 < fovy_deg < 180.0):
        raise MeshlightError(f"camera.fovy must lie in (0, 180) degrees, got {fovy_deg}")
    if not (0.0 < near < far):
        raise MeshlightError(f"camera: need 0 < near < far, got near={near}, far={far}")
    f = 1.0 / np.tan(np.radians(fovy_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    product = 2.0 * far * near
    if product < np.finfo(np.float64).tiny:  # (a scene 1e-160 across: far * near underflows)
        m[2, 3] = 2.0 * near * (far / (near - far))
    else:
        m[2, 3] = product / (near - far)
    m[3, 2] = -1.0
    return m


def transform_rows(
    m: np.ndarray, xyz: np.ndarray, rows: int, rotate_only: bool = False, out=None, finite=False
):
    """The first ``rows`` rows of m (4, 4) applied to points given as rows xyz (3, n):
    (rows, n) float64, into ``out`` (rows, n) if given. rotate_only: directions (the upper
    3 x 3 only). finite: the caller vouches the points are finite, so the products by the
    zero entries of m are left out (``_terms``: the same bits; an axis-aligned view, as the
    default scene's, has 6 terms instead of 12: 655 k points 3.3-4.0 ms instead of
    6.9-7.2). Written out per row rather than as a matrix product, so it never waits on
    BLAS threads (which stall badly when the machine is busy); strided rows (``points.T``)
    are read as they are, without a copy, a block of ``_BLOCK`` points at a time (all rows
    of a block while it is in the cache: 2.5x faster than row by row over a million
    points). Up to ``_BROADCAST`` points, each step does all output rows at once, by the
    matrix's columns as (rows, 1) arrays: the same products and sums element by element,
    in 6 calls rather than 6 a row (12-256 points: 22-28 us instead of 47; past that a
    broadcast (rows, 1) operand's slower inner loop outweighs the calls saved: 1.8x the
    time at 1024 points)."""
    n = xyz.shape[1]
    out = np.empty((rows, n)) if out is None else out
    wide = n <= _BROADCAST
    used = _terms(m, rows, rotate_only, finite)
    tmp = np.empty((rows, n) if wide else min(n, _BLOCK))
    # strided rows feeding several output rows: the block's coordinates copied into
    # contiguous rows first when one is read 3 times or more (0.8x the time at 164 k-655 k
    # points; read at most twice, 0.9x the time uncopied: the 6 terms of the default view)
    packed = None
    reads = max(sum(j in terms for terms in used) for j in range(3))
    if not wide and reads >= 3 and xyz.dtype == np.float64 and xyz.strides[1] != xyz.itemsize:
        packed = np.empty((3, min(n, _BLOCK)))
    for s0 in range(0, n, _BLOCK):
        block = slice(s0, min(s0 + _BLOCK, n))
        x, t = xyz[:, block], tmp[..., : block.stop - s0]
        if packed is not None:
            np.copyto(packed[:, : block.stop - s0], x)
            x = packed[:, : block.stop - s0]
        if wide:  # (one block)
            np.multiply(x[0], m[:rows, 0:1], out=out)
            for j in (1, 2):
                np.multiply(x[j], m[:rows, j : j + 1], out=t)
                out += t
            if not rotate_only:
                out += m[:rows, 3:4]
            break
        for i, terms in enumerate(used):
            o = out[i, block]
            if terms:
                np.multiply(x[terms[0]], m[i, terms[0]], out=o)
            else:
                o.fill(0.0)  # (the translation's sum below: a zero sum is +0 there too)
            for j in terms[1:]:
                np.multiply(x[j], m[i, j], out=t)
                o += t
            if not rotate_only:
                o += m[i, 3]
    return out


def _terms(m: np.ndarray, rows: int, rotate_only: bool, finite: bool) -> list[tuple[int, ...]]:
    """For each of the first ``rows`` rows of m, the columns 0 .. 2 whose products
    ``transform_rows`` takes: all, unless the points are ``finite`` and the row adds a
    translation that is not -0; then those of nonzero entries. The same bits: x 0 is a
    zero for finite x, and adding a zero to a sum changes nothing but the sign of a zero
    sum, which the last term decides (-0 + +0 = +0; a nonzero one is the sum)."""
    keep = [(0, 1, 2)] * rows
    if finite and not rotate_only:
        for i in range(rows):
            if not (m[i, 3] == 0.0 and np.signbit(m[i, 3])):
                keep[i] = tuple(j for j in range(3) if m[i, j] != 0.0)
    return keep


_BLOCK = 1 << 14  # points per block of transform_rows (its 7 rows of them fit in L2)
_BROADCAST = 256  # points up to which transform_rows does all rows at once


def _affine(m: np.ndarray, points: np.ndarray, translate: bool = True) -> np.ndarray:
    """Rows of m (r, 4) applied to points (..., 3) as [x, y, z, 1] ([x, y, z, 0] when not
    translate): (..., r) C-contiguous (``transform_rows`` on the points' transpose)."""
    p = np.asarray(points, dtype=np.float64)
    rows = transform_rows(m, p.reshape(-1, 3).T, len(m), rotate_only=not translate)
    return np.ascontiguousarray(rows.T).reshape(*p.shape[:-1], len(m))


#: (view, projection) of the latest views, by their numbers (``CameraMatrices.from_camera``)
_VIEWS: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
_KEEP_VIEWS = 16


@dataclass(frozen=True, eq=False)
class CameraMatrices:
    """The matrices of one view: ``view`` and ``projection`` (4, 4), image size in pixels."""

    view: np.ndarray
    projection: np.ndarray
    width: int
    height: int
    eye: np.ndarray | None = None  # the eye's position (3,) where view is not rigid

    @classmethod
    def from_camera(cls, camera, width: int, height: int) -> CameraMatrices:
        """From a scene ``Camera`` (eye, target, up, fovy, near, far) and an image size.

        The matrices of the latest views are kept (read-only): a frame's camera is set up in
        about 0.1 ms, a twentieth of a small frame, and is the same from frame to frame."""
        numbers = (*camera.eye, *camera.target, *camera.up, camera.fovy, camera.near, camera.far)
        key = np.array(numbers, dtype=np.float64).tobytes() + bytes(f"{width}x{height}", "ascii")
        matrices = _VIEWS.pop(key, None)  # (by the bytes: -0.0 and 0.0 stay apart)
        if matrices is None:
            matrices = (
                look_at(camera.eye, camera.target, camera.up),
                perspective(camera.fovy, width / height, camera.near, camera.far),
            )
            for m in matrices:
                m.setflags(write=False)
            if len(_VIEWS) >= _KEEP_VIEWS:
                _VIEWS.pop(next(iter(_VIEWS)))
        _VIEWS[key] = matrices  # the latest used last
        return cls(view=matrices[0], projection=matrices[1], width=int(width), height=int(height))

    @property
    def eye_position(self) -> np.ndarray:
        """The eye's world position (3,) (in object coordinates for ``placed``)."""
        if self.eye is not None:
            return self.eye
        return -self.view[:3, :3].T @ self.view[:3, 3]

    def placed(self, model: np.ndarray) -> CameraMatrices:
        """The same view of an object placed by ``model`` (4, 4) object -> world: ``view``
        becomes the modelview view @ model (not rigid when the model scales), so
        ``to_eye``, ``eye_to_clip`` and ``eye_position`` work in object coordinates."""
        m = np.asarray(model, dtype=np.float64)
        eye = np.linalg.solve(m[:3, :3], self.eye_position - m[:3, 3])
        return CameraMatrices(self.view @ m, self.projection, self.width, self.height, eye)

    def to_eye(self, points: np.ndarray) -> np.ndarray:
        """World points (k, 3) -> eye-space points (k, 3)."""
        return _affine(self.view[:3], points)

    def normals_to_eye(self, normals: np.ndarray) -> np.ndarray:
        """World normals (k, 3) -> eye-space normals (k, 3) (the view is a rigid motion)."""
        return _affine(self.view[:3], normals, translate=False)

    def eye_to_clip(self, points_eye: np.ndarray) -> np.ndarray:
        """Eye-space points (k, 3) -> clip coordinates (k, 4)."""
        return _affine(self.projection, points_eye)

    def clip_to_window(self, clip: np.ndarray) -> np.ndarray:
        """Clip coordinates (k, 4) with w > 0 -> (k, 3) image x, image y (row down), depth."""
        ndc = clip[:, :3] / clip[:, 3:4]
        out = np.empty_like(ndc)
        out[:, 0] = (ndc[:, 0] + 1.0) * (0.5 * self.width)
        out[:, 1] = (1.0 - ndc[:, 1]) * (0.5 * self.height)
        out[:, 2] = (ndc[:, 2] + 1.0) * 0.5
        return out

    def pixel_rays(self, samples: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """World-space rays through every sample of the image.

        Returns (origin (3,), directions (H*s, W*s, 3) unit) for an s x s grid of samples per
        pixel at ((c + (i + 0.5) / s), (r + (j + 0.5) / s)), the same positions the rasterizer
        samples when it supersamples.
        """
        s = int(samples)
        xs = (np.arange(self.width * s) + 0.5) / s
        ys = (np.arange(self.height * s) + 0.5) / s
        x_ndc = xs / self.width * 2.0 - 1.0
        y_ndc = 1.0 - ys / self.height * 2.0
        # eye-space direction through (x_ndc, y_ndc) on the plane z_eye = -1
        dx = x_ndc / self.projection[0, 0]
        dy = y_ndc / self.projection[1, 1]
        d_eye = np.empty((len(ys), len(xs), 3))
        d_eye[..., 0] = dx[None, :]
        d_eye[..., 1] = dy[:, None]
        d_eye[..., 2] = -1.0
        d_world = d_eye @ self.view[:3, :3]  # inverse rotation = transpose
        # |d| summed per column (x^2 + y^2) + z^2: the bits of np.linalg.norm, whose
        # reduction over an axis of 3 is 3x slower
        length = np.square(d_world[..., 0])
        length += np.square(d_world[..., 1])
        length += np.square(d_world[..., 2])
        d_world /= np.sqrt(length, out=length)[..., None]
        return self.eye_position, d_world
