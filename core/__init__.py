"""camplan's engine: field, model, distributions, risk, solver, layouts. No Qt here.

The calls users script batch studies with::

    from camplan.core import Scenario, evaluate, optimize, sweep
    sc = Scenario.from_preset("f180-2006")
    value = evaluate(sc, cameras)
    result = optimize(sc, n_cameras=9, seed=0)
    table = sweep(sc, range(2, 10), seed=0)
"""

from camplan.core._version import __version__  # noqa: E402
from camplan.core.camera import Lens, Orientation  # noqa: E402
from camplan.core.constraints import Constraints, Truss, Zone  # noqa: E402
from camplan.core.distribution import Distribution  # noqa: E402
from camplan.core.errors import (  # noqa: E402
    CamplanError,
    CamplanWarning,
    FileFormatError,
    ParameterError,
)
from camplan.core.field import PRESETS, Field  # noqa: E402
from camplan.core.layout import Layout  # noqa: E402
from camplan.core.model import Model, Raster  # noqa: E402
from camplan.core.risk import evaluate, risk_map, value_and_gradient  # noqa: E402
from camplan.core.scenario import Scenario, SearchRange  # noqa: E402
from camplan.core.solver import optimize, solve, sweep, sweep_steps  # noqa: E402
from camplan.core.views import Optic, view_report  # noqa: E402

__all__ = [
    "PRESETS",
    "CamplanError",
    "CamplanWarning",
    "Constraints",
    "Distribution",
    "Field",
    "FileFormatError",
    "Layout",
    "Lens",
    "Model",
    "Optic",
    "Orientation",
    "ParameterError",
    "Raster",
    "Scenario",
    "SearchRange",
    "Truss",
    "Zone",
    "__version__",
    "evaluate",
    "optimize",
    "risk_map",
    "solve",
    "sweep",
    "sweep_steps",
    "value_and_gradient",
    "view_report",
]
