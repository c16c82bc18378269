"""The values a run produces and takes: pushes, samples, impacts and the run's result."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from walkover.common.values import choice, integer, real

BODIES = ("hip", "stance", "swing")
READING_BATCH = 4096  # a sampled controller's reading errors are drawn this many steps at a time


@dataclass
class Push:
    """A force window: (fx, fz) in N, slope frame (+x = walking direction), on a body, from start for duration."""

    force: tuple[float, float]
    start: float
    duration: float
    body: str = "hip"  # hip (at the hip point) | stance | swing (at the leg's COM)

    def __post_init__(self):
        choice("body", self.body, BODIES)
        if not isinstance(self.force, (tuple, list, np.ndarray)) or len(self.force) != 2:
            raise TypeError(f"force must be a pair (fx, fz) in N, got {self.force!r}")
        self.force = (real("force[0]", self.force[0]), real("force[1]", self.force[1]))
        self.start = real("start", self.start, low=0.0, strict=False)
        self.duration = real("duration", self.duration, low=0.0)

    def active(self, t):
        """Whether the push acts at time t (elementwise for an array of times)."""
        return (self.start <= t) & (t < self.start + self.duration)

    @property
    def impulse(self) -> np.ndarray:
        return np.asarray(self.force, float) * self.duration


@dataclass(frozen=True)
class Sensing:
    """What the controller sees: the joint readings with Gaussian noise (std, rad and rad/s) and a delay (s).

    Any of them makes the controller a sampled one: it reads the sensors once per physics step and its
    torque is held over the step (and reaches the motor `delay` later), instead of running inside
    RK4's stages. Noise draws come from `seed`, so a run repeats exactly.
    """

    noise_q: float = 0.0
    noise_qd: float = 0.0
    delay: float = 0.0
    seed: int = 0

    def __post_init__(self):
        for name in ("noise_q", "noise_qd"):
            object.__setattr__(self, name, real(name, getattr(self, name), low=0.0, strict=False))
        object.__setattr__(self, "delay", real("delay", self.delay, low=0.0, high=0.5, strict=False))
        object.__setattr__(self, "seed", integer("seed", self.seed, low=0))

    @property
    def noisy(self) -> bool:
        return self.noise_q > 0 or self.noise_qd > 0

    @property
    def active(self) -> bool:
        return self.noisy or self.delay > 0

    def lag(self, timestep: float) -> int:
        """Physics steps between a reading and the motor's use of the torque computed from it."""
        return round(self.delay / timestep)

    def reading_errors(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """The next n steps' reading errors (q1, q2, qd1, qd2), drawn step after step from rng: the Python and
        the native sampled controllers read the same stream whatever batches they draw it in."""
        std = np.array([self.noise_q, self.noise_q, self.noise_qd, self.noise_qd])
        on = std > 0
        out = np.zeros((n, 4))
        out[:, on] = std[on] * rng.standard_normal((n, int(on.sum())))
        return out


@dataclass(frozen=True)
class Sample:
    """One physics sample in the controller's (stance, swing) coordinates; positions in the slope frame (m).

    The one list of what a run reports per sample: the runner's arrays, the MCAP schema
    (`walkover.Sample`) and the rerun review are all made from these fields.
    """

    t: float  # simulation time (s); the recording's log time, not a message field
    step: int  # impacts so far
    stance: int  # MuJoCo leg that stands (1 or 2)
    theta: float  # phase theta(q) = t(q) - t(q+)
    theta_dot: float  # (rad/s)
    q1: float
    q2: float
    qd1: float
    qd2: float
    tau: float  # hip torque (N m)
    h: float  # constraint error h(q)
    hdot: float
    grf_tangential: float  # ground force on the stance foot (N)
    grf_normal: float
    friction_ratio: float  # |Ft|/Fn, inf where Fn <= 0
    hip_x: float
    hip_z: float
    swing_x: float
    swing_z: float
    stance_x: float
    stance_z: float


SAMPLE_FIELDS = tuple(f.name for f in fields(Sample))
INTEGER_FIELDS = tuple(f.name for f in fields(Sample) if f.type == "int")


@dataclass(frozen=True)
class Samples:
    """Consecutive samples as columns, one array per Sample field: how a run keeps its samples and hands
    them to its observers (a block at a time, as the C loop writes them)."""

    columns: dict  # Sample field -> 1-D array (integer fields as int64, the others as float64)

    @classmethod
    def of(cls, rows) -> Samples:
        """The block of a sequence of Sample."""
        table = [[getattr(s, k) for s in rows] for k in SAMPLE_FIELDS]
        return cls({k: np.asarray(v, dtype=np.int64 if k in INTEGER_FIELDS else float)
                    for k, v in zip(SAMPLE_FIELDS, table)})

    @classmethod
    def concatenate(cls, blocks) -> Samples:
        blocks = list(blocks)
        if not blocks:
            return cls.of([])
        return cls({k: np.concatenate([b.columns[k] for b in blocks]) for k in SAMPLE_FIELDS})

    def __len__(self) -> int:
        return len(self.columns["t"])

    def __iter__(self):
        """Each row as a Sample (Python ints and floats, as the runner measured them)."""
        cols = [self.columns[k].tolist() for k in SAMPLE_FIELDS]
        return (Sample(*row) for row in zip(*cols))

    def deliver(self, observers) -> None:
        """To each observer: the whole block to its `samples(Samples)`, or else each row to its `sample(Sample)`."""
        rows = None
        for obs in observers:
            if hasattr(obs, "samples"):
                obs.samples(self)
            elif hasattr(obs, "sample"):
                rows = rows if rows is not None else list(self)
                for smp in rows:
                    obs.sample(smp)


@dataclass
class Impact:
    """One touchdown: the state on both sides, the impulse, and what the step that ended here measured."""

    step: int
    time: float
    stance_before: int  # MuJoCo leg standing before the impact (1: the legs are renamed at every touchdown)
    q_minus: np.ndarray
    qd_minus: np.ndarray
    q_plus: np.ndarray
    qd_plus: np.ndarray
    impulse: np.ndarray  # on the landing foot, slope frame (tangential, normal), N s
    theta_dot_minus: float
    h_plus: float
    hdot_plus: float
    trailing_foot_vz: float  # old stance foot's normal velocity just after impact (> 0: it lifts)
    predicted_qd_plus: np.ndarray  # the analytic plastic impact (9) on the measured extended state, relabelled by P
    foot_drift: float  # pinned: how far the stance foot moved in the step; frictional: its slip (m)
    grf_min_normal: float  # over the step that ended here
    grf_max_ratio: float  # max |Ft|/Fn over the step (inf if Fn <= 0)
    max_abs_h: float  # peak constraint error over the step
    stance_lift: float = 0.0  # frictional contact: highest the stance foot rose above the ground over the step (m)
    contact_lost: float = 0.0  # frictional contact: fraction of the step's physics steps without stance contact force
    still_foot_qd_plus: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))  # (9)-(11), stance foot at rest


@dataclass
class RunResult:
    """Everything a run measured. Arrays are sampled every `sample_every` physics steps."""

    gait_name: str
    steps_requested: int
    steps_completed: int
    fell: bool
    fall_reason: str
    timestep: float
    integrator: str
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    h: np.ndarray
    hdot: np.ndarray
    grf: np.ndarray  # (tangential, normal) force on the stance foot, slope frame, N
    stance: np.ndarray
    hip: np.ndarray  # hip position, slope frame
    swing_foot: np.ndarray
    impacts: list[Impact] = field(default_factory=list)
    penetrations: int = 0  # times the swing foot went below the ground between impacts
    min_swing_height: float = math.inf
    mass_matrix_error: float = 0.0
    wall_seconds: float = 0.0
    sim_seconds: float = 0.0
    physics_steps: int = 0
    pushes: list[Push] = field(default_factory=list)
    contact: str = "pin"
    mu: float = math.nan
    max_slip: float = 0.0  # frictional contact, whole run (m): stance-foot sliding within a step, rolling taken out
    max_stance_lift: float = 0.0  # frictional contact, whole run (m)
    samples: Samples | None = None  # the arrays above, every Sample field, as the run reported them
    warnings: list[str] = field(default_factory=list)  # MuJoCo's own warnings during the run

    @property
    def real_time_factor(self) -> float:
        return self.sim_seconds / self.wall_seconds if self.wall_seconds > 0 else math.nan


@dataclass
class BipedSample:
    """The walker at one sample: joints and rates, the stance foot, the constraint error and the motor torques."""

    t: float
    step: int  # impacts so far
    q: np.ndarray
    qd: np.ndarray
    root_x: float  # the stance foot (m)
    root_z: float
    h: np.ndarray  # q_a - phi(s) (rad)
    tau: np.ndarray  # motor torques (N m)


@dataclass
class BipedImpact:
    """A biped's touchdown: the state just before it, the plastic impact's impulse and the step's extremes."""

    step: int
    time: float
    theta_dot_minus: float  # -(D qd)_1 / D11: exact on the constraint manifold
    q_minus: np.ndarray
    qd_minus: np.ndarray
    impulse: np.ndarray
    trailing_foot_vz: float
    max_abs_h: float
    grf_min_normal: float
    qd_plus: np.ndarray  # the velocity after the impact, legs renamed
