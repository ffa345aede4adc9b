"""The use cases' documented address, ``camplan.core.usecases``: the module is
:mod:`camplan.core.app.usecases`, and this name is that very module."""

import sys

from camplan.core.app import usecases as _usecases

sys.modules[__name__] = _usecases
