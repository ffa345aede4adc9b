"""A scenario: the field, the model, the raster and the robot distribution together."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from camplan.core.errors import ParameterError
from camplan.core.kernels.convention import model_inputs, raster_inputs
from camplan.core.model.distribution import Distribution
from camplan.core.model.field import Field, preset, venue
from camplan.core.model.parameters import (
    MAX_CAMERA_HEIGHT_MM,
    MAX_CAMERAS,
    Model,
    Raster,
    check_camera_height,
    check_number,
)

#: No camera coordinate lies farther than this from the field's centre (mm).
FAR_MM = 200_000.0

FIELD_KEYS = {f.name for f in dataclasses.fields(Field)} - {"name"}
MODEL_KEYS = {f.name for f in dataclasses.fields(Model)}


@dataclass(frozen=True)
class SearchRange:
    """Rectangle (mm) in which the solver may place cameras."""

    xmin: float
    xmax: float
    ymin: float
    ymax: float

    def __post_init__(self):
        for name in ("xmin", "xmax", "ymin", "ymax"):
            object.__setattr__(
                self,
                name,
                check_number(f"search_range.{name}", getattr(self, name), positive=False),
            )
        if self.xmax < self.xmin or self.ymax < self.ymin:
            raise ParameterError("search_range", "must have xmin <= xmax and ymin <= ymax")

    @property
    def lower(self) -> np.ndarray:
        return np.array([self.xmin, self.ymin])

    @property
    def upper(self) -> np.ndarray:
        return np.array([self.xmax, self.ymax])

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


class Scenario:
    """Everything E''' depends on except the cameras.

    Build one with :meth:`from_preset`; change parts with :meth:`replace`.
    The distribution defines the raster: a distribution on another raster is rejected.
    """

    def __init__(
        self,
        field: Field,
        model: Model,
        raster: Raster,
        distribution: Distribution | None = None,
        search_range: SearchRange | None = None,
    ):
        self.field = field
        self.model = model
        self.raster = raster
        if distribution is None:
            distribution = Distribution.uniform(raster)
        elif distribution.p.shape != raster.shape or not (
            np.allclose(distribution.x_mm, raster.x) and np.allclose(distribution.y_mm, raster.y)
        ):
            raise ParameterError(
                "distribution",
                f"{distribution.source!r} lies on a {distribution.p.shape[0]} x "
                f"{distribution.p.shape[1]} raster, the scenario's is {raster.nx} x {raster.ny} "
                f"(step {raster.step:g} mm)",
            )
        self.distribution = distribution
        if search_range is None:
            search_range = SearchRange(raster.xmin, raster.xmax, raster.ymin, raster.ymax)
        self.search_range = search_range
        # Kernel inputs, computed once: see camplan.core.kernels.convention.
        self.kernel = raster_inputs(raster.x, raster.y, distribution.p)
        self.kernel_model = model_inputs(model, MAX_CAMERA_HEIGHT_MM, FAR_MM)

    @classmethod
    def from_preset(
        cls,
        name: str = "f180-2006",
        *,
        grid_step: float = 50.0,
        area=None,
        search_range=None,
        distribution: Distribution | None = None,
        **overrides,
    ) -> Scenario:
        """A scenario for field preset ``name``.

        Parameters
        ----------
        name : str
            ``f180-2006``, ``ssl-div-b`` or ``ssl-div-a``.
        grid_step : float
            Raster step in mm (default 50).
        area : (xmin, xmax, ymin, ymax), optional
            Raster area F; default the playing area plus its margins.
        search_range : (xmin, xmax, ymin, ymax), optional
            Where cameras may be placed; default the raster area.
        distribution : Distribution, optional
            Robot distribution; default uniform. Its raster replaces ``area`` and ``grid_step``.
        **overrides
            Any field dimension (``length``, ``width``, ``margin_touch``...) or model
            parameter (``r_R``, ``z_R``, ``r_B``, ``camera_height``).
        """
        unknown = set(overrides) - FIELD_KEYS - MODEL_KEYS
        if unknown:
            raise ParameterError(
                sorted(unknown)[0], "is neither a field dimension nor a model parameter"
            )
        field = preset(name, **{k: v for k, v in overrides.items() if k in FIELD_KEYS})
        model = Model(**{k: v for k, v in overrides.items() if k in MODEL_KEYS})
        if distribution is not None:
            raster = distribution.raster
        else:
            a = field.area if area is None else tuple(area)
            if len(a) != 4:
                raise ParameterError("area", "must be (xmin, xmax, ymin, ymax)")
            raster = Raster(*a, step=grid_step)
        sr = None if search_range is None else SearchRange(*search_range)
        return cls(field, model, raster, distribution, sr)

    @classmethod
    def of_venue(cls, name: str | None = None, **kwargs) -> Scenario:
        """:meth:`from_preset` with the venue's camera height and raster step (see
        :data:`camplan.core.model.field.VENUES`: what the window's template and the
        command line's ``--preset`` start on; None: the default preset); ``kwargs`` as
        :meth:`from_preset` takes them, and override the venue's values."""
        v = venue(name)
        kwargs.setdefault("grid_step", v.grid_step)
        kwargs.setdefault("camera_height", v.camera_height)
        return cls.from_preset(v.preset, **kwargs)

    def replace(
        self, *, field=None, model=None, raster=None, distribution=None, search_range=None
    ) -> Scenario:
        raster = raster or (distribution.raster if distribution is not None else self.raster)
        if distribution is None and raster == self.raster:
            distribution = self.distribution
        return Scenario(
            field or self.field,
            model or self.model,
            raster,
            distribution,
            search_range or (self.search_range if raster == self.raster else None),
        )

    def with_distribution(self, distribution: Distribution) -> Scenario:
        """The same scenario on ``distribution`` (and its raster)."""
        return self.replace(distribution=distribution)

    def cameras_array(self, cameras, where: str = "cameras") -> np.ndarray:
        """Validate cameras given as (N, 2) or (N, 3) mm; return (N, 3) with default heights."""
        if (
            isinstance(cameras, (list, tuple))
            and cameras
            and all(isinstance(r, (list, tuple)) for r in cameras)
        ):
            lengths = {len(r) for r in cameras}
            if not lengths <= {2, 3}:
                raise ParameterError(where, "every camera needs 2 or 3 coordinates (x, y[, z])")
            cameras = [list(r) + [self.model.camera_height] * (3 - len(r)) for r in cameras]
        try:
            c = np.array(cameras, dtype=np.float64)
        except (TypeError, ValueError):
            raise ParameterError(where, "must be numbers in an (N, 2) or (N, 3) array") from None
        if c.ndim == 1 and c.size in (2, 3):
            c = c[None, :]
        if c.ndim != 2 or c.shape[1] not in (2, 3):
            raise ParameterError(where, f"must have shape (N, 2) or (N, 3), got {c.shape}")
        n = c.shape[0]
        if n < 1 or n > MAX_CAMERAS:
            raise ParameterError(where, f"N must be between 1 and {MAX_CAMERAS}, got {n}")
        if not np.all(np.isfinite(c)):
            i = int(np.argwhere(~np.isfinite(c))[0][0])
            raise ParameterError(where, f"camera {i + 1} has a non-finite coordinate")
        if c.shape[1] == 2:
            c = np.column_stack([c, np.full(n, self.model.camera_height)])
        for i in range(n):
            check_camera_height(f"{where}[{i + 1}].z", c[i, 2], self.model)
        if np.any(np.abs(c) > FAR_MM):
            raise ParameterError(where, "a coordinate is absurdly far from the field")
        return c

    def to_dict(self) -> dict:
        return {
            "field": self.field.to_dict(),
            "model": {
                **self.model.to_dict(),
                "grid_step": self.raster.step,
                "area": self.raster.to_dict(),
                "search_range": self.search_range.to_dict(),
            },
            "distribution": self.distribution.describe(),
        }
