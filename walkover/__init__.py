"""walkover: stable walkover gaits for the walking acrobot via the virtual constraint generator.

The public API for scripts (internal module paths may change; these names do not):

    Params, Margins, Budgets          robot parameters (Table I), design margins, budgets (Section X)
    synthesize(...)                   the gait problem (28)-(36) -> Gait
    synthesize_within_budgets(...)    what `walkover synth` does by default
    synthesize_pin_free(...)          a walkover that needs no pin
    Gait, load_gait(path)             the gait value and its file
    check(gait)                       G.A-G.C and the file's claims, recomputed from the samples
    Push, run(gait, ...)              a MuJoCo run (pinned or frictional), with pushes
    Sensing, ServoHip                 run(..., sensing=...): noisy, delayed readings; run(..., hip=...): Section X's servo
    validate(gait, ...)               run + the checks of `walkover validate`, as a dict
    record(gait, path, ...)           a recorded run (MCAP, optionally rerun)
    replay(path, rrd)                 the rerun review of a recording, saved as .rrd
"""
from __future__ import annotations

import casadi as _ca

from walkover._version import __version__

try:  # keep casadi 3.7 numpy behaviour (results follow the input type) without the notice
    _ca.GlobalOptions.setNumpyMode(-1)
except AttributeError:
    pass

__all__ = ["Params", "Margins", "Budgets", "Gait", "Push", "Sensing", "ServoHip", "synthesize", "synthesize_within_budgets",
           "synthesize_pin_free", "load_gait", "check", "run", "validate", "record", "replay", "__version__"]


def __getattr__(name: str):
    # imported on first use: `walkover --help` should not pay for MuJoCo, rerun and matplotlib
    if name == "Params":
        from walkover.theory.params import Params
        return Params
    if name in ("Margins", "Budgets"):
        from walkover.gait import specs
        return getattr(specs, name)
    if name == "Gait":
        from walkover.gait.gait import Gait
        return Gait
    if name in ("Push", "Sensing"):
        from walkover.physics import values
        return getattr(values, name)
    if name == "ServoHip":
        from walkover.physics.servo import ServoHip
        return ServoHip
    if name in ("synthesize", "synthesize_within_budgets", "synthesize_pin_free"):
        from walkover.synthesis import synthesize as s
        return getattr(s, name)
    if name in ("run", "validate", "record", "replay", "check", "load_gait"):
        from walkover import api
        return getattr(api, name)
    raise AttributeError(f"module 'walkover' has no attribute {name!r}")
