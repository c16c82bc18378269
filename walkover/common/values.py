"""Values that cross a boundary: JSON without NaN, `name=value` lists, and argument checks.

The argument checks raise BadValue (a ValueError) or BadType (a TypeError) naming the argument; the library calls them at its
public boundary and the command line turns them into exit code 2, so no check is typed twice.
"""
from __future__ import annotations

import math
import numbers

import numpy as np


class InvalidArgument(Exception):
    """Bad input to a public function or a command: the message says what is wrong; the CLI exits 2."""


class BadValue(InvalidArgument, ValueError):
    """An argument of the right type with a value outside its domain."""


class BadType(InvalidArgument, TypeError):
    """An argument of the wrong type."""


def instance(name: str, value, cls, allow_none: bool = False):
    """`value` if it is a `cls` (or None when allowed); BadType naming the argument otherwise."""
    if (value is None and allow_none) or isinstance(value, cls):
        return value
    what = " or ".join(c.__name__ for c in (cls if isinstance(cls, tuple) else (cls,)))
    raise BadType(f"{name} must be a {what}{' or None' if allow_none else ''}, got {type(value).__name__}")


def json_safe(x):
    """JSON has no NaN or infinity (and no numpy scalars): write them as null / plain numbers."""
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [json_safe(v) for v in x]
    return x


def parse_assignments(text: str | None, known, what: str = "parameter") -> dict[str, float]:
    """'m=0.3,lc=0.4' -> {'m': 0.3, 'lc': 0.4}, names checked against `known`, values finite numbers."""
    out: dict[str, float] = {}
    for item in (text or "").split(","):
        item = item.strip()
        if not item:
            continue
        if "=" not in item:
            raise BadValue(f"'{item}' is not of the form name=value (e.g. {sorted(known)[0]}=1.0)")
        k, v = (s.strip() for s in item.split("=", 1))
        if k not in known:
            raise BadValue(f"unknown {what} '{k}'; known: {', '.join(sorted(known))}")
        try:
            out[k] = float(v)
        except ValueError:
            raise BadValue(f"value of {k} ('{v}') is not a number") from None
        if not math.isfinite(out[k]):
            raise BadValue(f"value of {k} ('{v}') is not a finite number")
    return out


def real(name: str, value, *, low: float | None = None, high: float | None = None, strict: bool = True,
         allow_none: bool = False) -> float | None:
    """A finite real number, optionally bounded (strictly unless strict=False); the error names the argument."""
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise BadType(f"{name} must be a number, got {type(value).__name__} {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise BadValue(f"{name}={value!r} must be a finite number")
    if low is not None and (v <= low if strict else v < low):
        raise BadValue(f"{name}={v:g} must be {'>' if strict else '>='} {low:g}")
    if high is not None and (v >= high if strict else v > high):
        raise BadValue(f"{name}={v:g} must be {'<' if strict else '<='} {high:g}")
    return v


def integer(name: str, value, *, low: int | None = None, high: int | None = None) -> int:
    """A whole number within [low, high]; 2.5 or '3' is refused rather than rounded."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise BadType(f"{name} must be a whole number, got {type(value).__name__} {value!r}")
    v = int(value)
    if low is not None and v < low:
        raise BadValue(f"{name}={v} must be >= {low}")
    if high is not None and v > high:
        raise BadValue(f"{name}={v} must be <= {high}")
    return v


def choice(name: str, value, options) -> str:
    """One of a fixed set of strings."""
    if value not in options:
        raise BadValue(f"{name}={value!r} must be one of {', '.join(map(str, options))}")
    return value
