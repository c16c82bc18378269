"""`walkover check` of a biped gait file: every claim recomputed from the file's samples alone.

The limit cycle comes from integrating z = theta_dot^2 along the samples (dz/dtheta = 2 (Psi1 + Psi2 z)
is linear in z, so the fixed point z(theta_a) = delta^2 z(theta_b) is one division); u' is a spline's
derivative of the file's u.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import cumulative_trapezoid, trapezoid
from scipy.interpolate import CubicSpline

from walkover.theory.biped import load, relabelling, symbolic, wrap
from walkover.theory.biped_vcg import curve_functions, drift, vcg_functions


def cycle_profile(gait, delta: float | None = None) -> dict:
    """The limit cycle along the samples for the impact's delta (the gait's unless given): z = theta_dot^2 from
    (14)-(15) (z' = 2 Psi1 + 2 Psi2 z, linear in z, so the fixed point is one division), the stance foot's
    force and the motor torques on it (None where z is not positive throughout: no cycle)."""
    delta = gait.delta if delta is None else delta
    name = gait.robot
    F, curve = vcg_functions(name), curve_functions(name)
    th, q, u = gait.theta, gait.q, gait.u
    v = CubicSpline(th, u)(th, 1)
    p1, p2 = (np.array(x).ravel() for x in F["psi"](q.T, u.T, v.T))
    # z(theta) = Phi(theta) (z_a + integral of 2 p1 / Phi), Phi = exp(integral of 2 p2)
    Phi = np.exp(cumulative_trapezoid(2 * p2, th, initial=0.0))
    G = Phi * cumulative_trapezoid(2 * p1 / Phi, th, initial=0.0)
    z_b = G[-1] / (1 - delta**2 * Phi[-1])
    z = Phi * delta**2 * z_b + G
    if not (z_b > 0 and np.all(z > 0)):
        return {"z": z, "z_b": z_b, "grf": None, "tau": None}
    dq, ddq = (np.array(x) for x in F["field"](q.T, u.T, v.T))
    grf = np.array(curve["grf"](q.T, dq, ddq, z[None, :])).T
    tau = np.array(curve["torques"](q.T, dq, ddq, z[None, :])[0]).T
    return {"z": z, "z_b": z_b, "grf": grf, "tau": tau}


def peak_torque(gait, profile: dict | None = None) -> float | None:
    """The largest |motor torque| on the gait's limit cycle (N m), from its samples; None without a cycle."""
    tau = (cycle_profile(gait) if profile is None else profile)["tau"]
    return None if tau is None else float(np.abs(tau).max())


def check_biped(gait) -> list[dict]:
    """The checks as rows {name, value, limit, passed}."""
    name, n = gait.robot, len(gait.q[0])
    robot, sym, F = load(name), symbolic(name), vcg_functions(name)
    R, _ = relabelling(name)
    th, q, u = gait.theta, gait.q, gait.u
    out = []

    def check(what, value, limit, ok):
        out.append({"name": what, "value": float(value), "limit": limit, "passed": bool(ok)})

    offset = np.asarray(gait.solver.get("offset", relabelling(name)[1]), float)
    err = float(np.abs(wrap(R @ q[-1] + offset - q[0])).max())
    check("q+ is q- with the legs swapped (rad)", err, "<= 1e-6", err <= 1e-6)
    foot = np.array(sym["swing_foot"](q[-1])).ravel()
    err = float(np.abs(foot - [gait.spec.step_length, 0.0]).max())
    check("the swing foot lands at the step length (m)", err, "<= 1e-6", err <= 1e-6)
    f = np.array(drift(n)).ravel()
    field = np.array([f + np.linalg.solve(np.array(sym["D"](x)), robot.B() @ uu) for x, uu in zip(q, u)])
    qd_plus = np.array(F["impact"](q[-1], field[-1])[0]).ravel()
    a = field[0]
    cos = float(qd_plus @ a / (np.linalg.norm(qd_plus) * np.linalg.norm(a)))
    angle = math.sqrt(max(0.0, 1 - cos**2))
    check("hybrid invariance: sin(angle(P Delta sigma'_b, sigma'_a))", angle, "<= 1e-3", angle <= 1e-3 and cos > 0)
    delta = float(np.linalg.norm(qd_plus) / np.linalg.norm(a))
    check("claimed delta matches the samples: rel. error", abs(delta / gait.delta - 1), "<= 2e-3",
          abs(delta / gait.delta - 1) <= 2e-3)
    M_b = float(F["mv"](q[-1], q[0])[0])
    eig = delta**2 / M_b
    check("claimed eigenvalue matches the samples: rel. error", abs(eig / gait.eigenvalue - 1), "<= 2e-3",
          abs(eig / gait.eigenvalue - 1) <= 2e-3)
    check("(19a) 0 < delta^2 / M(theta_b) < 1", eig, "in (0, 1)", 0 < eig < 1)
    cyc = cycle_profile(gait, delta)
    z, z_b = cyc["z"], cyc["z_b"]
    ok = z_b > 0 and np.all(z > 0)
    check("(19b) theta_dot^2 stays positive along the step", float(z.min()) if ok else -1.0, "> 0", ok)
    if ok:
        wb, period = math.sqrt(z_b), float(trapezoid(1 / np.sqrt(z), th))
        check("claimed theta_dot_b matches the samples: rel. error", abs(wb / gait.theta_dot_b - 1), "<= 2e-3",
              abs(wb / gait.theta_dot_b - 1) <= 2e-3)
        check("claimed period matches the samples: rel. error", abs(period / gait.period - 1), "<= 2e-3",
              abs(period / gait.period - 1) <= 2e-3)
        speed = gait.spec.step_length / period
        check("walking speed matches the asked one: rel. error", abs(speed / gait.spec.speed - 1), "<= 2e-3",
              abs(speed / gait.spec.speed - 1) <= 2e-3)
        # the foot meets the ground moving down, or touchdown is no impact (the clearance allows a scuff)
        vz = float(curve_functions(name)["foot_vz"](q[-1], field[-1], z_b))
        check("the swing foot comes down at touchdown (m/s)", vz, f"<= -{gait.spec.landing_speed:g} (2 % slack)",
              vz <= -0.98 * gait.spec.landing_speed)
        if gait.spec.max_torque is not None:
            # the samples' spline has a smooth u', the transcription a stepped one: a few percent apart at peaks
            peak = peak_torque(gait, cyc)
            check("peak motor torque on the cycle (N m)", peak, f"<= {gait.spec.max_torque:g} (5 % slack)",
                  peak <= 1.05 * gait.spec.max_torque)
    return out


__all__ = ["check_biped", "cycle_profile", "peak_torque"]
