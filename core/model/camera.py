"""Real cameras: lens, orientation, what they see on the floor, and pixel density.

A camera looks straight down by default. Its orientation is given as pitch, roll
and yaw in degrees, applied in that order to the straight-down camera:

- pitch tilts the optical axis toward the image's width direction (+x at yaw 0),
- roll tilts it toward the image's height direction (+y at yaw 0),
- yaw turns the camera about the vertical (counter-clockwise seen from above).

At yaw 0 the horizontal field of view and the image width run along the field's
x axis. A lens is given as horizontal and vertical field of view, or as focal
length and sensor size (mm), with an image resolution in pixels. A camera with
no lens keeps the paper's assumption: it sees the whole raster area.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from importlib import resources

import numpy as np

from camplan.core.errors import CamplanError, ParameterError
from camplan.core.validate import number, whole


@dataclass(frozen=True)
class Lens:
    """Field of view (degrees, full angles) and image size (pixels); ``distortion``:
    ssl-vision's one radial distortion k (r_u = r_d (1 + k r_d^2) on normalised image
    coordinates; 0 for none): the views (coverage, risk, pixel size, footprints), the
    ssl-vision settings, the calibration checks and the seams use the distorted mapping
    (``distortion_source``: where the catalogue's figure comes from)."""

    hfov_deg: float
    vfov_deg: float
    resolution: tuple[int, int] = (1920, 1200)
    name: str = ""
    distortion: float = 0.0
    distortion_source: str = ""

    def __post_init__(self):
        for attr in ("hfov_deg", "vfov_deg"):
            v = getattr(self, attr)
            angle = "an angle between 0 and 179 degrees"
            v = number(attr, v, what=angle)
            if not 0 < v < 179:
                raise ParameterError(attr, f"must be {angle}, got {v!r}")
            object.__setattr__(self, attr, v)
        try:
            w, h = self.resolution
        except (TypeError, ValueError):
            raise ParameterError(
                "resolution", f"must be [width, height], got {self.resolution!r}"
            ) from None
        w = whole("resolution width", w, 1, 100_000)
        h = whole("resolution height", h, 1, 100_000)
        object.__setattr__(self, "resolution", (w, h))
        k = number("distortion", self.distortion, what="a number (ssl-vision's k)")
        if not -1.0 <= k <= 2.0:  # ssl-vision's own range for it
            raise ParameterError(
                "distortion", f"must be from -1 to 2 (ssl-vision's range), got {k:g}"
            )
        object.__setattr__(self, "distortion", float(k))

    @classmethod
    def from_focal(
        cls,
        focal_mm: float,
        sensor_w_mm: float,
        sensor_h_mm: float,
        resolution=(1920, 1200),
        name: str = "",
    ) -> Lens:
        """Lens from focal length and sensor size: fov = 2 atan(sensor / (2 f))."""
        for n, v in (
            ("focal_mm", focal_mm),
            ("sensor_w_mm", sensor_w_mm),
            ("sensor_h_mm", sensor_h_mm),
        ):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ParameterError(n, f"must be a positive number of mm, got {v!r}")
        return cls(
            math.degrees(2 * math.atan(sensor_w_mm / (2 * focal_mm))),
            math.degrees(2 * math.atan(sensor_h_mm / (2 * focal_mm))),
            tuple(resolution),
            name,
        )

    @property
    def tan_half(self) -> tuple[float, float]:
        return (
            math.tan(math.radians(self.hfov_deg) / 2),
            math.tan(math.radians(self.vfov_deg) / 2),
        )

    def to_dict(self) -> dict:
        d = {
            "hfov_deg": float(self.hfov_deg),
            "vfov_deg": float(self.vfov_deg),
            "resolution": list(self.resolution),
        }
        if self.name:
            d["name"] = self.name
        if self.distortion:
            d["distortion"] = self.distortion
        if self.distortion_source:
            d["distortion_source"] = self.distortion_source
        return d

    @classmethod
    def from_dict(cls, d: dict, where: str = "lens") -> Lens:
        try:
            res = d.get("resolution", [1920, 1200])
            name = d.get("name", "")
            if not isinstance(name, str):
                raise TypeError(f"name must be text, got {name!r}")
            if not isinstance(res, (list, tuple)) or len(res) != 2:
                raise TypeError(f"resolution must be [w, h], got {res!r}")
            source = d.get("distortion_source", "")
            if not isinstance(source, str):
                raise TypeError(f"distortion_source must be text, got {source!r}")
            # numbers as the file has them: "60" (text) is not an angle
            lens = cls(d["hfov_deg"], d["vfov_deg"], (res[0], res[1]), name,
                       d.get("distortion", 0.0), source)  # fmt: skip
        except (KeyError, TypeError, ValueError, IndexError) as e:
            raise ParameterError(
                where, f"needs hfov_deg, vfov_deg and resolution [w, h] ({e})"
            ) from None
        if "distortion" not in d and name:
            # a catalogue lens written before lenses carried their distortion: the
            # catalogue's (the same lens: the same fields of view and image)
            known = _catalogue_or_none().get(name)
            if (
                known is not None
                and dataclasses.replace(known, distortion=0.0, distortion_source="") == lens
            ):
                return known
        return lens


@dataclass(frozen=True)
class Orientation:
    pitch: float = 0.0
    yaw: float = 0.0
    roll: float = 0.0

    def __post_init__(self):
        for attr in ("pitch", "yaw", "roll"):
            v = number(attr, getattr(self, attr), what="a finite angle in degrees")
            object.__setattr__(self, attr, v)
        if abs(self.pitch) >= 89 or abs(self.roll) >= 89:
            raise ParameterError("orientation", "pitch and roll must stay below 89 degrees")

    @property
    def is_down(self) -> bool:
        return self.pitch == 0 and self.roll == 0

    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World directions of the image width u, image height v and the optical axis a."""
        p, r, y = (math.radians(v) for v in (self.pitch, self.roll, self.yaw))
        a = np.array([math.sin(p), 0.0, -math.cos(p)])
        u = np.array([math.cos(p), 0.0, math.sin(p)])
        v = np.array([0.0, 1.0, 0.0])
        a, v = a * math.cos(r) + v * math.sin(r), v * math.cos(r) - a * math.sin(r)
        cz, sz = math.cos(y), math.sin(y)
        rot = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
        return rot @ u, rot @ v, rot @ a

    def axes_jacobian(self) -> np.ndarray:
        """(3, 3, 3): d(axis)/d(angle) per degree, indexed [angle (pitch, yaw, roll),
        axis (u, v, a), world component]; the derivative of :meth:`axes`."""
        p, r, y = (math.radians(v) for v in (self.pitch, self.roll, self.yaw))
        a0 = np.array([math.sin(p), 0.0, -math.cos(p)])
        u0 = np.array([math.cos(p), 0.0, math.sin(p)])
        v0 = np.array([0.0, 1.0, 0.0])
        a1 = a0 * math.cos(r) + v0 * math.sin(r)
        v1 = v0 * math.cos(r) - a0 * math.sin(r)
        cz, sz = math.cos(y), math.sin(y)
        rot = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
        drot = np.array([[-sz, -cz, 0.0], [cz, -sz, 0.0], [0.0, 0.0, 0.0]])
        # d/dpitch: da0 = u0, du0 = -a0; d/droll: da1 = v1, dv1 = -a1
        d_pitch = (-a0, -u0 * math.sin(r), u0 * math.cos(r))
        d_roll = (np.zeros(3), -a1, v1)
        out = np.empty((3, 3, 3))
        out[0] = [rot @ d for d in d_pitch]
        out[1] = [drot @ u0, drot @ v1, drot @ a1]
        out[2] = [rot @ d for d in d_roll]
        return out * (math.pi / 180.0)

    def to_dict(self) -> dict:
        return {"pitch": self.pitch, "yaw": self.yaw, "roll": self.roll}

    @classmethod
    def from_dict(cls, d: dict, where: str = "orientation") -> Orientation:
        if not isinstance(d, dict):
            raise ParameterError(where, f"must be an object of pitch, yaw, roll, got {d!r}")
        angles = []
        for name in ("pitch", "yaw", "roll"):
            v = d.get(name, 0.0)
            try:
                if isinstance(v, bool):
                    raise TypeError
                angles.append(float(v))
            except (TypeError, ValueError):
                raise ParameterError(
                    f"{where}.{name}", f"must be an angle in degrees, got {v!r}"
                ) from None
        return cls(*angles)


DOWN = Orientation()


def footprint(
    position,
    lens: Lens,
    orientation: Orientation = DOWN,
    height: float = 0.0,
    max_range: float = 1e6,
) -> np.ndarray:
    """The outline (M, 2) of what the camera sees on the plane z = ``height``,
    counter-clockwise: the image's boundary projected through the lens.

    Without distortion it is the 4 corners, each where the ray through an image corner
    meets the plane. A lens with distortion (ssl-vision's k, r_u = r_d (1 + k r_d^2))
    bends the image's edges: each edge is :data:`EDGE_POINTS` points, each undistorted
    before its ray is cast (past the fold of a k < 0, at the fold). A ray that does not
    reach the plane (tilted above the horizon) is cut at ``max_range``.
    """
    c = np.asarray(position, dtype=float)
    if c[2] <= height:
        raise ParameterError("z", f"camera at {c[2]:g} mm is not above the plane z = {height:g}")
    u, v, a = orientation.axes()
    tu, tv = lens.tan_half
    k = lens.distortion
    if k == 0.0:
        xu = np.array([-tu, tu, tu, -tu])
        yu = np.array([-tv, -tv, tv, tv])
    else:
        # the image's edges, counter-clockwise from (-1, -1), EDGE_POINTS points each
        xd, yd = tu * _EDGES[0], tv * _EDGES[1]
        rd2 = xd * xd + yd * yd
        if k < 0:
            r2 = rd2
            rd2 = np.minimum(r2, 1.0 / (-3.0 * k))  # the fold: no image point beyond it
            scale_in = np.sqrt(rd2 / np.maximum(r2, 1e-300))
            xd, yd = xd * scale_in, yd * scale_in
        xu, yu = xd * (1.0 + k * rd2), yd * (1.0 + k * rd2)
    d = a + xu[:, None] * u + yu[:, None] * v  # each image point's ray
    pts = np.empty((xu.size, 2))
    down = d[:, 2] < -1e-12
    t = (height - c[2]) / d[down, 2]
    pts[down] = (c + t[:, None] * d[down])[:, :2]
    if not down.all():  # rays at or above the horizon are cut at max_range
        h = d[~down, :2]
        h = h / np.maximum(np.sqrt(np.sum(h * h, axis=1)), 1e-12)[:, None]
        pts[~down] = c[:2] + h * max_range
    # counter-clockwise in the field's x-y plane
    x, y = pts[:, 0], pts[:, 1]
    twice_area = x[:-1] @ y[1:] - x[1:] @ y[:-1] + x[-1] * y[0] - x[0] * y[-1]
    return pts if twice_area > 0 else pts[::-1]


#: Points per image edge of a footprint whose lens has distortion (its edges are curves).
EDGE_POINTS = 16


def _edge_points() -> np.ndarray:
    """(2, 4 EDGE_POINTS): the image's boundary in units of its half sizes,
    counter-clockwise from the corner (-1, -1), EDGE_POINTS points per edge."""
    f = (np.linspace(-1.0, 1.0, EDGE_POINTS + 1)[:-1] + 1.0) / 2.0
    corners = np.array([(-1, -1), (1, -1), (1, 1), (-1, 1), (-1, -1)], dtype=float)
    x0, y0 = corners[:-1, 0, None], corners[:-1, 1, None]
    x1, y1 = corners[1:, 0, None], corners[1:, 1, None]
    return np.array([(x0 + f * (x1 - x0)).ravel(), (y0 + f * (y1 - y0)).ravel()])


_EDGES = _edge_points()


# -- the catalogue ----------------------------------------------------------------------------
def catalogue() -> dict[str, Lens]:
    """The camera/lens pairs of ``resources/cameras.json`` by name (editable there)."""
    ref = resources.files("camplan.resources") / "cameras.json"
    try:
        text = ref.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise CamplanError(f"resources/cameras.json: cannot be read ({e})") from None
    return parse_catalogue(text)


def parse_catalogue(text: str, where: str = "resources/cameras.json") -> dict[str, Lens]:
    """The lenses of a catalogue's JSON text (``{"cameras": [{name, hfov_deg, vfov_deg |
    focal_mm, sensor_mm, resolution}]}``); any problem raises CamplanError naming the
    entry."""
    try:
        data = json.loads(text)
    except (ValueError, RecursionError) as e:
        raise CamplanError(f"{where}: not JSON camplan reads ({e})") from None
    entries = data.get("cameras", []) if isinstance(data, dict) else None
    if not isinstance(entries, list):
        raise CamplanError(f"{where}: must be an object with a list 'cameras'")
    out = {}
    for i, entry in enumerate(entries):
        at = f"{where}: cameras[{i}]"
        if not isinstance(entry, dict):
            raise CamplanError(f"{at}: must be an object")
        try:
            name = entry["name"]
            if not isinstance(name, str) or not name.strip():
                raise ParameterError("name", "must be a non-empty text")
            res = entry.get("resolution", (1920, 1200))
            if not isinstance(res, (list, tuple)) or len(res) != 2:
                raise ParameterError("resolution", "must be [width, height] in pixels")
            res = tuple(res)
            if "hfov_deg" in entry:
                lens = Lens(entry["hfov_deg"], entry["vfov_deg"], res, name)
            else:
                sensor = entry["sensor_mm"]
                if not isinstance(sensor, (list, tuple)) or len(sensor) != 2:
                    raise ParameterError("sensor_mm", "must be [width, height] in mm")
                lens = Lens.from_focal(entry["focal_mm"], sensor[0], sensor[1], res, name)
            source = entry.get("distortion_source", "")
            if not isinstance(source, str):
                raise ParameterError("distortion_source", "must be text")
            lens = dataclasses.replace(lens, distortion=entry.get("distortion", 0.0),
                                       distortion_source=source)  # fmt: skip
        except KeyError as e:
            raise CamplanError(f"{at}: missing key {e}") from None
        except (TypeError, ValueError, OverflowError, ParameterError) as e:
            raise CamplanError(f"{at}: {e}") from None
        out[name] = lens
    return out


def _catalogue_or_none() -> dict:
    """The catalogue, or {} where it cannot be read (a plan is read all the same)."""
    try:
        return catalogue()
    except CamplanError:
        return {}


def lens_by_name(name: str) -> Lens:
    cat = catalogue()
    if name not in cat:
        raise ParameterError(
            "camera", f"{name!r} is not in the catalogue; choose one of: " + ", ".join(cat)
        )
    return cat[name]
