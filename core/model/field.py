"""Field geometry: presets from the rules, every number overridable.

Coordinates follow SSL-Vision: origin at the field centre, x along the field's
length, y along its width, millimetres.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from camplan.core.errors import ParameterError
from camplan.core.validate import number


@dataclass(frozen=True)
class Field:
    """The markings of one field and the margins around it (all mm).

    The defense area is a rectangle ``defense_depth`` deep (along x) and
    ``defense_width`` wide (along y); with ``defense_rounded`` it is the 2006
    shape instead: two quarter circles of radius ``defense_depth`` joined by a
    straight stretch of ``defense_width - 2 * defense_depth``.
    """

    name: str
    length: float  # playing area along x, line to line
    width: float  # playing area along y
    margin_touch: float  # beyond the touch lines (|y| > width / 2)
    margin_goal: float  # behind the goal lines (|x| > length / 2)
    goal_width: float
    goal_depth: float
    goal_height: float
    defense_depth: float
    defense_width: float
    defense_rounded: bool
    center_circle_radius: float
    line_width: float
    robots_per_team: int

    def __post_init__(self):
        for f in dataclasses.fields(self):
            if f.name in ("name", "defense_rounded"):
                continue
            v = number(f.name, getattr(self, f.name), what="a finite number")
            if f.name == "robots_per_team":
                if v != int(v) or not 1 <= v <= 64:
                    raise ParameterError(f.name, f"must be a whole number from 1 to 64, got {v:g}")
                continue
            positive = f.name not in ("margin_touch", "margin_goal")
            if (v <= 0 if positive else v < 0) or v > 200_000:
                kind = "positive" if positive else "non-negative"
                raise ParameterError(f.name, f"must be {kind} and at most 200000 mm, got {v!r}")
        if self.goal_width >= self.width:
            raise ParameterError("goal_width", "must be smaller than the field width")
        if self.defense_width > self.width or 2 * self.defense_depth > self.length:
            raise ParameterError("defense_width", "the defense areas do not fit on the field")
        if self.defense_rounded and self.defense_width < 2 * self.defense_depth:
            raise ParameterError(
                "defense_width", "a rounded defense area is at least 2 * defense_depth wide"
            )

    @property
    def area(self) -> tuple[float, float, float, float]:
        """Playing area plus margins as (xmin, xmax, ymin, ymax): the default raster area F."""
        hx = self.length / 2 + self.margin_goal
        hy = self.width / 2 + self.margin_touch
        return (-hx, hx, -hy, hy)

    @property
    def playing_area(self) -> tuple[float, float, float, float]:
        hx, hy = self.length / 2, self.width / 2
        return (-hx, hx, -hy, hy)

    def replace(self, **changes) -> Field:
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> Field:
        names = {f.name for f in dataclasses.fields(cls)}
        missing = names - set(data)
        if missing:
            raise ParameterError("field", f"missing key(s) {sorted(missing)}")
        return cls(**{k: data[k] for k in names})


PRESETS: dict[str, Field] = {
    # RoboCup F180 rules 2006, the paper's case. Goal and defense area are approximate.
    "f180-2006": Field(
        name="f180-2006",
        length=4900,
        width=3400,
        margin_touch=300,
        margin_goal=300,
        goal_width=700,
        goal_depth=180,
        goal_height=160,
        defense_depth=500,
        defense_width=1350,
        defense_rounded=True,
        center_circle_radius=500,
        line_width=10,
        robots_per_team=5,
    ),
    "ssl-div-b": Field(
        name="ssl-div-b",
        length=9000,
        width=6000,
        margin_touch=300,
        margin_goal=300,
        goal_width=1000,
        goal_depth=180,
        goal_height=160,
        defense_depth=1000,
        defense_width=2000,
        defense_rounded=False,
        center_circle_radius=500,
        line_width=10,
        robots_per_team=6,
    ),
    "ssl-div-a": Field(
        name="ssl-div-a",
        length=12000,
        width=9000,
        margin_touch=300,
        margin_goal=600,
        goal_width=1800,
        goal_depth=180,
        goal_height=160,
        defense_depth=1800,
        defense_width=3600,
        defense_rounded=False,
        center_circle_radius=500,
        line_width=10,
        robots_per_team=11,
    ),
}


@dataclass(frozen=True)
class Venue:
    """What a field preset starts a plan on, the same wherever a plan starts: the window's
    File > New from template and the command line's ``--preset`` (whose plan is that
    template's, ``resources/templates/{template}.json``: its field, camera height, raster,
    lenses, orientations, coverage and solver options; a test checks that the template
    holds these values)."""

    preset: str
    template: str  # the template's key
    camera_height: float  # mm
    grid_step: float  # the raster's step (mm)


VENUES: dict[str, Venue] = {
    "f180-2006": Venue("f180-2006", "paper-f180-2006", 4000.0, 50.0),
    "ssl-div-b": Venue("ssl-div-b", "ssl-div-b", 6000.0, 100.0),
    "ssl-div-a": Venue("ssl-div-a", "ssl-div-a", 6000.0, 100.0),
}

#: The preset a plan starts on when none is named: the window's File > New and the
#: command line without ``--preset`` or ``--plan`` (the league's Division A setup).
DEFAULT_PRESET = "ssl-div-a"


def venue(name: str | None) -> Venue:
    """The venue of preset ``name`` (None: :data:`DEFAULT_PRESET`)."""
    try:
        return VENUES[DEFAULT_PRESET if name is None else name]
    except KeyError:
        raise ParameterError(
            "preset", f"unknown preset {name!r}; choose one of {', '.join(PRESETS)}"
        ) from None


def preset(name: str, **overrides) -> Field:
    """The field of preset ``name`` with any dimension replaced by ``overrides``."""
    try:
        base = PRESETS[name]
    except KeyError:
        raise ParameterError(
            "preset", f"unknown preset {name!r}; choose one of {', '.join(PRESETS)}"
        ) from None
    unknown = set(overrides) - {f.name for f in dataclasses.fields(Field)}
    if unknown:
        raise ParameterError(sorted(unknown)[0], "is not a field dimension")
    return base.replace(**overrides) if overrides else base
