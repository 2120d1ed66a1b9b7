"""Input checks, one of each kind, for the whole package.

Every check returns the value normalised (a Python ``int`` or ``float``, a tuple, a float
array) or raises ``ValueError`` with the message ``name=value is invalid: allowed ...``, so that
bad input is refused before any work starts. Booleans are never numbers here, strings never
numbers, complex numbers never real ones, and NaN or infinity never a finite number.

Obstacle sizes are matched with :func:`same_size` (within :data:`SIZE_TOL`), never with ``==``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, NoReturn

import numpy as np

SIZE_TOL = 1e-9  # m: two obstacle sizes closer than this are the same size
MAX_INDEX = 2**63 - 1  # seeds and seed indices are stored as 64-bit integers


def fail(name: str, value: Any, allowed: str) -> NoReturn:
    """Raise the package's one form of input error."""
    raise ValueError(f"{name}={value!r} is invalid: allowed {allowed}")


def _bounds_text(low: float | None, high: float | None, low_open: bool = False,
                 high_open: bool = False, unit: str = "") -> str:
    u = f" {unit}" if unit else ""
    if low is not None and high is not None:
        return f"in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}{u}"
    if low is not None:
        return f"{'>' if low_open else '>='} {low:g}{u}"
    if high is not None:
        return f"{'<' if high_open else '<='} {high:g}{u}"
    return ""


def _why(why: str) -> str:
    return f" ({why})" if why else ""


def is_integer(value: Any) -> bool:
    """Whether ``value`` is a Python or numpy integer (``True``/``False`` are not)."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def is_real(value: Any) -> bool:
    """Whether ``value`` is a real number (int or float, Python or numpy; no bool, str, complex)."""
    return isinstance(value, (int, float, np.integer, np.floating)) \
        and not isinstance(value, (bool, np.bool_))


def integer(value: Any, name: str, low: int | None = None, high: int | None = None,
            why: str = "") -> int:
    """``value`` as an ``int`` if it is an integer in ``[low, high]`` (either end optional)."""
    if not is_integer(value) or (low is not None and value < low) or (high is not None and value > high):
        ends = (f"in [{low}, {high}]" if low is not None and high is not None else
                f">= {low}" if low is not None else f"<= {high}" if high is not None else "")
        fail(name, value, f"an integer {ends}".rstrip() + _why(why))
    return int(value)


def positive_int(value: Any, name: str, high: int | None = None, why: str = "") -> int:
    """``value`` as an ``int`` if it is an integer >= 1 (and <= ``high``)."""
    return integer(value, name, 1, high, why)


def nonnegative_int(value: Any, name: str, high: int | None = None, why: str = "") -> int:
    """``value`` as an ``int`` if it is an integer >= 0 (and <= ``high``)."""
    return integer(value, name, 0, high, why)


def number(value: Any, name: str, low: float | None = None, high: float | None = None, *,
           low_open: bool = False, high_open: bool = False, unit: str = "", why: str = "") -> float:
    """``value`` as a ``float`` if it is a finite real number within the bounds (``low_open`` /
    ``high_open``: the end itself excluded). ``-0.0`` becomes ``0.0``."""
    ok = is_real(value) and math.isfinite(value)
    if ok and low is not None:
        ok = value > low if low_open else value >= low
    if ok and high is not None:
        ok = value < high if high_open else value <= high
    if not ok:
        fail(name, value, f"a finite number {_bounds_text(low, high, low_open, high_open, unit)}"
             .rstrip() + _why(why))
    return float(value) + 0.0


def one_of(value: Any, name: str, choices: Sequence[Any]) -> Any:
    """``value`` if it is one of ``choices`` (compared by type and value: ``1`` is not ``True``)."""
    if not any(type(value) is type(c) and value == c for c in choices):
        fail(name, value, f"one of {tuple(choices)!r}")
    return value


def flag(value: Any, name: str) -> bool:
    """``value`` if it is ``True`` or ``False``."""
    if not isinstance(value, (bool, np.bool_)):
        fail(name, value, "True or False")
    return bool(value)


def numbers(value: Any, name: str, low: float | None = None, high: float | None = None, *,
            low_open: bool = False, min_len: int = 1, max_len: int | None = None,
            distinct: bool = False, tol: float = 0.0, unit: str = "", why: str = ""
            ) -> tuple[float, ...]:
    """A sequence of finite real numbers within the bounds as a tuple of floats; ``min_len`` to
    ``max_len`` of them; with ``distinct``, no two within ``tol`` of each other."""
    bounds = _bounds_text(low, high, low_open, False, unit)
    length = (f"{min_len} to {max_len}" if max_len is not None else f"{min_len} or more")
    allowed = f"a sequence of {length} finite numbers {bounds}".rstrip() \
        + (", without duplicates" if distinct else "") + _why(why)
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Iterable) \
            or isinstance(value, np.ndarray) and value.ndim != 1:
        fail(name, value, allowed)
    items = list(value)
    if not min_len <= len(items) <= (max_len if max_len is not None else len(items)):
        fail(name, value, allowed)
    out = []
    for x in items:
        ok = is_real(x) and math.isfinite(x)
        if ok and low is not None:
            ok = x > low if low_open else x >= low
        if ok and high is not None:
            ok = x <= high
        if not ok:  # name the offending number itself
            fail(name, float(x) if is_real(x) else x, allowed)
        out.append(float(x) + 0.0)
    if distinct:
        srt = sorted(out)
        if any(b - a <= tol for a, b in zip(srt, srt[1:], strict=False)):
            fail(name, value, allowed)
    return tuple(out)


def array(value: Any, name: str, shape: tuple[int | None, ...] | None = None,
          low: float | None = None, high: float | None = None, *, low_open: bool = False,
          unit: str = "", slack: float = 0.0, what: str = "") -> np.ndarray:
    """``value`` as a float array if it is real-valued (no strings, booleans or complex
    numbers), every value finite and within ``[low - slack, high + slack]`` (``low_open``: above
    ``low``), and of ``shape`` (``None`` entries match any length). ``what`` describes the
    expected shape in the message."""
    arr = np.asarray(value)
    shape_text = ("shape " + "(" + ", ".join("n" if s is None else str(s) for s in shape)
                  + ("," if len(shape) == 1 else "") + ")") if shape is not None else ""
    desc = what or shape_text
    bounds = _bounds_text(low, high, low_open, unit=unit)
    if arr.dtype.kind not in "iuf":
        fail(name, short(value), f"real numbers {bounds}".rstrip() + (f", {desc}" if desc else ""))
    arr = arr.astype(float)
    if shape is not None and (arr.ndim != len(shape) or any(
            s is not None and n != s for n, s in zip(arr.shape, shape, strict=True))):
        fail(name, shaped(arr), desc)
    lo = -np.inf if low is None else low - slack
    hi = np.inf if high is None else high + slack
    good = np.isfinite(arr) & ((arr > lo) if low_open else (arr >= lo)) & (arr <= hi)
    if not good.all():
        fail(name, arr[~good].tolist()[:5] if arr.ndim else float(arr),
             f"finite values {bounds}".rstrip() + (f", {desc}" if desc else ""))
    return arr


class shaped:  # noqa: N801 (reads as a function in messages: shaped(q))
    """A stand-in for an array in a message: ``array of shape (...)``."""

    def __init__(self, value: Any) -> None:
        self.shape = np.shape(value)

    def __repr__(self) -> str:
        return f"array of shape {self.shape}"


def short(value: Any) -> Any:
    """A value short enough for a message (long arrays cut to their first values)."""
    if isinstance(value, np.ndarray):
        return value.ravel()[:5].tolist() + ["..."] if value.size > 5 else value.tolist()
    return value


def velocity_bounds(name_low: str, name_high: str, low: Any, high: Any) -> tuple[float, float]:
    """``(low, high)`` as floats if ``0 <= low <= high`` (m/s), both finite."""
    low = number(low, name_low, 0.0, unit="m/s")
    if not (is_real(high) and math.isfinite(high) and high >= low):
        fail(name_high, high, f"a finite number >= {name_low}={low:g} m/s")
    return low, float(high) + 0.0


def seed_indices(value: Any, name: str = "seeds") -> np.ndarray:
    """One or more distinct integers in ``[0, 2**63 - 1]`` as an ``int64`` array."""
    allowed = "one or more distinct integers in [0, 2**63 - 1]"
    items = list(value) if isinstance(value, (Sequence, np.ndarray, range)) \
        and not isinstance(value, (str, bytes)) else None
    if not items or any(not is_integer(x) or not 0 <= x <= MAX_INDEX for x in items) \
            or len(set(int(x) for x in items)) != len(items):
        fail(name, value, allowed)
    return np.array([int(x) for x in items], dtype=np.int64)


def same_size(a: float, b: float) -> bool:
    """Whether two obstacle sizes (m) are the same (within :data:`SIZE_TOL`)."""
    return abs(float(a) - float(b)) < SIZE_TOL


def size_position(size: float, sizes: Iterable[float]) -> int | None:
    """Index of the first of ``sizes`` that is ``size`` (:func:`same_size`), or ``None``."""
    return next((i for i, s in enumerate(sizes) if same_size(s, size)), None)


def value_at_size(table: Mapping[float, float], size: float, default: float = math.nan) -> float:
    """The value ``table`` gives for obstacle ``size`` (keys matched by :func:`same_size`)."""
    return next((float(v) for k, v in table.items() if same_size(k, size)), default)


__all__ = ["MAX_INDEX", "SIZE_TOL", "array", "fail", "flag", "integer", "is_integer", "is_real",
           "nonnegative_int", "number", "numbers", "one_of", "positive_int", "same_size",
           "seed_indices", "shaped", "short", "size_position", "value_at_size", "velocity_bounds"]
