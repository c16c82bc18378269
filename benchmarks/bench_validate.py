"""Real-time factor of `walkover validate` (controller in the loop, exact impacts, GRF every step).

Run: .venv/bin/python benchmarks/bench_validate.py [--repeats 5] [--steps 10]
Medians of repeated runs of the beta = 45 deg J2 gait on the pin (MuJoCo's weld, and the exact
hinge of `--contact hinge`), and of the pin-free gait on MuJoCo's frictional contact (mu = 0.6), as
two tables. "C" runs the physics steps in C
(native.walkover_steps) around the native controller; "callback" only the controller; "Python"
neither. The last rows are MuJoCo alone on the walker, no controller, no checks: mj_step (RK4) called from
Python, and mujoco.rollout (MuJoCo's own C loop of mj_step), each with MuJoCo's profiling timers on (its
default) and off (as every walkover run has them, physics.native.timers_off).
"""
from __future__ import annotations

import argparse
import contextlib
import statistics

from walkover.physics.runner import run
from walkover.synthesis.synthesize import synthesize, synthesize_pin_free
from walkover.theory.params import Params


def _floor(gait, repeats: int, n: int = 20_000, contact: str = "pin") -> float:
    """Real-time factor of bare mj_step (RK4 at 0.5 ms) on the pinned walker: what MuJoCo alone costs."""
    import time

    import mujoco

    from walkover.physics.scene import Walker

    w = Walker.create(gait.params, contact=contact)
    _, dq, _ = gait.curve.derivatives([0.0])
    out = []
    for _ in range(repeats):
        w.place(gait.q[0], dq[0] * gait.delta * gait.theta_dot_b)
        t0 = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(w.model, w.data)
        out.append(n * w.model.opt.timestep / (time.perf_counter() - t0))
    return statistics.median(out)


def _rollout(gait, repeats: int, n: int = 5000, contact: str = "pin") -> float:
    """Real-time factor of mujoco.rollout's C loop of mj_step (RK4 at 0.5 ms) from the same start, no controller."""
    import time

    import mujoco
    import numpy as np
    from mujoco import rollout

    from walkover.physics.scene import Walker

    w = Walker.create(gait.params, contact=contact)
    _, dq, _ = gait.curve.derivatives([0.0])
    w.place(gait.q[0], dq[0] * gait.delta * gait.theta_dot_b)
    kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.zeros(mujoco.mj_stateSize(w.model, kind))
    mujoco.mj_getState(w.model, w.data, state, kind)
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        rollout.rollout(w.model, w.data, state[None, :], nstep=n)
        out.append(n * w.model.opt.timestep / (time.perf_counter() - t0))
    return statistics.median(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=10)
    a = ap.parse_args()
    gait = synthesize(Params(), 45, "J2")
    run(gait, steps=1)  # compile the controller once
    print("| pin | integrator | timestep (s) | loop | median real-time factor | median physics steps/s | "
          "fixed-point rel. error | runs |")
    print("|---|---|---|---|---|---|---|---|")
    cases = (("pin", "rk4", 5e-4, True, 4), ("pin", "rk4", 5e-4, True, 10**6), ("pin", "rk4", 5e-4, "callback", 4),
             ("pin", "rk4", 5e-4, False, 4), ("pin", "euler", 5e-4, True, 4), ("pin", "rk4", 1e-3, True, 4),
             ("hinge", "rk4", 5e-4, True, 4), ("hinge", "rk4", 5e-4, True, 10**6), ("hinge", "rk4", 1e-3, True, 4))
    names = {True: "C", "callback": "callback", False: "Python"}
    for contact, integ, h, native, every in cases:
        rtf, sps, err = [], [], []
        for _ in range(a.repeats):
            r = run(gait, steps=a.steps, integrator=integ, timestep=h, native=native, sample_every=every,
                    contact=contact)
            rtf.append(r.real_time_factor)
            sps.append(r.physics_steps / r.wall_seconds)
            err.append(abs(r.impacts[-1].theta_dot_minus / gait.theta_dot_b - 1))
        kind = names[native] + (", samples every 4 steps" if every == 4 else ", impacts only (basin, robustness)")
        pin = "weld" if contact == "pin" else contact
        print(f"| {pin} | {integ} | {h:g} | {kind} | {statistics.median(rtf):.1f}x | {statistics.median(sps):,.0f} | "
              f"{statistics.median(err):.1e} | {a.repeats} |")
    from walkover.physics.native import timers_off

    floors: dict = {}
    for _ in range(a.repeats):  # interleaved, so that the machine's drift falls on both alike
        for contact in ("pin", "hinge"):
            for timers, context in (("MuJoCo's timers on", contextlib.nullcontext), ("timers off, as runs", timers_off)):
                with context():
                    floors.setdefault((contact, timers, "`mj_step` alone, from Python"), []).append(
                        _floor(gait, 1, 40_000, contact))
                    floors.setdefault((contact, timers, "`mujoco.rollout` alone (C)"), []).append(
                        _rollout(gait, 1, 40_000, contact))
    for (contact, timers, what), rtf in floors.items():
        print(f"| {'weld' if contact == 'pin' else contact} | rk4 | 0.0005 | {what}, {timers} | "
              f"{statistics.median(rtf):.1f}x | | | {a.repeats} |")
    free = synthesize_pin_free(Params(), friction=0.6)
    print("\n| frictional contact, pin-free gait | timestep (s) | loop | median real-time factor | "
          "fixed-point rel. error (last impact) | runs |")
    print("|---|---|---|---|---|---|")
    for h, native in ((1e-4, True), (1e-4, "callback"), (1e-4, False), (2.5e-4, True), (2.5e-4, "callback")):
        rtf, err = [], []
        for _ in range(a.repeats):
            r = run(free, steps=max(2, a.steps // 3), contact="friction", mu=0.6, timestep=h, native=native)
            rtf.append(r.real_time_factor)
            err.append(abs(r.impacts[-1].theta_dot_minus / free.theta_dot_b - 1))
        print(f"| euler | {h:g} | {names[native]} | {statistics.median(rtf):.1f}x | "
              f"{statistics.median(err):.1e} | {a.repeats} |")


if __name__ == "__main__":
    main()
