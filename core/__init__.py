"""camplan's engine: field, model, distributions, risk, solver, layouts. No Qt here.

The calls users script batch studies with::

    from camplan.core import Scenario, evaluate, optimize, sweep
    sc = Scenario.from_preset("f180-2006")
    value = evaluate(sc, cameras)
    result = optimize(sc, n_cameras=9, seed=0)
    table = sweep(sc, range(2, 10), seed=0)
"""

from typing import TYPE_CHECKING

from camplan.core._version import __version__

# The names below are imported when first used: reading logs (a worker process of
# --jobs) then starts without the numba kernels it does not need.
_EXPORTS = {
    "CamplanError": "camplan.core.errors",
    "CamplanWarning": "camplan.core.errors",
    "Constraints": "camplan.core.model.constraints",
    "Distribution": "camplan.core.model.distribution",
    "Field": "camplan.core.model.field",
    "FileFormatError": "camplan.core.errors",
    "Layout": "camplan.core.io.layout",
    "Lens": "camplan.core.model.camera",
    "Model": "camplan.core.model.parameters",
    "Optic": "camplan.core.vision.views",
    "Orientation": "camplan.core.model.camera",
    "PRESETS": "camplan.core.model.field",
    "ParameterError": "camplan.core.errors",
    "Raster": "camplan.core.model.parameters",
    "Scenario": "camplan.core.model.scenario",
    "SearchRange": "camplan.core.model.scenario",
    "Truss": "camplan.core.model.constraints",
    "Zone": "camplan.core.model.constraints",
    "evaluate": "camplan.core.vision.risk",
    "optimize": "camplan.core.solver",
    "risk_map": "camplan.core.vision.risk",
    "solve": "camplan.core.solver",
    "sweep": "camplan.core.solver",
    "sweep_steps": "camplan.core.solver",
    "value_and_gradient": "camplan.core.vision.risk",
    "view_report": "camplan.core.vision.views",
}


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'camplan.core' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))


if TYPE_CHECKING:  # the same names, for type checkers
    from camplan.core.errors import (  # noqa: F401
        CamplanError,
        CamplanWarning,
        FileFormatError,
        ParameterError,
    )
    from camplan.core.io.layout import Layout  # noqa: F401
    from camplan.core.model.camera import Lens, Orientation  # noqa: F401
    from camplan.core.model.constraints import Constraints, Truss, Zone  # noqa: F401
    from camplan.core.model.distribution import Distribution  # noqa: F401
    from camplan.core.model.field import PRESETS, Field  # noqa: F401
    from camplan.core.model.parameters import Model, Raster  # noqa: F401
    from camplan.core.model.scenario import Scenario, SearchRange  # noqa: F401
    from camplan.core.solver import optimize, solve, sweep, sweep_steps  # noqa: F401
    from camplan.core.vision.risk import evaluate, risk_map, value_and_gradient  # noqa: F401
    from camplan.core.vision.views import Optic, view_report  # noqa: F401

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
