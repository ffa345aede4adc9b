"""Fletcher-Reeves conjugate gradient over camera positions, with multi-start (Sect. 4.2).

The solver is a plain generator, :func:`solve`, that yields a :class:`Progress`
record after every iteration and returns a :class:`Result`; every yield is a
progress report, a partial result and a cancellation point. :func:`optimize`
runs it to the end. :func:`sweep` solves for a range of camera counts and fits
E''' = a exp(-b N) (Fig. 12).

Stopping rule ("repeat while E''' decreases"): a restart ends when the
relative decrease of E''' over an iteration stays below ``rtol`` (default
1e-6) for three iterations in a row, when the projected gradient vanishes, when
a line search along steepest descent finds no decrease, or after ``max_iter``
iterations.

The package: :mod:`.records` (progress and result records), :mod:`.restarts` (restarts
side by side, merged in order; :func:`run` is :func:`camplan.core.steps.run`), :mod:`.numbering`
(how cameras are numbered), :mod:`.lensless` (the paper's problem), :mod:`.general`
(real cameras, constraints, orientations, robust figures), :mod:`.multistart`
(:func:`solve`, which picks one of the two, and :func:`optimize`) and :mod:`.sweeping`.
The names below are the package's interface.
"""

from __future__ import annotations

from camplan.core.solver.general import (
    ANGLE_UNITS,
    POLISH_CANDIDATES,
    POLISH_MAX_EVALS,
    POLISH_STEPS_MM,
    ROBUST,
    WORST_TEMPERATURE,
    PoseOptions,
    compass_polish,
)
from camplan.core.solver.multistart import (
    DEFAULT_MAX_ITER,
    DEFAULT_RTOL,
    optimize,
    solve,
)
from camplan.core.solver.numbering import (
    camera_order,
    renumber,
)
from camplan.core.solver.problem import Problem
from camplan.core.solver.records import (
    Polish,
    Progress,
    Result,
    Robust,
    Snapped,
)
from camplan.core.solver.restarts import (
    PRUNE_LAG,
    better_than,
    run,
    solver_threads,
)
from camplan.core.solver.sweeping import (
    SweepProgress,
    SweepRow,
    SweepTable,
    fit_exponential,
    sweep,
    sweep_steps,
)
from camplan.core.validate import DEFAULT_RESTARTS  # its old home, kept for scripts

__all__ = [
    "DEFAULT_RESTARTS",
    "ANGLE_UNITS",
    "DEFAULT_MAX_ITER",
    "DEFAULT_RTOL",
    "POLISH_CANDIDATES",
    "POLISH_MAX_EVALS",
    "POLISH_STEPS_MM",
    "PRUNE_LAG",
    "Polish",
    "Problem",
    "PoseOptions",
    "Progress",
    "ROBUST",
    "Result",
    "Robust",
    "Snapped",
    "SweepProgress",
    "SweepRow",
    "SweepTable",
    "WORST_TEMPERATURE",
    "better_than",
    "compass_polish",
    "camera_order",
    "renumber",
    "fit_exponential",
    "optimize",
    "run",
    "solve",
    "solver_threads",
    "sweep",
    "sweep_steps",
]
