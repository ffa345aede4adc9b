"""What reading logs takes and gives: the sampling options, the reading's progress records,
and a log's summary and occupancy.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from camplan.core.errors import ParameterError
from camplan.core.validate import number

SOURCES = ("auto", "vision", "tracker")


#: The slowest sampling rate (one sample a minute and a half): below it the ticks of
#: a match would not be a sample of it.
MIN_RATE_HZ = 0.01


@dataclass(frozen=True)
class OccupancyOptions:
    """How samples are taken from a log (see the module docstring)."""

    team: str = "all"  # "yellow", "blue", "all", or a team name from the referee messages
    mirror: bool = False  # rotate 180 deg whenever the robot's team defends positive x
    source: str = "auto"  # "auto", "vision" or "tracker"
    running_only: bool = True  # only running game time counts
    rate_hz: float = 10.0
    staleness_s: float = 0.5

    def __post_init__(self):
        if self.source not in SOURCES:
            raise ParameterError(
                "source", f"must be one of {', '.join(SOURCES)}, got {self.source!r}"
            )
        if not isinstance(self.team, str) or not self.team.strip():
            raise ParameterError("team", "must be yellow, blue, all or a team name")
        for name, lo, hi in (("rate_hz", MIN_RATE_HZ, 1000.0), ("staleness_s", 1e-3, 60.0)):
            number(name, getattr(self, name), positive=True, low=lo, high=hi)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class LoadProgress:
    """Reading progress: file ``index`` of ``files``, bytes of the file on disk read."""

    path: str
    index: int
    files: int
    bytes_read: int
    total_bytes: int
    messages: int
    cached: bool = False  # the samples of an earlier read of the same bytes were taken


@dataclass
class LogSummary:
    """What one log (or several) says besides robot positions."""

    path: str
    sha256: str = ""
    bytes: int = 0
    compressed: bool = False
    messages: dict = field(default_factory=dict)  # {"total": n, "by_type": {"3": n, ...}}
    undecodable: dict = field(default_factory=dict)
    duration_s: float = 0.0
    first_timestamp_ns: int | None = None
    last_timestamp_ns: int | None = None
    running_s: float = 0.0
    cameras: list = field(default_factory=list)  # [{"id", "frames", "position_mm"?}]
    teams: list = field(default_factory=list)  # [{"name", "yellow_s", "blue_s", ...}]
    referee: bool = False
    tracker_sources: list = field(default_factory=list)
    source_used: str = ""
    samples: dict = field(default_factory=dict)  # counted / dropped by reason
    field_geometry: dict | None = None
    warnings: list = field(default_factory=list)
    # where the cameras' frames came from: {"used": {camera id (text): "vision-2014" or
    # "vision-2010"}, "duplicates": frames of the other stream skipped}
    vision_streams: dict = field(default_factory=dict)
    # logged time (s) per referee state, "STAGE, COMMAND" (see referee.state_words)
    referee_states: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class LogOccupancy:
    """Counts from one log, the source they were taken from, and the summary."""

    counts: np.ndarray | None
    summary: LogSummary
    calibrations: dict  # camera id -> (x, y, z) mm from derived_camera_world_t*
    #: the field size the log states: its last SSL_GeometryFieldSize's fields, by name
    #: (the summary's ``field_geometry``), or None
    field_size: dict | None
    sample_period_s: float
    #: per colour, the robots counted and the sample times they were counted at
    #: ({"yellow": {"robots": 2150, "times": 200}, ...}): whose robots the counts hold
    robots: dict = field(default_factory=dict)


SUMMARY_TYPES: dict[str, Any] = {
    "path": str,
    "sha256": str,
    "bytes": int,
    "compressed": bool,
    "messages": dict,
    "undecodable": dict,
    "duration_s": (int, float),
    "first_timestamp_ns": (int, type(None)),
    "last_timestamp_ns": (int, type(None)),
    "running_s": (int, float),
    "cameras": list,
    "teams": list,
    "referee": bool,
    "tracker_sources": list,
    "source_used": str,
    "samples": dict,
    "field_geometry": (dict, type(None)),
    "warnings": list,
    "vision_streams": dict,
    "referee_states": dict,
}


def sampling_key(opts: OccupancyOptions) -> dict:
    """The options the samples depend on (the rest applies when they are binned)."""
    return {"source": opts.source, "rate_hz": opts.rate_hz, "staleness_s": opts.staleness_s}
