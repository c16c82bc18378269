"""Physical parameters of the walking acrobot (paper Table I) and their validation.

A `Params` value is the single description of a robot that travels from the command line to the
model, the gait file and the MuJoCo scene.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace

from walkover.common.values import BadValue, parse_assignments


class ParamsError(BadValue):
    """Invalid robot parameters (the message says which and why)."""


@dataclass(frozen=True)
class Params:
    """Two identical straight legs: mass m, length l, COM at lc from the leg's own foot, inertia Iz."""

    m: float = 0.3
    l: float = 1.0  # noqa: E741 - the paper's name
    lc: float = 0.5
    Iz: float = 0.025
    g: float = 9.81
    slope_deg: float = 0.0  # ground slope, positive = uphill in the walking direction

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ParamsError(f"parameter {f.name}={v!r} must be a finite number")
            object.__setattr__(self, f.name, float(v))
        if self.m <= 0:
            raise ParamsError(f"m={self.m} must be > 0 (kg)")
        if self.l <= 0:
            raise ParamsError(f"l={self.l} must be > 0 (m)")
        if not 0 < self.lc < self.l:
            raise ParamsError(f"lc={self.lc} must lie strictly between 0 and l={self.l}")
        if self.Iz <= 0:
            raise ParamsError(f"Iz={self.Iz} must be > 0 (kg m^2)")
        if self.g <= 0:
            raise ParamsError(f"g={self.g} must be > 0 (m/s^2)")
        if abs(self.slope_deg) >= 30:
            raise ParamsError(f"slope_deg={self.slope_deg} must satisfy |slope| < 30 degrees")

    @property
    def slope(self) -> float:
        """Ground slope in radians (positive uphill)."""
        return math.radians(self.slope_deg)

    def vector(self) -> list[float]:
        """The order the symbolic model takes its parameters in."""
        return [self.m, self.l, self.lc, self.Iz, self.g, self.slope]

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> Params:
        known = {f.name for f in fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise ParamsError(f"unknown parameter(s) {sorted(unknown)}; known: {sorted(known)}")
        return cls(**d)

    def with_overrides(self, text: str | None) -> Params:
        """Apply 'm=0.3,lc=0.4' style overrides (the --params / --robot-params syntax)."""
        try:
            changes = parse_assignments(text, {f.name for f in fields(self)})
        except ValueError as e:
            raise ParamsError(str(e)) from None
        return replace(self, **changes) if changes else self


TABLE_I = Params()
