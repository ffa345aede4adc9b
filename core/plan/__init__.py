"""The plan: the whole problem a user sets up, as one value.

A :class:`Plan` holds the field, model and raster (a :class:`Scenario`), the robot
distribution and the file it came from, the cameras with their lenses, orientations and
fixed flags, the mounting constraints, the coverage requirement and the solver options.
The command line parses flags into one, the window edits one through undoable commands,
and the layout file (``"format": "camplan-layout", "version": 2``) is its serialisation
plus the figures it scored (see :mod:`camplan.core.io.layout`).

The distribution is referenced by path and sha256. The path is stored relative to the
plan file when the distribution lies beside or below it, else absolute. Reading a plan
loads its distribution; when the file is missing or holds another grid,
:class:`DistributionMissing` says which file, unless the caller says what to use instead
(``distribution=`` or ``uniform=True``).
"""

from camplan.core.plan.plan import Plan, PlanParts, SolverOptions
from camplan.core.plan.reader import (
    FORMAT,
    MAX_JSON_BYTES,
    READABLE_VERSIONS,
    VERSION,
    DistributionMissing,
    files_a_plan_reads,
    read_json,
)

__all__ = [
    "FORMAT",
    "MAX_JSON_BYTES",
    "READABLE_VERSIONS",
    "VERSION",
    "DistributionMissing",
    "Plan",
    "PlanParts",
    "SolverOptions",
    "files_a_plan_reads",
    "read_json",
]
