"""Specifications G.A-G.C of a gait, recomputed from its file's samples alone.

Used by `walkover check`, by the gait file loader (a file must satisfy what it claims) and by
synthesis after smoothing. Derivatives come from a spline through the q samples, not from the
gait's own (t, s) representation, so this is an independent reading of the file.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from walkover.gait.specs import BUDGET_NAMES, Budgets, budget_violations
from walkover.theory.cycle import demands
from walkover.theory.model import velocity_relabel
from walkover.theory.reduced import limit_cycle, virtual_mass, virtual_potential
from walkover.theory.vcg import F_ACR, clearance_floor, endpoints, safe_set


@dataclass
class Item:
    spec: str  # G.A, G.B, G.C or claim
    name: str
    value: float
    limit: str
    passed: bool

    def to_dict(self) -> dict:
        return {"spec": self.spec, "name": self.name, "value": self.value, "limit": self.limit, "passed": self.passed}


@dataclass
class Report:
    items: list[Item] = field(default_factory=list)
    recomputed: dict = field(default_factory=dict)

    def add(self, spec, name, value, limit, passed):
        self.items.append(Item(spec, name, float(value), limit, bool(passed)))

    @property
    def passed(self) -> bool:
        return all(i.passed for i in self.items)

    @property
    def claims_hold(self) -> bool:
        return all(i.passed for i in self.items if i.spec == "claim")

    def claims_summary(self) -> str:
        bad = [i for i in self.items if i.spec == "claim" and not i.passed]
        return "; ".join(f"{i.name}: {i.value:.3g} (needs {i.limit})" for i in bad)

    def failures(self) -> list[Item]:
        return [i for i in self.items if not i.passed]

    def text(self) -> str:
        lines = []
        for i in self.items:
            mark = "ok  " if i.passed else "FAIL"
            lines.append(f"  [{mark}] {i.spec:5s} {i.name:42s} {i.value: .4g}  ({i.limit})")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return {"passed": self.passed, "items": [i.to_dict() for i in self.items], "recomputed": self.recomputed}


def sample_tangents(gait) -> tuple[np.ndarray, np.ndarray]:
    """sigma' at the samples from a quintic interpolating spline through q (independent of S)."""
    from scipy.interpolate import make_interp_spline

    sp = make_interp_spline(gait.theta, gait.q, k=5, axis=0)
    return sp(gait.theta, 1), sp(gait.theta, 2)


def check_gait(gait, claim_rtol: float = 2e-3) -> Report:
    """Recompute G.A (endpoints, safe set, clearance), G.B (hybrid invariance, delta > 0), G.C ((19))."""
    r = Report()
    model, p = gait.model, gait.params
    th, q, u = gait.theta, gait.q, gait.u
    qp, qm = endpoints(gait.beta)
    dq, _ = sample_tangents(gait)
    inner = slice(1, -1)
    r.add("G.A", "sigma(theta_a) = q+ (30), error", np.abs(q[0] - qp).max(), "<= 1e-6", np.abs(q[0] - qp).max() <= 1e-6)
    r.add("G.A", "sigma(theta_b) = q- (31), error", np.abs(q[-1] - qm).max(), "<= 1e-6", np.abs(q[-1] - qm).max() <= 1e-6)
    I = safe_set(q)
    w = I[inner].max()
    r.add("G.A", "inside safe set W (36): max I_j", w, "<= 1e-9", w <= 1e-9)
    heights = model.swing_foot_heights(q[inner])
    r.add("G.A", "swing foot above ground: min height (m)", heights.min(), "> 0", heights.min() > 0)
    f = gait.f_sign * F_ACR
    vcg_res = float(np.max(np.linalg.norm(dq - f - model.g_rows(q) * u[:, None], axis=1) / np.linalg.norm(dq, axis=1)))
    r.add("G.A", "VCG residual |sigma' - f - g u| / |sigma'| (29)", vcg_res, "<= 1e-3", vcg_res <= 1e-3)
    PO = velocity_relabel(gait.relabel) @ model.Omega(qm)
    post = PO @ dq[-1]
    cross = (dq[0][0] * post[1] - dq[0][1] * post[0]) / (np.linalg.norm(dq[0]) * np.linalg.norm(post))
    r.add("G.B", "hybrid invariance: sin(angle(sigma'_a, P Omega sigma'_b))", abs(cross), "<= 1e-3", abs(cross) <= 1e-3)
    delta = float(dq[0] @ post / (dq[0] @ dq[0]))  # (17) with the chosen relabelling
    r.add("G.B", "delta > 0 (no Zeno) (17)", delta, "> 0", delta > 0)
    M = virtual_mass(p, q[:, 1], q[0, 1])
    V = virtual_potential(p, th, q, gait.f_sign)
    lc = limit_cycle(th, M, V, delta)
    r.add("G.C", "(19a) 0 < delta^2/M(theta_b) < 1", lc.eigenvalue, "in (0, 1)", lc.margin_19a > 0)
    r.add("G.C", "(19b) margin -(V_b d^2/(M_b - d^2) + V_max)", lc.margin_19b, "> 0", lc.margin_19b > 0)
    r.recomputed = {"delta": delta, "min_clearance": float(heights.min()), **lc.to_dict()}
    # the budgets the file was synthesized under, recomputed on its limit cycle
    if any(v is not None for v in gait.limits.values()) and lc.exists_and_stable:
        got = demands(gait)
        r.recomputed["budgets"] = got
        lim = Budgets(**{k: gait.limits.get(k) for k in BUDGET_NAMES})
        over = budget_violations(got, lim)
        r.add("G.D", "budgets honoured on the limit cycle (" + ", ".join(f"{k}={v:g}" for k, v in gait.limits.items()
              if v is not None) + ")", len(over), "= 0 exceeded", not over)
    if gait.budgets and lc.exists_and_stable:
        if "budgets" not in r.recomputed:  # not already recomputed for the limits above
            r.recomputed["budgets"] = demands(gait)
        _budget_claims(r, gait, r.recomputed["budgets"], claim_rtol)
    _design_claims(r, gait, dq[-1], lc.eigenvalue)
    for key, got in (("delta", delta), ("eigenvalue", lc.eigenvalue), ("theta_b", th[-1]),
                     ("theta_dot_b", lc.theta_dot_b), ("period", lc.period)):
        claimed = getattr(gait, key)
        if not (math.isfinite(claimed) and math.isfinite(got)):
            ok = math.isnan(claimed) and math.isnan(got)
            err = 0.0 if ok else math.inf
        else:
            err = abs(claimed - got) / max(abs(got), 1e-12)
            ok = err <= claim_rtol
        r.add("claim", f"claimed {key} matches samples: rel. error", err, f"<= {claim_rtol}", ok)
    return r


def _claimed_number(claimed, got) -> tuple[float, bool]:
    """Relative error of a claimed number; null in a file stands for an infinite or undefined value."""
    if claimed is None or isinstance(claimed, bool) or not isinstance(claimed, (int, float)):
        return (0.0, True) if claimed is None and not math.isfinite(got) else (math.inf, False)
    if not (math.isfinite(claimed) and math.isfinite(got)):
        return (0.0, True) if claimed == got else (math.inf, False)
    return abs(claimed - got) / max(abs(got), 1e-9), True


def _budget_claims(r: Report, gait, got: dict, rtol: float) -> None:
    """Every demand the file states (torque, forces, friction, impulse, lift, clearance), against the samples."""
    for key, claimed in gait.budgets.items():
        if key not in got:
            r.add("claim", f"claimed {key}: not a quantity walkover computes", 1.0, "known field", False)
        elif isinstance(got[key], bool):
            r.add("claim", f"claimed {key} = {claimed} matches samples", 0.0 if claimed is got[key] else 1.0,
                  f"= {got[key]}", claimed is got[key])
        elif isinstance(got[key], list):
            pairs = claimed if isinstance(claimed, list) and len(claimed) == len(got[key]) else [None] * len(got[key])
            errs = [_claimed_number(c, g) for c, g in zip(pairs, got[key])]
            err = max(e for e, _ in errs)
            r.add("claim", f"claimed {key} matches samples: rel. error", err, f"<= {rtol}", err <= rtol)
        else:
            err, _ = _claimed_number(claimed, got[key])
            r.add("claim", f"claimed {key} matches samples: rel. error", err, f"<= {rtol}", err <= rtol)


TANGENT_TOL_DEG = 0.1  # the quintic through the samples and the gait's own spline differ by ~0.01 deg


def _design_claims(r: Report, gait, tangent, eigenvalue: float) -> None:
    """The tangent angle at theta_b and the margins of (35), the clearance and the hip floor, as the file states
    them."""
    got = math.degrees(math.atan2(tangent[1], tangent[0])) % 360.0
    err = abs((gait.tangent_deg - got + 180.0) % 360.0 - 180.0) if math.isfinite(gait.tangent_deg) else math.inf
    r.add("claim", f"claimed tangent_deg matches sigma'(theta_b) ({got:.3f} deg): error (deg)", err,
          f"<= {TANGENT_TOL_DEG}", err <= TANGENT_TOL_DEG)
    m = gait.margins
    if isinstance(m.get("epsilon1"), (int, float)) and isinstance(m.get("epsilon2"), (int, float)) \
            and math.isfinite(eigenvalue):
        lo, hi = m["epsilon1"], 1.0 - m["epsilon2"]
        short = max(lo - eigenvalue, eigenvalue - hi, 0.0)
        r.add("claim", f"eigenvalue inside the claimed margins ({lo:g}, {hi:g}) of (35): shortfall", short,
              "<= 1e-3", short <= 1e-3)
    if isinstance(m.get("clearance"), (int, float)):
        th = np.linspace(0.0, gait.theta_b, 2001)
        heights = gait.model.swing_foot_heights(gait.curve.sigma(th))
        short = float(np.max(clearance_floor(m["clearance"], th / gait.theta_b) - heights))
        r.add("claim", "swing foot above the claimed clearance c sin^2(pi theta/theta_b): shortfall (m)", short,
              "<= 1e-4", short <= 1e-4)
    if isinstance(m.get("hip_floor"), (int, float)) and m["hip_floor"] > 0:
        heights = gait.model.hip_heights(gait.curve.sigma(np.linspace(0.0, gait.theta_b, 2001)))
        short = float(m["hip_floor"] - heights.min())
        r.add("claim", f"hip above the claimed floor {m['hip_floor']:g} m: shortfall (m)", short, "<= 1e-4",
              short <= 1e-4)
