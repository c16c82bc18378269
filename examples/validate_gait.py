"""Validate a gait file in MuJoCo, as `walkover validate` does, from Python.

    python examples/validate_gait.py GAIT.json [STEPS]
"""
import sys

import walkover

gait = walkover.load_gait(sys.argv[1])
report = walkover.check(gait)
print(f"{gait.name}: specifications {'hold' if report.passed else 'FAIL'}")
verdict = walkover.validate(gait, steps=int(sys.argv[2]) if len(sys.argv) > 2 else 20)
for key in ("theta_dot_b", "eigenvalue", "period"):
    print(f"  {key:12s} predicted {verdict['predicted'][key]:.5f}  measured {verdict['measured'][key]:.5f}")
print("all checks passed" if verdict["passed"] else "some checks FAILED")
sys.exit(0 if verdict["passed"] else 1)
