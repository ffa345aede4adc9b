"""A camera as ssl-vision holds it: its legacy model, from and to camplan's cameras.

ssl-vision's legacy camera model (``CameraParameters`` in its
``src/shared/util/camera_calibration.cpp``; the one the league's geometry packets carry):

- a focal length ``f`` in pixels (square pixels), a principal point (cx, cy), one radial
  ``distortion`` k;
- a rotation q0..q3, field to camera, q3 the scalar part, and a translation t = (tx, ty,
  tz) in mm: a field point p is at R p + t in the camera's frame, whose z axis is the
  optical axis; the camera hangs at -R^T t;
- field to image: x_u = p_c.x / p_c.z, y_u = p_c.y / p_c.z; the radius r_u of (x_u, y_u)
  (in focal lengths) is distorted to r_d, the real root of k r_d^3 + r_d - r_u = 0 (so
  that r_u = r_d (1 + k r_d^2)); u = f x_d + cx, v = f y_d + cy, (0, 0) the top-left
  pixel, u along the camera's x, v along its y;
- image to field: r_u = r_d (1 + k r_d^2), the ray (x_u, y_u, 1) turned back into the
  field, cut with the plane z = h.

ssl-vision itself skips the distortion in field to image when k <= 0 (its image to
field applies it whatever k's sign); camplan inverts r_u = r_d (1 + k r_d^2) for every
k, so that both ways agree, and says so where it matters (the settings it writes are
exact for k >= 0). The calibration never estimates tz: the crew measures the height and
types it in, at most :data:`MAX_TZ_MM`.

camplan's camera (position, :class:`~camplan.core.model.camera.Orientation`, lens) gives
this model exactly: the camera's x axis is the image width's direction U, its z axis the
optical axis A, its y axis A x U (the image's rows going down); f is the focal length
that gives the lens's field of view across the image's width, the principal point the
image's centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from camplan.core.errors import ParameterError
from camplan.core.model.camera import Lens, Orientation

#: ssl-vision's legacy model holds the camera's height (tz) from 0 to this (mm).
MAX_TZ_MM = 6500.0

#: ssl-vision's defaults for a camera never calibrated (its ``CameraParameters``).
DEFAULT_FOCAL = 500.0
DEFAULT_PRINCIPAL = (390.0, 290.0)
DEFAULT_T = (0.0, 1250.0, 3500.0)


def rotation(q) -> np.ndarray:
    """R (3, 3) of the quaternion q0..q3 (x, y, z, then the scalar w), normalised."""
    x, y, z, w = (float(v) for v in q)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not (math.isfinite(n) and n > 1e-9):
        raise ParameterError("q", f"the quaternion {tuple(q)} has no direction (a zero one: "
                             "never calibrated?)")  # fmt: skip
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip


def quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    """q0..q3 (x, y, z, w; w >= 0) of the rotation matrix R."""
    R = np.asarray(R, float)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        w, x = 0.25 * s, (R[2, 1] - R[1, 2]) / s
        y, z = (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        w, x = (R[2, 1] - R[1, 2]) / s, 0.25 * s
        y, z = (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        w, x = (R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s
        y, z = 0.25 * s, (R[1, 2] + R[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        w, x = (R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s
        y, z = (R[1, 2] + R[2, 1]) / s, 0.25 * s
    if w < 0:
        x, y, z, w = -x, -y, -z, -w
    return (float(x), float(y), float(z), float(w))


def distort(r_u: np.ndarray, k: float) -> np.ndarray:
    """r_d with r_u = r_d (1 + k r_d^2) (radii in focal lengths): the real root of
    k r^3 + r - r_u = 0 nearest r_u (for k > 0 the one real root; for k < 0 the branch
    through r_u = r_d at 0, while it exists: beyond it, NaN)."""
    r_u = np.asarray(r_u, float)
    if k == 0:
        return r_u.copy()
    r = r_u.copy()
    for _ in range(40):  # Newton from r_u: monotone on the branch through 0
        f = k * r**3 + r - r_u
        d = 3 * k * r**2 + 1
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(d > 0, f / d, np.nan)
        r = r - step
        if np.all(~np.isfinite(step) | (np.abs(step) <= 1e-15 * np.maximum(1.0, np.abs(r)))):
            break
    if k < 0:  # beyond r_d = 1 / sqrt(-3k) the model folds back: no image point there
        r = np.where((r <= 1.0 / math.sqrt(-3.0 * k)) & np.isfinite(r), r, np.nan)
    return r


def undistort(r_d: np.ndarray, k: float) -> np.ndarray:
    """r_u = r_d (1 + k r_d^2)."""
    r_d = np.asarray(r_d, float)
    return r_d * (1.0 + k * r_d * r_d)


@dataclass(frozen=True)
class SSLCamera:
    """One camera in ssl-vision's legacy model (see the module docstring)."""

    focal_length: float
    principal_point: tuple[float, float]
    distortion: float
    q: tuple[float, float, float, float]
    t: tuple[float, float, float]
    image: tuple[int, int] = (0, 0)  # width, height (px); (0, 0): not known

    @property
    def R(self) -> np.ndarray:
        return rotation(self.q)

    @property
    def position(self) -> np.ndarray:
        """Where the camera hangs (mm): -R^T t."""
        return -self.R.T @ np.asarray(self.t, float)

    def to_camera(self, p) -> np.ndarray:
        """Field points (M, 3) in the camera's frame."""
        return np.asarray(p, float) @ self.R.T + np.asarray(self.t, float)

    def field_to_image(self, p) -> np.ndarray:
        """Pixels (M, 2) of field points (M, 3); NaN for those behind the camera or
        where the distortion has no image point."""
        c = self.to_camera(p)
        z = c[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            xu, yu = c[:, 0] / z, c[:, 1] / z
            ru = np.hypot(xu, yu)
            rd = distort(ru, self.distortion)
            s = np.where(ru > 0, rd / ru, 1.0)
        out = np.column_stack([self.focal_length * xu * s + self.principal_point[0],
                               self.focal_length * yu * s + self.principal_point[1]])  # fmt: skip
        out[~(z > 0)] = np.nan
        return out

    def image_to_field(self, px, height: float = 0.0) -> np.ndarray:
        """Field points (M, 3) on the plane z = ``height`` seen at pixels (M, 2); NaN
        where the ray does not reach the plane."""
        px = np.asarray(px, float)
        xd = (px[:, 0] - self.principal_point[0]) / self.focal_length
        yd = (px[:, 1] - self.principal_point[1]) / self.focal_length
        rd = np.hypot(xd, yd)
        ru = undistort(rd, self.distortion)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(rd > 0, ru / rd, 1.0)
        ray_c = np.column_stack([xd * s, yd * s, np.ones(len(px))])
        R = self.R
        ray = ray_c @ R  # R^T applied to each ray
        c = self.position
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = (height - c[2]) / ray[:, 2]
        out = c + lam[:, None] * ray
        out[~(lam > 0)] = np.nan
        return out

    def in_image(self, px, margin: float = 0.0) -> np.ndarray:
        """Whether pixels (M, 2) lie in the image, at least ``margin`` px from its edge."""
        w, h = self.image
        px = np.asarray(px, float)
        u, v = px[:, 0], px[:, 1]
        with np.errstate(invalid="ignore"):
            return (u >= margin) & (u <= w - margin) & (v >= margin) & (v <= h - margin)

    @property
    def never_calibrated(self) -> bool:
        """At ssl-vision's defaults (or a zero rotation): a camera never calibrated."""
        zero = not any(abs(v) > 0 for v in self.q)
        defaults = (abs(self.focal_length - DEFAULT_FOCAL) < 1e-6
                    and all(abs(a - b) < 1e-6 for a, b in zip(self.t, DEFAULT_T)))  # fmt: skip
        return zero or defaults

    def to_dict(self) -> dict:
        return {
            "focal_length": self.focal_length,
            "principal_point": list(self.principal_point),
            "distortion": self.distortion,
            "q": list(self.q),
            "t": list(self.t),
            "image": list(self.image),
        }


def focal_of(lens: Lens) -> float:
    """The focal length (px) of ``lens`` across its image's width: (W / 2) / tan(hfov / 2);
    the height's gives the same for square pixels (their mean is taken)."""
    w, h = lens.resolution
    tu, tv = lens.tan_half
    return 0.5 * ((w / 2) / tu + (h / 2) / tv)


def axes_of(orientation: Orientation) -> np.ndarray:
    """R (3, 3): the rows the camera's x (the image width's direction), y (its rows going
    down: A x U) and z (the optical axis) in the field."""
    U, _V, A = orientation.axes()
    return np.vstack([U, np.cross(A, U), A])


def from_camplan(position, orientation: Orientation, lens: Lens, k: float = 0.0) -> SSLCamera:
    """ssl-vision's model of a camera of camplan's at ``position`` (mm)."""
    if lens is None:
        raise ParameterError("lens", "a camera without a lens has no ssl-vision model")
    R = axes_of(orientation)
    c = np.asarray(position, float)
    t = -R @ c
    w, h = lens.resolution
    return SSLCamera(focal_of(lens), (w / 2.0, h / 2.0), float(k), quaternion(R),
                     (float(t[0]), float(t[1]), float(t[2])), (int(w), int(h)))  # fmt: skip


def to_camplan(cam: SSLCamera) -> tuple[np.ndarray, Orientation]:
    """(position, orientation) of camplan's for an ssl-vision camera: the optical axis and
    the image width's direction as its rotation gives them, as pitch, yaw and roll."""
    R = cam.R
    U, A = R[0], R[2]
    return cam.position, orientation_of(U, A)


def orientation_of(U, A) -> Orientation:
    """The pitch, yaw and roll whose axes are the image width's direction ``U`` and the
    optical axis ``A`` (see :meth:`Orientation.axes`): yaw turns about z, then pitch tips
    the optical axis toward U, then roll turns it toward V."""
    U, A = np.asarray(U, float), np.asarray(A, float)
    # axes(): a0 = (sin p, 0, -cos p), u0 = (cos p, 0, sin p); roll r turns a toward v0 =
    # (0, 1, 0): a1 = a0 cos r + v0 sin r; then yaw about z. So a1.y = sin r, and in the
    # turned frame u0 stays in the x-z plane.
    u0, a1 = _unyaw(U, A)
    roll = math.degrees(math.asin(max(-1.0, min(1.0, float(a1[1])))))
    yaw = math.degrees(math.atan2(U[1], U[0]))
    pitch = math.degrees(math.atan2(u0[2], u0[0]))
    o = Orientation(_tidy(pitch), _tidy(yaw), _tidy(roll))
    # (a check that the angles give the axes back, to the float's precision)
    U2, _, A2 = o.axes()
    if np.abs(U2 - U).max() > 1e-6 or np.abs(A2 - A).max() > 1e-6:
        raise ParameterError("orientation", "the camera's rotation is not one camplan can turn to "
                             "(pitch or roll of 89 degrees or more)")  # fmt: skip
    return o


def _unyaw(U, A):
    """U and A turned back by U's yaw (U then lies in the x-z plane)."""
    y = math.atan2(U[1], U[0])
    c, s = math.cos(-y), math.sin(-y)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return rot @ U, rot @ A


def _tidy(deg: float) -> float:
    """An angle without "-0" or 1e-14's."""
    r = round(deg, 9)
    return 0.0 if r == 0 else r
