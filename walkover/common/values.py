"""Values that cross a boundary: JSON without NaN, `name=value` lists, and argument checks.

The argument checks raise ValueError or TypeError naming the argument; the library calls them at its
public boundary and the command line turns them into exit code 2, so no check is typed twice.
"""
from __future__ import annotations

import math
import numbers

import numpy as np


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
            raise ValueError(f"'{item}' is not of the form name=value (e.g. {sorted(known)[0]}=1.0)")
        k, v = (s.strip() for s in item.split("=", 1))
        if k not in known:
            raise ValueError(f"unknown {what} '{k}'; known: {', '.join(sorted(known))}")
        try:
            out[k] = float(v)
        except ValueError:
            raise ValueError(f"value of {k} ('{v}') is not a number") from None
        if not math.isfinite(out[k]):
            raise ValueError(f"value of {k} ('{v}') is not a finite number")
    return out


def real(name: str, value, *, low: float | None = None, high: float | None = None, strict: bool = True,
         allow_none: bool = False) -> float | None:
    """A finite real number, optionally bounded (strictly unless strict=False); the error names the argument."""
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number, got {type(value).__name__} {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name}={value!r} must be a finite number")
    if low is not None and (v <= low if strict else v < low):
        raise ValueError(f"{name}={v:g} must be {'>' if strict else '>='} {low:g}")
    if high is not None and (v >= high if strict else v > high):
        raise ValueError(f"{name}={v:g} must be {'<' if strict else '<='} {high:g}")
    return v


def integer(name: str, value, *, low: int | None = None, high: int | None = None) -> int:
    """A whole number within [low, high]; 2.5 or '3' is refused rather than rounded."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be a whole number, got {type(value).__name__} {value!r}")
    v = int(value)
    if low is not None and v < low:
        raise ValueError(f"{name}={v} must be >= {low}")
    if high is not None and v > high:
        raise ValueError(f"{name}={v} must be <= {high}")
    return v


def choice(name: str, value, options) -> str:
    """One of a fixed set of strings."""
    if value not in options:
        raise ValueError(f"{name}={value!r} must be one of {', '.join(map(str, options))}")
    return value
