"""The arguments of a physics run, checked at the boundary: the API and the command line share these checks.

Bounds keep a typo from becoming hours of simulation or gigabytes of recording.
"""
from __future__ import annotations

import math

from walkover.common.values import BadValue, choice, instance, integer, real
from walkover.gait.gait import Gait
from walkover.physics import KD, KP
from walkover.physics.servo import ServoHip
from walkover.physics.values import Push, Sensing
from walkover.theory.params import Params

# (timestep, integrator) by contact. Pinned: RK4 with tau* in its stages. Frictional: MuJoCo's
# contacts misbehave under RK4's stages (theta_dot at impact off by up to 12 %), so semi-implicit
# Euler, whose held torque biases the pin-free gait by -0.2 % in theta_dot_b (+1.7 % in its very
# sensitive period) at 2.5e-4 s and by -0.1 % (+0.6 %) at 1e-4 s.
DEFAULT_STEPPING = {"pin": (5e-4, "rk4"), "hinge": (5e-4, "rk4"), "friction": (1e-4, "euler")}
# rad: the most a joint may move in one pinned step under the limit cycle's own acceleration, max |q''| dt^2.
# The nearly sweeping gait at 70 deg for lc = 0.4 reaches 7.2e-3 at 0.5 ms: it fell there, and walks to its
# cycle within 1.1e-5 at 0.25 ms and 4e-6 at 0.2 ms. The steepest J1 gait at 45 deg (16.8 deg uphill, 17,870
# rad/s^2) walks with theta_dot at impact spread by 6.5e-3 (relative, its last 10 of 20 steps) at 0.25 ms, where
# it reaches 1.1e-3, and by 3.0e-4 at 0.167 ms (5.0e-4). At 0.5 ms Table I's J1 gaits at 20-60 deg reach
# 2.1e-4-9.6e-4, the J2 gait at 45 deg 3.5e-4 and the pin-free gait 7.5e-6, so they keep 0.5 ms
STEP_ACCELERATION = 1e-3
MAX_STEPS = 10_000  # about 4 hours of walking at the paper's gait; more is a typo
TIMESTEP_RANGE = (1e-5, 5e-3)  # s: below, a step takes minutes; above, RK4 misses touchdowns
MAX_SAMPLES = 2_000_000  # recorded samples per run (about 150 MB of MCAP)


def check_run_arguments(gait, steps, *, robot=None, kp=KP, kd=KD, torque_limit=None, timestep=None,
                        integrator=None, pushes=None, initial_theta_dot=None, sample_every=4, max_step_time=None,
                        contact="pin", mu=0.6, initial_offset=(0.0, 0.0), sensing=None, hip=None, **_others):
    """The run's arguments, checked at the boundary (the command line reports these as exit 2).

    Returns the robot, timestep and integrator with their defaults filled in.
    """
    instance("gait", gait, Gait)
    if not math.isfinite(gait.theta_dot_b):
        raise BadValue("the gait has no limit cycle (conditions (19) fail); there is nothing to walk")
    integer("steps", steps, low=1, high=MAX_STEPS)
    robot = instance("robot", robot, Params, allow_none=True) or gait.params
    real("kp", kp, low=0.0)
    real("kd", kd, low=0.0)
    real("torque_limit", torque_limit, low=0.0, allow_none=True)
    choice("contact", contact, tuple(DEFAULT_STEPPING))
    real("mu", mu, low=0.0)
    timestep = default_timestep(gait, contact) if timestep is None else real("timestep", timestep)
    if not TIMESTEP_RANGE[0] <= timestep <= TIMESTEP_RANGE[1]:
        raise BadValue(f"timestep={timestep:g} s must lie in [{TIMESTEP_RANGE[0]:g}, {TIMESTEP_RANGE[1]:g}] s")
    integrator = choice("integrator", DEFAULT_STEPPING[contact][1] if integrator is None else integrator,
                        ("rk4", "euler"))
    for k, p in enumerate(pushes or []):
        instance(f"pushes[{k}]", p, Push)
    real("initial_theta_dot", initial_theta_dot, low=0.0, allow_none=True)
    if not isinstance(initial_offset, (tuple, list)) or len(initial_offset) != 2:
        raise BadValue(f"initial_offset must be a pair (hip angle offset in rad, hip rate offset in rad/s), got "
                       f"{initial_offset!r}")
    real("initial_offset[0]", initial_offset[0], low=-1.0, high=1.0)
    real("initial_offset[1]", initial_offset[1], low=-50.0, high=50.0)
    instance("sensing", sensing, Sensing, allow_none=True)
    instance("hip", hip, ServoHip, allow_none=True)
    if hip is not None and sensing is not None and sensing.active:
        raise BadValue("the servo hip reads the joints itself: give either hip or sensing, not both")
    integer("sample_every", sample_every, low=1, high=1_000_000)
    real("max_step_time", max_step_time, low=0.0, allow_none=True)
    samples = steps * gait.period / (timestep * sample_every)
    if samples > MAX_SAMPLES:
        raise BadValue(f"{steps} steps at timestep {timestep:g} s would record about {samples:.3g} samples (limit "
                       f"{MAX_SAMPLES:g}); walk fewer steps, use a larger timestep or a larger sample_every")
    return robot, timestep, integrator


def default_timestep(gait, contact: str = "pin") -> float:
    """DEFAULT_STEPPING's step, and for a pinned foot that step divided by the least whole number that keeps
    the limit cycle's peak joint acceleration (Gait.peak_joint_acceleration) within STEP_ACCELERATION per step."""
    base = DEFAULT_STEPPING[contact][0]
    if contact == "friction":
        return base
    return base / max(1, math.ceil(base * math.sqrt(gait.peak_joint_acceleration / STEP_ACCELERATION) - 1e-9))
