"""The venue as a log describes it: the field geometry, compared with a preset, and the
cameras as calibrated.

A camera's calibration (ssl-vision's SSL_GeometryCameraCalibration) places it by a
rotation and a translation: a field point p is at ``R p + t`` in the camera's frame
(z along the optical axis, x along the image's columns, y along its rows), R the
rotation of the unit quaternion (q0, q1, q2, q3), q3 its scalar part. The camera's
position is ``-R^T t`` (the log's derived_camera_world_tx/ty/tz). A pixel maps to the
normalised image point ((p - principal point) / focal length), whose distance r_d from
the centre is undistorted to r_u = r_d (1 + distortion r_d^2) (ssl-vision's radial
model). :func:`view_of` turns this into camplan's camera: the orientation (pitch, yaw,
roll, see :mod:`camplan.core.model.camera`) and a lens whose field of view the image spans
and which carries the camera's own distortion (camplan's views use the distorted mapping).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # the views (and their kernels) are loaded only for venue cameras
    from camplan.core.vision.views import Optic

from camplan.core.logs.reader import (
    REFEREE,
    TRACKER,
    VISION_2010,
    LogReader,
)
from camplan.core.model.camera import Lens, Orientation
from camplan.core.model.field import Field


def field_from_geometry(geo, name: str = "from log") -> Field | None:
    """A Field from an SSL_GeometryFieldSize, or None when it lacks the length or width."""
    if geo is None or not geo.field_length or not geo.field_width:
        return None

    def get(attr, default):
        v = getattr(geo, attr)
        return float(v) if geo.HasField(attr) and v > 0 else default

    boundary = get("boundary_width", 300.0)
    rounded = bool(geo.HasField("camplan_legacy_rounded") and geo.camplan_legacy_rounded)
    return Field(
        name=name,
        length=float(geo.field_length),
        width=float(geo.field_width),
        margin_touch=boundary,
        margin_goal=get("boundary_width_goal_line", boundary),
        goal_width=get("goal_width", 1000.0),
        goal_depth=get("goal_depth", 180.0),
        goal_height=get("goal_height", 160.0),
        defense_depth=get("penalty_area_depth", 1000.0),
        defense_width=get("penalty_area_width", 2000.0),
        defense_rounded=rounded,
        center_circle_radius=get("center_circle_radius", 500.0),
        line_width=get("line_thickness", 10.0),
        robots_per_team=11 if geo.field_length > 10000 else 6,
    )


_GEOMETRY_TO_FIELD = {
    "field_length": "length",
    "field_width": "width",
    "boundary_width": "margin_touch",
    "boundary_width_goal_line": "margin_goal",
    "goal_width": "goal_width",
    "goal_depth": "goal_depth",
    "penalty_area_depth": "defense_depth",
    "penalty_area_width": "defense_width",
    "center_circle_radius": "center_circle_radius",
}


def compare_fields(geo, chosen: Field) -> list:
    """Where the field size a log reports (SSL_GeometryFieldSize, or the dict of its
    fields that a log's summary keeps as ``field_geometry``) differs from ``chosen``.

    Only what the log actually states is compared.
    """
    if geo is None:
        return []
    if isinstance(geo, dict):
        stated = {k: v for k, v in geo.items() if isinstance(v, (int, float)) and v > 0}
    else:
        stated = {a: getattr(geo, a) for a in _GEOMETRY_TO_FIELD
                  if geo.HasField(a) and getattr(geo, a) > 0}  # fmt: skip
    out = []
    for attr, name in _GEOMETRY_TO_FIELD.items():
        if attr not in stated:
            continue
        a, b = float(stated[attr]), float(getattr(chosen, name))
        if abs(a - b) > 0.5:
            out.append(f"{attr} {a:g} mm in the log, {name} {b:g} mm in {chosen.name}")
    return out


def merged_field(first, second):
    """The field size ``first`` states, completed by what only ``second`` states (None
    where neither is there). Logs of 2014-2017 carry both vision streams: their 2014
    packets give the field's lines but no penalty_area_depth/width, the legacy ones the
    defense area (:func:`camplan.core.logs.messages.legacy_field`); the 2014 packet is taken,
    the legacy one fills it in."""
    if first is None or second is None:
        return first if first is not None else second
    out = type(first)()
    out.CopyFrom(first)
    for desc, value in second.ListFields():
        if desc.has_presence and not out.HasField(desc.name):
            setattr(out, desc.name, value)
    return out


# -- the cameras as calibrated ----------------------------------------------------------------
# ssl-vision's calibration of a camera nobody calibrated (its CameraParameters defaults)
DEFAULT_FOCAL = 500.0
DEFAULT_Q = (0.7, -0.7, 0.0, 0.0)
DEFAULT_T = (0.0, 1250.0, 3500.0)


@dataclass(frozen=True)
class CameraCalibration:
    """One camera's calibration as a log's geometry packet gives it."""

    camera_id: int
    focal_length: float
    principal_point: tuple[float, float]
    distortion: float
    q: tuple[float, float, float, float]
    t: tuple[float, float, float]
    derived: tuple[float, float, float] | None = None  # derived_camera_world_tx/ty/tz
    image: tuple[int, int] | None = None  # pixel_image_width/height, where sent

    @classmethod
    def from_message(cls, c) -> CameraCalibration:
        def get(name, default=0.0):
            return float(getattr(c, name)) if c.HasField(name) else default

        derived = None
        if c.HasField("derived_camera_world_tx"):
            derived = (get("derived_camera_world_tx"), get("derived_camera_world_ty"),
                       get("derived_camera_world_tz"))  # fmt: skip
        image = None
        if c.pixel_image_width > 0 and c.pixel_image_height > 0:
            image = (int(c.pixel_image_width), int(c.pixel_image_height))
        return cls(int(c.camera_id), get("focal_length"),
                   (get("principal_point_x"), get("principal_point_y")), get("distortion"),
                   (get("q0"), get("q1"), get("q2"), get("q3")),
                   (get("tx"), get("ty"), get("tz")), derived, image)  # fmt: skip

    @property
    def is_default(self) -> bool:
        """ssl-vision's default calibration: nobody calibrated this camera."""
        close = lambda a, b: all(abs(x - y) <= 1e-3 * max(1.0, abs(y)) for x, y in zip(a, b))  # noqa: E731
        return (abs(self.focal_length - DEFAULT_FOCAL) <= 1e-3 and close(self.q, DEFAULT_Q)
                and close(self.t, DEFAULT_T))  # fmt: skip

    def rotation(self) -> np.ndarray:
        """R (world to camera) of the normalised quaternion; ValueError for a zero one."""
        return quaternion_rotation(self.q)

    def position(self) -> np.ndarray:
        """The camera's position in the field (mm): the derived one the log states, else
        -R^T t."""
        if self.derived is not None:
            return np.array(self.derived, dtype=float)
        return -self.rotation().T @ np.array(self.t, dtype=float)


def quaternion_rotation(q) -> np.ndarray:
    """The rotation matrix of ssl-vision's quaternion (q0, q1, q2 the vector part, q3 the
    scalar), normalised first; a quaternion of length zero (or not numbers) is no
    rotation (ValueError)."""
    from camplan.core.errors import ParameterError
    from camplan.core.vision.sslcam import rotation

    try:
        return rotation(q)
    except ParameterError:
        raise ValueError(f"the quaternion {tuple(q)} has no direction") from None


def orientation_of(u, v, a) -> Orientation:
    """camplan's pitch, yaw, roll (degrees) of a camera whose image width, image height
    ("up" in the image) and optical axis point along the world directions u, v, a (an
    orthonormal frame with u x v = -a, as :meth:`camplan.core.model.camera.Orientation.axes`
    gives). Its inverse: u is (cos p, 0, sin p) turned by the yaw, so p = asin(u_z) and
    yaw = atan2(u_y, u_x); the axis, turned back by the yaw, is a0 cos r + (0, 1, 0) sin r,
    so r = asin of its y. A ParameterError when the camera does not look down or tilts
    89 degrees or more."""
    u, a = np.asarray(u, float), np.asarray(a, float)
    pitch = math.degrees(math.asin(max(-1.0, min(1.0, u[2]))))
    yaw = math.degrees(math.atan2(u[1], u[0]))
    cy, sy = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    back_y = -sy * a[0] + cy * a[1]  # y of Rz(-yaw) a
    roll = math.degrees(math.asin(max(-1.0, min(1.0, back_y))))
    if a[2] >= 0:
        from camplan.core.errors import ParameterError

        raise ParameterError("orientation", "the camera looks up, not at the field")
    return Orientation(pitch, yaw, roll)


def view_of(cal: CameraCalibration, image: tuple[int, int] | None = None):
    """(Orientation, Lens, where the image size came from) of a calibrated camera.

    The image size is the log's (pixel_image_width/height) where it has one, else
    ``image`` (a lens' resolution), else twice the principal point (ssl-vision puts it
    near the image's centre).

    Without distortion each edge's angle from the optical axis is that of its midpoint;
    the view is the one between the edges, centred on them (the axis turned by half
    their difference where the principal point is off centre). With distortion the lens
    carries the camera's own k, which is centred on the principal point: the view is
    the image's part centred there (as wide as the principal point's nearer edge allows
    on each axis: all of it when the point is at the image's centre), its edges at
    their distorted tangents, so that camplan scores the distorted mapping itself.
    """
    size, source = (cal.image, "log") if cal.image else (
        (image, "lens") if image else (
            (round(2 * cal.principal_point[0]), round(2 * cal.principal_point[1])),
            "principal point"))  # fmt: skip
    w, h = size
    f = cal.focal_length
    if not (f > 0 and w > 0 and h > 0):
        from camplan.core.errors import ParameterError

        raise ParameterError("focal_length", f"no view: focal length {f:g} px, image {w} x {h}")
    k = cal.distortion
    cx, cy = cal.principal_point
    rot = cal.rotation()
    cam_x, cam_y, cam_z = rot[0], rot[1], rot[2]  # the camera's axes in the field
    if k != 0.0:
        half_w, half_h = min(cx, w - cx), min(cy, h - cy)
        if not (half_w > 0 and half_h > 0):
            from camplan.core.errors import ParameterError

            raise ParameterError("principal_point", f"({cx:g}, {cy:g}) px is outside the "
                                 f"image of {w} x {h} px")  # fmt: skip
        hfov = math.degrees(2 * math.atan(half_w / f))
        vfov = math.degrees(2 * math.atan(half_h / f))
        size_scored = (max(1, round(2 * half_w)), max(1, round(2 * half_h)))
        said = "the venue's calibration"
        if size_scored != (int(w), int(h)):
            said += (f"; scored on the {size_scored[0]} x {size_scored[1]} px of its "
                     f"{int(w)} x {int(h)} px image centred on its principal point "
                     f"({cx:g}, {cy:g}), where the distortion is centred")  # fmt: skip
        lens = Lens(hfov, vfov, size_scored, distortion=k, distortion_source=said)
        return orientation_of(cam_x, -cam_y, cam_z), lens, source
    # angles of the image's edges from the optical axis, along its columns (x) and rows (y)
    left, right = math.atan(cx / f), math.atan((w - cx) / f)
    top, bottom = math.atan(cy / f), math.atan((h - cy) / f)
    hfov, vfov = math.degrees(left + right), math.degrees(top + bottom)
    turn_x, turn_y = (right - left) / 2, (bottom - top) / 2
    # the axis through the middle of the view, and the image's width and "up" about it
    a = cam_z + math.tan(turn_x) * cam_x + math.tan(turn_y) * cam_y
    a = a / np.linalg.norm(a)
    u = cam_x - (cam_x @ a) * a
    u = u / np.linalg.norm(u)
    v = np.cross(u, a)  # camplan's v is "up" in the image: u x v = -a
    lens = Lens(hfov, vfov, (int(w), int(h)), distortion_source="the venue's calibration")
    return orientation_of(u, v, a), lens, source


@dataclass(frozen=True)
class VenueCamera:
    """A camera of the venue as camplan scores it."""

    camera_id: int
    position: tuple[float, float, float]
    optic: Optic | None  # its real view; None: it cannot be given one (see ``problem``)
    uncalibrated: bool = False  # ssl-vision's default calibration
    image_from: str = ""  # "log", "lens" or "principal point"
    problem: str = ""  # why it is left out ("" when it is scored)

    def words(self) -> str:
        x, y, z = self.position
        head = f"camera {self.camera_id} at x {x:.0f}, y {y:.0f}, z {z:.0f} mm"
        if self.uncalibrated:
            return head + ": ssl-vision's default calibration (never calibrated)"
        if self.problem or self.optic is None or self.optic.lens is None:
            return head + f": {self.problem or 'placed by its position only'}"
        o, lens = self.optic.orientation, self.optic.lens
        return (head + f", pitch {o.pitch:.1f}, yaw {o.yaw:.1f}, roll {o.roll:.1f} deg, "
                f"view {lens.hfov_deg:.1f} x {lens.vfov_deg:.1f} deg "
                f"({lens.resolution[0]} x {lens.resolution[1]} px, image size from the "
                f"{self.image_from})")  # fmt: skip


def venue_camera(cal: CameraCalibration, image=None) -> VenueCamera:
    """The camera a calibration describes (see :func:`view_of`); a calibration that gives
    no view is kept with its ``problem`` named."""
    from camplan.core.errors import CamplanError
    from camplan.core.vision.views import Optic

    try:
        x, y, z = (float(v) for v in cal.position())
    except ValueError as e:
        return VenueCamera(cal.camera_id, (math.nan,) * 3, None, problem=str(e))
    pos = (x, y, z)
    if not all(math.isfinite(v) for v in pos):  # NaN or inf in the log's derived position
        return VenueCamera(
            cal.camera_id,
            pos,
            None,
            problem=(
                f"its calibration gives no finite position ({x:g}, {y:g}, {z:g} mm); left out"
            ),
        )
    if cal.is_default:
        return VenueCamera(cal.camera_id, pos, None, uncalibrated=True)
    if cal.derived is not None and not any(cal.q):
        # a position but no rotation (q0..q3 absent): the paper's camera, straight down
        return VenueCamera(cal.camera_id, pos, Optic(), image_from="position only")
    try:
        orient, lens, source = view_of(cal, image)
    except (CamplanError, ValueError) as e:
        return VenueCamera(cal.camera_id, pos, None, problem=f"its calibration gives no view ({e})")
    return VenueCamera(cal.camera_id, pos, Optic(lens, orient), image_from=source)


def default_view(cal: CameraCalibration, image=None) -> VenueCamera:
    """An uncalibrated camera scored on request: placed and turned as its default
    calibration says (straight down from 3.5 m), its view from f 500 px."""
    from camplan.core.vision.views import Optic

    x, y, z = (float(v) for v in cal.position())
    orient, lens, source = view_of(cal, image)
    return VenueCamera(cal.camera_id, (x, y, z), Optic(lens, orient), uncalibrated=True,
                       image_from=source)  # fmt: skip


@dataclass
class VenueCameras:
    """The cameras of a log's calibration, as scored: ``ids``, ``positions`` (N, 3) and
    ``optics`` of the scored ones; ``left_out`` the others (VenueCamera with why)."""

    ids: list
    positions: np.ndarray
    optics: list
    cameras: list  # every VenueCamera, scored or not
    left_out: list

    def notes(self, image_hint: str = "") -> list[str]:
        """One line per camera left out, and per camera whose image size was guessed
        (``image_hint``: how the user gives the real one)."""
        out = []
        for c in self.left_out:
            why = ("ssl-vision's default calibration: never calibrated, left out "
                   "(--uncalibrated scores it as that calibration places it)"
                   if c.uncalibrated else c.problem)  # fmt: skip
            out.append(f"camera {c.camera_id}: {why}")
        for c in self.cameras:
            if c.image_from == "position only":
                out.append(f"camera {c.camera_id}: its calibration gives a position but no "
                           "rotation (q0..q3): taken looking straight down, seeing the whole "
                           "area")  # fmt: skip
            if c.optic is not None and c.image_from == "principal point":
                w, h = c.optic.lens.resolution
                out.append(f"camera {c.camera_id}: the log gives no image size; taken as "
                           f"twice the principal point, {w} x {h} px"
                           + (f" ({image_hint})" if image_hint else ""))  # fmt: skip
        return out


def venue_cameras(scan, image=None, uncalibrated: bool = False) -> VenueCameras:
    """The venue's cameras from a log's calibrations (a :class:`GeometryScan`): each with
    its real view; cameras at ssl-vision's default calibration left out unless
    ``uncalibrated``; ``image``: the image size of cameras whose calibration has none."""
    from camplan.core.vision.views import Optic

    cams = []
    for cid in sorted(scan.raw):
        cal = scan.raw[cid]
        c = venue_camera(cal, image)
        if c.uncalibrated and uncalibrated:
            c = default_view(cal, image)
        cams.append(c)
    if not scan.raw:  # calibrations known by their position only
        cams = []
        for cid, xyz in sorted(scan.calibrations.items()):
            pos = (float(xyz[0]), float(xyz[1]), float(xyz[2]))
            finite = all(math.isfinite(v) for v in pos)
            cams.append(
                VenueCamera(
                    cid,
                    pos,
                    Optic() if finite else None,
                    problem="" if finite else "its calibration gives no finite position; left out",
                )
            )
    scored = [c for c in cams if c.optic is not None]
    left = [c for c in cams if c.optic is None]
    return VenueCameras(
        [c.camera_id for c in scored],
        np.array([c.position for c in scored], dtype=float).reshape(-1, 3),
        [c.optic for c in scored],
        cams,
        left,
    )


def geometry_of(geo, calib: dict, intr: dict, raw: dict | None = None):
    """Take the camera positions (and intrinsics, and the whole calibration into ``raw``)
    of a geometry packet; its field size."""
    for c in geo.calib:
        if raw is not None:
            raw[c.camera_id] = CameraCalibration.from_message(c)
        if c.HasField("derived_camera_world_tx"):
            calib[c.camera_id] = (
                c.derived_camera_world_tx,
                c.derived_camera_world_ty,
                c.derived_camera_world_tz,
            )
            intr[c.camera_id] = (c.focal_length, c.pixel_image_width, c.pixel_image_height)
    return geo.field if geo.HasField("field") else None


@dataclass
class GeometryScan:
    field_size: object | None
    calibrations: dict  # camera id -> (x, y, z) mm
    warnings: list
    intrinsics: dict = field(default_factory=dict)  # camera id -> (focal px, width, height)
    raw: dict = field(default_factory=dict)  # camera id -> CameraCalibration

    def cameras(self, image=None, uncalibrated: bool = False) -> VenueCameras:
        return venue_cameras(self, image, uncalibrated)


def scan_geometry(path, max_messages: int = 200_000) -> GeometryScan:
    """Field size and camera calibrations from the first geometry packets of a log.

    Reads until it has a field size and has seen calibrations for a while (geometry is
    sent periodically), or ``max_messages`` messages.
    """
    from camplan.core.logs.messages import decoded_messages  # protobuf: only now

    fields: dict = {}  # stream -> its field size
    # stream -> (positions, intrinsics, calibrations): the 2014 stream's win where both
    # streams calibrate a camera (they agree in the logs of 2014-2017)
    cams: dict = {False: ({}, {}, {}), True: ({}, {}, {})}
    with LogReader(path) as reader:
        since = None
        for n, (_, mtype, _, pkt) in enumerate(decoded_messages(reader)):
            if n >= max_messages:
                break
            if mtype in (REFEREE, TRACKER) or not pkt.HasField("geometry"):
                if since is not None and n - since > 2000:
                    break
                continue
            legacy = mtype == VISION_2010
            got = geometry_of(pkt.geometry, *cams[legacy])
            if got is not None:
                fields[legacy] = got
            since = n if since is None else since
        warnings = list(reader.warnings)
    field_size = merged_field(fields.get(False), fields.get(True))
    calib, intr, raw = ({**old, **new} for old, new in zip(cams[True], cams[False]))
    return GeometryScan(field_size, calib, warnings, intr, raw)
