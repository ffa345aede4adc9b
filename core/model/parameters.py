"""The occlusion model's parameters and the raster of robot positions."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from camplan.core.errors import ParameterError, UsageError
from camplan.core.validate import MAX_LENGTH_MM, number

#: Largest raster the core accepts (points). ssl-div-a at 10 mm is 1.3 million.
MAX_RASTER_POINTS = 4_000_000
#: Largest number of cameras in one layout.
MAX_CAMERAS = 64


def check_number(name: str, value, *, positive=True, low=None, high=MAX_LENGTH_MM) -> float:
    """Return ``value`` as float, or raise :class:`ParameterError` naming ``name``
    (a length in mm: positive and at most MAX_LENGTH_MM unless told otherwise)."""
    return number(name, value, positive=positive, low=low, high=high)


@dataclass(frozen=True)
class Model:
    """Robot, ball and camera sizes of the occlusion model (mm), paper symbols.

    ``camera_height`` is the default height z_C of a camera given only (x, y).
    """

    r_R: float = 90.0
    z_R: float = 150.0
    r_B: float = 21.5
    camera_height: float = 4000.0

    def __post_init__(self):
        for name in ("r_R", "z_R", "r_B", "camera_height"):
            object.__setattr__(self, name, check_number(name, getattr(self, name)))
        check_camera_height("camera_height", self.camera_height, self)

    def to_dict(self) -> dict:
        return asdict(self)

    def coefficients(self, z_C: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Slope A, offset B and dA/dz_C of d = A u_R + B for cameras at heights ``z_C``.

        From Eqs. 6-8: u_B = (u_R + r_R)(z_C - 2 r_B) / (z_C - z_R), so
        d = u_B - u_R - r_R - r_B = A (u_R + r_R) - r_B with
        A = (z_R - 2 r_B) / (z_C - z_R).
        """
        z_C = np.asarray(z_C, dtype=np.float64)
        A = (self.z_R - 2 * self.r_B) / (z_C - self.z_R)
        B = A * self.r_R - self.r_B
        dA_dz = -(self.z_R - 2 * self.r_B) / (z_C - self.z_R) ** 2
        return A, B, dA_dz


#: The highest camera (mm): no hall a field is laid out in is higher.
MAX_CAMERA_HEIGHT_MM = 50_000.0


def check_camera_height(name: str, z: float, model: Model) -> None:
    # Eq. 6 divides by z_C - z_R: a camera at or below the robot's top sees nothing.
    if z <= model.z_R:
        raise ParameterError(name, f"{z:g} mm is not above the robot height z_R = {model.z_R:g} mm")
    if z > MAX_CAMERA_HEIGHT_MM:
        raise ParameterError(
            name, f"{z:g} mm: a camera at most {MAX_CAMERA_HEIGHT_MM:g} mm up (no hall is higher)"
        )


#: The finest raster step (mm): finer says nothing more about a ball 43 mm wide.
MIN_GRID_STEP_MM = 2.0


@dataclass(frozen=True)
class Raster:
    """Regular raster of robot positions: cell centres ``x``, ``y`` (mm), one step apart."""

    xmin: float
    xmax: float
    ymin: float
    ymax: float
    step: float = 50.0

    def __post_init__(self):
        step = check_number("grid_step", self.step, high=10_000)
        if step < MIN_GRID_STEP_MM:
            raise ParameterError(
                "grid_step", f"{step:g} mm is finer than the finest raster, {MIN_GRID_STEP_MM:g} mm"
            )
        object.__setattr__(self, "step", step)
        for name in ("xmin", "xmax", "ymin", "ymax"):
            v = check_number(f"area.{name}", getattr(self, name), positive=False)
            if abs(v) > MAX_LENGTH_MM:
                raise ParameterError(f"area.{name}", "is absurdly far from the field centre")
            object.__setattr__(self, name, v)
        if self.xmax <= self.xmin or self.ymax <= self.ymin:
            raise ParameterError("area", "must have xmin < xmax and ymin < ymax")
        n = self.nx * self.ny
        if n > MAX_RASTER_POINTS:
            raise ParameterError(
                "grid_step",
                f"{step:g} mm gives {self.nx} x {self.ny} = {n} raster points, "
                f"more than the limit of {MAX_RASTER_POINTS}",
            )

    @staticmethod
    def _count(span: float, step: float) -> int:
        return int(math.floor(span / step + 1e-9)) + 1

    @property
    def nx(self) -> int:
        return self._count(self.xmax - self.xmin, self.step)

    @property
    def ny(self) -> int:
        return self._count(self.ymax - self.ymin, self.step)

    @property
    def shape(self) -> tuple[int, int]:
        return (self.nx, self.ny)

    def _axis(self, lo: float, hi: float, n: int) -> np.ndarray:
        # Points centred in the span when it is not a whole number of steps.
        off = lo + ((hi - lo) - (n - 1) * self.step) / 2
        return off + self.step * np.arange(n, dtype=np.float64)

    @property
    def x(self) -> np.ndarray:
        return self._axis(self.xmin, self.xmax, self.nx)

    @property
    def y(self) -> np.ndarray:
        return self._axis(self.ymin, self.ymax, self.ny)

    def to_dict(self) -> dict:
        return {
            "xmin": self.xmin,
            "xmax": self.xmax,
            "ymin": self.ymin,
            "ymax": self.ymax,
            "step": self.step,
        }

    @classmethod
    def from_axes(cls, x: np.ndarray, y: np.ndarray, where: str = "grid") -> Raster:
        """The raster whose cell centres are ``x`` and ``y`` (regular, increasing)."""
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        if x.ndim != 1 or y.ndim != 1 or x.size < 2 or y.size < 2:
            raise ParameterError(where, "x_mm and y_mm must be 1-D with at least 2 points")
        step = float(x[1] - x[0])
        for name, a in (("x_mm", x), ("y_mm", y)):
            d = np.diff(a)
            if not np.all(np.isfinite(a)) or np.any(d <= 0) or np.ptp(d) > 1e-6 * step:
                raise ParameterError(where, f"{name} is not a regular increasing raster")
        if abs((y[1] - y[0]) - step) > 1e-6 * step:
            raise ParameterError(where, "x_mm and y_mm have different steps")
        return cls(float(x[0]), float(x[-1]), float(y[0]), float(y[-1]), step)


# -- camera counts as a user writes them (the command line's --cameras, the window's --sweep) --
def parse_counts(text: str, option: str = "--cameras") -> list[int]:
    """'2-9' -> [2, ..., 9]; '2,4,6' -> [2, 4, 6]; '5' -> [5]; an error names ``option``."""
    out: list[int] = []
    parts = text.split(",")
    try:
        if len(parts) > MAX_CAMERAS or len(text) > 1000:
            raise ValueError
        for part in parts:
            if "-" in part.strip()[1:]:
                lo, hi = part.split("-", 1)
                lo_i, hi_i = _count(lo), _count(hi)
                if hi_i < lo_i:
                    raise ValueError
                out.extend(range(lo_i, hi_i + 1))
            else:
                out.append(_count(part))
    except ValueError:
        raise UsageError(
            f"{option} {text[:60]!r}: expected counts from 1 to {MAX_CAMERAS}: a count, a "
            "range like 2-9 or a list like 2,4,6 (low to high)"
        ) from None
    twice = sorted({n for n in out if out.count(n) > 1})
    if twice:  # (a count solved twice would give the fit a point twice)
        raise UsageError(
            f"{option} {text[:60]!r}: each count once (given more than once: "
            f"{', '.join(map(str, twice))})"
        )
    return out


def _count(text: str) -> int:
    """A camera count, checked before anything is made of it."""
    t = text.strip()
    if not t.isdigit() or len(t) > 3 or not 1 <= int(t) <= MAX_CAMERAS:
        raise ValueError(t)
    return int(t)
