"""How clean a pinned measurement is: the converged cycle's step-to-step wander against gains and timestep.

Run: .venv/bin/python benchmarks/clean_measurement.py [--steps 24] [--beta 45] [--gaits | --gaits-only]
     [--timesteps 5e-4,2.5e-4] [--contacts pin,hinge]
The beta = 45 deg J1 gait (the paper's problem) walks from a +15 % start; over the second half of
the steps each row gives the largest step-to-step change of theta_dot at impact (relative), the
measured eigenvalue's error, the impact map's error against (9) on the same extended state and
against the paper's still-foot map, and the spread of the step's minimum normal force.
"""
from __future__ import annotations

import argparse

import numpy as np

from walkover.physics.runner import run
from walkover.synthesis.synthesize import synthesize
from walkover.theory.params import Params
from walkover.validation.evaluate import evaluate, start_speed

CASES = [(1e3, 63.25, 5e-4), (1e4, 200.0, 5e-4), (1e4, 200.0, 2.5e-4), (1e5, 632.5, 5e-4), (1e5, 632.5, 2.5e-4),
         (1e5, 632.5, 1.25e-4)]


def _gaits():
    """The README's gaits at the default gains: J1, J2, 2 deg uphill, the pin-free one (walked on the pin) and a
    robot with lc != l/2."""
    from walkover.synthesis.synthesize import synthesize_pin_free

    return [("J1", synthesize(Params(), 45.0, "J1")), ("J2", synthesize(Params(), 45.0, "J2")),
            ("J1, 2 deg uphill", synthesize(Params(slope_deg=2.0), 45.0, "J1")),
            ("pin-free (on the pin)", synthesize_pin_free(Params(), friction=0.6)),
            ("J1, lc = 0.4", synthesize(Params(lc=0.4), 45.0, "J1"))]


def by_gait(steps: int, timesteps: list[float], contacts: list[str]) -> None:
    print("\n| gait | stance foot | timestep (s) | step-to-step change of theta_dot at impact (rel.) | "
          "fixed-point rel. error | eigenvalue error | impact vs (9) (rad/s) |")
    print("|---|---|---|---|---|---|---|")
    for name, g in _gaits():
        for contact, dt in ((c, dt) for c in contacts for dt in timesteps):
            r = run(g, steps=steps, initial_theta_dot=start_speed(g, 0.15), timestep=dt, contact=contact)
            ev = evaluate(g, r)
            w = np.array([i.theta_dot_minus for i in r.impacts[len(r.impacts) // 2:]])
            fp = abs(ev["measured"]["theta_dot_b"] / g.theta_dot_b - 1)
            foot = "weld" if contact == "pin" else contact
            print(f"| {name} | {foot} | {dt:g} | {np.abs(np.diff(w)).max() / w.mean():.2e} | {fp:.1e} | "
                  f"{abs(ev['measured']['eigenvalue'] - g.eigenvalue):.4f} | {ev['impact_map_error']:.1e} |",
                  flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=24)
    ap.add_argument("--beta", type=float, default=45.0)
    ap.add_argument("--gaits", action="store_true", help="also the README's gaits at the default gains")
    ap.add_argument("--timesteps", default="5e-4,2.5e-4", help="the physics timesteps (s) of --gaits, comma-separated")
    ap.add_argument("--gaits-only", action="store_true", help="--gaits without the gains table")
    ap.add_argument("--contacts", default="pin", help="--gaits: the stance feet, comma-separated (pin: MuJoCo's weld; "
                                                      "hinge: the exact hinge)")
    a = ap.parse_args()
    timesteps = [float(x) for x in a.timesteps.split(",")]
    contacts = a.contacts.split(",")
    if a.gaits_only:
        return by_gait(a.steps, timesteps, contacts)
    g = synthesize(Params(), a.beta, "J1")
    print(f"| kp | kd | timestep (s) | step-to-step change of theta_dot at impact (rel.) | eigenvalue error "
          f"(predicted {g.eigenvalue:.5f}) | impact vs (9), same extended state (rad/s) | impact vs still-foot map "
          "(rad/s) | spread of the steps' min Fn (N) |")
    print("|---|---|---|---|---|---|---|---|")
    for kp, kd, dt in CASES:
        r = run(g, steps=a.steps, initial_theta_dot=start_speed(g, 0.15), kp=kp, kd=kd, timestep=dt)
        ev = evaluate(g, r)
        tail = r.impacts[len(r.impacts) // 2:]
        w = np.array([i.theta_dot_minus for i in tail])
        fn = np.array([i.grf_min_normal for i in tail])
        print(f"| {kp:g} | {kd:g} | {dt:g} | {np.abs(np.diff(w)).max() / w.mean():.2e} | "
              f"{abs(ev['measured']['eigenvalue'] - g.eigenvalue):.4f} | {ev['impact_map_error']:.1e} | "
              f"{ev['impact_map_error_still_foot']:.1e} | {fn.max() - fn.min():.1e} |", flush=True)
    if a.gaits:
        by_gait(a.steps, timesteps, contacts)


if __name__ == "__main__":
    main()
