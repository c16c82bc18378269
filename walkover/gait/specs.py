"""What a gait must satisfy beyond G.A-G.C: the design margins of (34)-(35) and the budgets of Section X.

Both are plain values checked when they are made, so the optimizer, the checks and the command line
share one definition of a valid margin or budget.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields

from walkover.common.values import BadValue, real


@dataclass(frozen=True)
class Margins:
    """Design margins of (34)-(35), the swing-foot clearance and the smoothing weight gamma."""

    epsilon: float = 1.0  # (34): kinetic reserve 1/2 M theta_dot^2 over the virtual-potential barrier
    epsilon1: float = 0.01  # (35) lower bound on the eigenvalue
    epsilon2: float = 0.05  # (35) 1 - upper bound on the eigenvalue
    clearance: float = 0.05  # swing-foot height >= clearance * sin^2(pi theta / theta_b) (m)
    # hip height >= this (m): W (4) lets the stance leg lie on the ground (q1 = 0), where a walker has fallen
    hip_floor: float = 0.05
    gamma: float = 1e-4  # weight of the smoothing term, integral of u''^2
    # <t, n> >= this in (24) at both ends, so the swing foot lands and the trailing foot lifts with a margin;
    # capped at half the largest margin Proposition 2's tangent set allows at the aperture
    transversality: float = 0.3

    def __post_init__(self):
        for name, low, strict in (("epsilon", 0.0, True), ("epsilon1", 0.0, False), ("epsilon2", 0.0, False),
                                  ("clearance", 0.0, False), ("hip_floor", 0.0, False), ("gamma", 0.0, False),
                                  ("transversality", 0.0, False)):
            object.__setattr__(self, name, real(name, getattr(self, name), low=low, strict=strict))
        if self.epsilon1 >= 1 - self.epsilon2:
            raise BadValue(f"epsilon1={self.epsilon1:g} and epsilon2={self.epsilon2:g} leave no eigenvalue in "
                             "(epsilon1, 1 - epsilon2) for (35)")

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Budgets:
    """What the robot may be asked for on the limit cycle (Section X): None means no limit."""

    max_torque: float | None = None  # |tau| <= (N m)
    min_normal: float | None = None  # stance-foot normal force >= (N); negative allows a pin pull
    friction: float | None = None  # |Ft| <= mu Fn through the step
    impact_cone: float | None = None  # |Lambda_t| <= mu Lambda_n at the impact

    def __post_init__(self):
        for f in fields(self):
            positive = f.name != "min_normal"
            v = real(f.name, getattr(self, f.name), low=0.0 if positive else None, allow_none=True)
            object.__setattr__(self, f.name, v)

    @property
    def active(self) -> bool:
        return any(v is not None for v in asdict(self).values())

    def to_dict(self) -> dict:
        return asdict(self)


NO_BUDGETS = Budgets()
# `walkover synth` without budget options: an order of magnitude below a plain J1 solve at beta = 45
# (about 220 N m and a 32 N pin pull on a 5.9 N robot); see synthesize_within_budgets
DEFAULT_BUDGETS = Budgets(max_torque=20.0, min_normal=-3.0)
BUDGET_NAMES = ("max_torque", "min_normal", "friction", "impact_cone")


# each budget: the demand it bounds (a `demands()` key), its unit, whether it is a floor, and its label
BUDGET_DEMANDS = {"max_torque": ("tau_peak", "N m", False, "torque budget: peak"),
                  "min_normal": ("grf_min_normal", "N", True, "normal-force budget: min"),
                  "friction": ("grf_max_friction_ratio", "", False, "friction cone: |Ft|/Fn"),
                  "impact_cone": ("impact_friction_ratio", "", False, "impact friction cone:")}


def unmet_budgets(measured: dict, budgets: Budgets) -> dict:
    """Per budget a gait's measured limit-cycle demands miss: what was asked, what was achieved, the unit."""
    out = {}
    for key, asked in budgets.to_dict().items():
        demand, unit, floor, _ = BUDGET_DEMANDS[key]
        if asked is not None and ((measured[demand] < asked) if floor else (measured[demand] > asked)):
            out[key] = {"asked": asked, "achieved": measured[demand], "unit": unit}
    return out


def budget_violations(measured: dict, budgets: Budgets) -> list[str]:
    """Which budgets a gait's measured limit-cycle demands exceed, as text (empty: all honoured)."""
    return [f"{BUDGET_DEMANDS[k][3]} {v['achieved']:.3g} {'<' if BUDGET_DEMANDS[k][2] else '>'} {v['asked']:g}"
            + (f" {v['unit']}" if v["unit"] else "") for k, v in unmet_budgets(measured, budgets).items()]
