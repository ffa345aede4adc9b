"""The number validators: every parameter the user gives is checked by one of these, and a
bad one raises :class:`~camplan.core.errors.ParameterError` naming it."""

from __future__ import annotations

import math
import sys
from typing import Any

from camplan.core.errors import ParameterError


# numpy's scalar types count as numbers; numpy itself is not imported for them (a number
# can only be one of numpy's when numpy is loaded): the command line parses without it.
def _numpy_types(*names: str) -> tuple[Any, ...]:
    np = sys.modules.get("numpy")
    return () if np is None else tuple(getattr(np, n) for n in names)


#: Largest length the core accepts anywhere (mm): nothing in a sports hall is 200 m.
MAX_LENGTH_MM = 200_000.0
#: The required overlap k of coverage: 1 to this many cameras.
MAX_COVERAGE_K = 8


def number(
    name: str,
    value,
    *,
    positive: bool = False,
    low: float | None = None,
    high: float | None = None,
    what: str = "a number",
) -> float:
    """``value`` as a finite float (strings and booleans are not numbers), optionally
    positive and within [low, high]."""
    numeric = isinstance(value, (int, float)) or isinstance(
        value, _numpy_types("integer", "floating")
    )
    if isinstance(value, bool) or not numeric:
        raise ParameterError(name, f"must be {what}, got {value!r}")
    try:
        v = float(value)
    except OverflowError:
        raise ParameterError(name, f"is too large, got {value!r}") from None
    if not math.isfinite(v):
        raise ParameterError(name, f"must be finite, got {value!r}")
    if positive and v <= 0:
        raise ParameterError(name, f"must be positive, got {value!r}")
    if low is not None and v < low:
        raise ParameterError(name, f"must be at least {low:g}, got {value!r}")
    if high is not None and v > high:
        raise ParameterError(name, f"must be at most {high:g}, got {value!r}")
    return v


def whole(name: str, value, low: int, high: int) -> int:
    """``value`` as a whole number in [low, high] (booleans and floats are not)."""
    if (
        isinstance(value, bool)
        or not (isinstance(value, int) or isinstance(value, _numpy_types("integer")))
        or not low <= value <= high
    ):
        raise ParameterError(name, f"must be a whole number from {low} to {high}, got {value!r}")
    return int(value)


def numbers(name: str, values, counts) -> list[float]:
    """``values`` as a list of finite floats, as many as one of ``counts`` (int or tuple)."""
    counts = counts if isinstance(counts, tuple) else (counts,)
    want = " or ".join(map(str, counts))
    try:
        v = [float(x) for x in values]
    except (TypeError, ValueError, OverflowError):
        raise ParameterError(name, f"expected {want} numbers, got {values!r}") from None
    if len(v) not in counts or not all(map(math.isfinite, v)):
        raise ParameterError(name, f"expected {want} finite numbers, got {values!r}")
    return v


def coverage_k(value) -> int:
    """The required overlap k."""
    if (
        isinstance(value, bool)
        or not (isinstance(value, int) or isinstance(value, _numpy_types("integer")))
        or not (1 <= value <= MAX_COVERAGE_K)
    ):
        raise ParameterError(
            "coverage", f"k must be a whole number from 1 to {MAX_COVERAGE_K}, got {value!r}"
        )
    return int(value)


#: Random starts of one solve, at most, and by default.
MAX_RESTARTS = 100_000
DEFAULT_RESTARTS = 16
#: Largest seed of the random starts.
MAX_SEED = 2**63 - 1
