"""A disturbance test: push the walking robot backwards at the hip with growing force at several
phases of a step, and tabulate which pushes it recovers from.

    python examples/push_sweep.py [GAIT.json] [--quick]
"""
import sys

import walkover

args = [a for a in sys.argv[1:] if a != "--quick"]
quick = "--quick" in sys.argv
gait = walkover.load_gait(args[0]) if args else walkover.synthesize(walkover.Params(), 45.0, "J1")
weight = 2 * gait.params.m * gait.params.g
fractions = (0.05, 0.15) if quick else (0.05, 0.1, 0.15, 0.2, 0.3)
phases = (0.3,) if quick else (0.1, 0.3, 0.55, 0.8)
print(f"{gait.name}: push at the hip for 0.45 s during step 3, force as a fraction of the weight {weight:.2f} N")
print(f"{'force':>8s} {'phase':>6s}  outcome")
for frac in fractions:
    for phase in phases:
        push = walkover.Push((-frac * weight, 0.0), start=(2 + phase) * gait.period, duration=0.45)
        result = walkover.run(gait, steps=8, pushes=[push])
        w = [i.theta_dot_minus for i in result.impacts[-2:]]
        back = (not result.fell and len(w) == 2 and abs(w[-1] / gait.theta_dot_b - 1) < 0.01)
        outcome = f"fell: {result.fall_reason}" if result.fell else ("recovered" if back else "still converging")
        print(f"{frac:7.2f}W {phase:6.2f}  {outcome}")
