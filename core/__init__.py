"""camplan's engine: field, model, distributions, risk, solver, layouts. No Qt here."""

from camplan.core.distribution import Distribution
from camplan.core.errors import CamplanError, CamplanWarning, FileFormatError, ParameterError
from camplan.core.field import PRESETS, Field
from camplan.core.model import Model, Raster
from camplan.core.risk import evaluate, risk_map, value_and_gradient
from camplan.core.scenario import Scenario, SearchRange

__version__ = "0.1.0"

__all__ = [
    "PRESETS",
    "CamplanError",
    "CamplanWarning",
    "Distribution",
    "Field",
    "FileFormatError",
    "Model",
    "ParameterError",
    "Raster",
    "Scenario",
    "SearchRange",
    "__version__",
    "evaluate",
    "risk_map",
    "value_and_gradient",
]
