"""RABBIT: the VCG problem against the Bezier design on one request, and the VCG problem started from the Bezier optimum.

Run: .venv/bin/python benchmarks/vcg_from_bezier.py [--robot rabbit]
Solves the robot's default gait both ways (synthesis.biped, the Bezier design of degree 5 in the virtual
stance leg), then the VCG problem again from the Bezier gait (its curve, u, theta_dot^2 and clock as the start),
and prints each solve's cost as its transcription computes it, beside one independent re-evaluation on the
gait file's samples: the torque integral w_cost int |tau|^2 / theta_dot / L dtheta with u' from a cubic spline
of the samples (a smooth curve's cost, whatever the transcription), and the peak torque.
"""
from __future__ import annotations

import argparse

import numpy as np
from scipy.integrate import trapezoid
from scipy.interpolate import CubicSpline

from walkover.gait.biped_checks import cycle_profile
from walkover.synthesis import biped as B
from walkover.theory.biped_vcg import curve_functions, vcg_functions


def _slopes(g):
    """sigma' along the samples (from u and the VCG) and the actuated joints' slopes w, as cubic splines."""
    F = vcg_functions(g.robot)
    dq = np.array(F["field"](g.q.T, g.u.T, np.zeros_like(g.u).T)[0]).T
    return dq, CubicSpline(g.theta, dq[:, 1:])


def smooth_costs(g, spec) -> tuple[float, float]:
    """(torque cost, peak |tau|) of a gait's samples, u' from their cubic spline."""
    F, C = vcg_functions(g.robot), curve_functions(g.robot)
    th, z = g.theta, cycle_profile(g)["z"]
    v = CubicSpline(th, g.u)(th, 1)
    dq, ddq = (np.array(x) for x in F["field"](g.q.T, g.u.T, v.T))
    tau = np.array(C["torques"](g.q.T, dq, ddq, z[None, :])[0])
    torque = spec.w_cost * trapezoid((tau**2).sum(0) / np.sqrt(z) / spec.step_length, th)
    return float(torque), float(np.abs(tau).max())


def vcg_from(g, spec, nodes: int = B.NODES):
    """The VCG problem solved from gait g's curve: the Solution."""
    th, tau = g.theta, g.theta / g.theta[-1]
    z = cycle_profile(g)["z"]
    clock = np.r_[0.0, np.cumsum(np.diff(th) / np.sqrt(0.5 * (z[1:] + z[:-1])))]
    dq, w = _slopes(g)
    rows = np.column_stack([g.q, dq[:, 1:], z, clock])
    v = w(th, 1)

    def x_guess(t):
        return np.column_stack([np.interp(np.atleast_1d(t), tau, c) for c in rows.T])

    def v_guess(t):
        return np.column_stack([np.interp(np.atleast_1d(t), tau, c) for c in v.T])

    variables = {"theta_b": th[-1], "q_minus": g.q[-1], "w_a": dq[0, 1:], "delta": g.delta, "z_a": z[0]}
    pars = {**{k: getattr(spec, k) for k in B.PARAMETERS}, "offset": np.array(g.solver["offset"])}
    return B.biped_nlp(g.robot, nodes, "vcg", B.BEZIER_DEGREE).solve(pars, variables, x_guess, v_guess)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="rabbit", choices=("rabbit", "threelink", "acrobot"))
    a = ap.parse_args()
    spec = B.default_spec(a.robot)
    bez = B.synthesize_biped(a.robot, spec, method="bezier")
    vcg = B.synthesize_biped(a.robot, spec)
    warm = vcg_from(bez, spec)
    print(f"{'solve':34s} {'cost (its transcription)':>24s} {'torque cost (samples)':>22s} "
          f"{'peak |tau| (N m)':>16s} {'iterations':>10s}")
    for name, g in (("Bezier design, degree 5", bez), ("VCG, default start", vcg)):
        t, pk = smooth_costs(g, spec)
        print(f"{name:34s} {g.solver['cost']:24.4f} {t:22.4f} {pk:16.1f} {g.solver['iterations']:10d}")
    print(f"{'VCG, started from the Bezier gait':34s} {warm.cost:24.4f} {'':>22s} {'':>16s} "
          f"{warm.iterations:10d}  ({warm.status})")


if __name__ == "__main__":
    main()
