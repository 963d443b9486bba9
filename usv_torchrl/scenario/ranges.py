"""The ``(lo, hi)`` arguments of the map, traffic and current generators, checked in one wording, and
which of their arguments a config section may set (:func:`section_keys`).

A range is refused, never rounded: ``n_obstacles=(2.5, 4)`` is an error, not ``(2, 4)``.
"""

from __future__ import annotations

import inspect
import math
import numbers
from collections.abc import Sequence


def _is_pair(value) -> bool:
    return isinstance(value, Sequence) and not isinstance(value, str) and len(value) == 2


def _is_int(v) -> bool:
    return isinstance(v, numbers.Integral) and not isinstance(v, bool)


def number_range(value, name: str, lo_min: float, hi_max: float | None = None,
                 lo_strict: bool = False) -> tuple[float, float]:
    """``value`` as ``(lo, hi)`` floats with ``lo_min <= lo <= hi <= hi_max`` (``<`` with ``lo_strict``).

    ``ValueError`` naming ``name`` for anything else (not a pair, a non-finite number, out of bounds).
    """
    if not (_is_pair(value) and all(isinstance(v, numbers.Real) and not isinstance(v, bool)
                                    and math.isfinite(v) for v in value)):
        raise ValueError(f"{name} must be a (lo, hi) pair of numbers, got {value!r}")
    lo, hi = float(value[0]), float(value[1])
    bound = f"{lo_min:g} {'<' if lo_strict else '<='} lo <= hi" + (f" <= {hi_max:g}" if hi_max is not None else "")
    if not ((lo > lo_min if lo_strict else lo >= lo_min) and lo <= hi and (hi_max is None or hi <= hi_max)):
        raise ValueError(f"{name} must satisfy {bound}, got {value!r}")
    return lo, hi


def count_range(value, name: str, lo_min: int) -> tuple[int, int]:
    """``value`` (an int, or a ``(lo, hi)`` pair of ints) as ``(lo, hi)`` with ``lo_min <= lo <= hi``."""
    if _is_int(value):
        lo = hi = int(value)
    elif _is_pair(value) and all(_is_int(v) for v in value):
        lo, hi = int(value[0]), int(value[1])
    else:
        raise ValueError(f"{name} must be an int or a (lo, hi) pair of ints, got {value!r}")
    if not lo_min <= lo <= hi:
        raise ValueError(f"{name} must satisfy {lo_min} <= lo <= hi, got {value!r}")
    return lo, hi


def section_keys(function) -> tuple[str, ...]:
    """The keyword arguments a config section may give the map generator ``function``
    (``random_traffic``, ``random_current``): all but the scenario, the seed and the track, which the
    caller sets."""
    return tuple(n for n in inspect.signature(function).parameters if n not in ("scenario", "seed", "track"))
