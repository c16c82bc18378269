"""A biped gait (Section X's planar bipeds): the value and its file, schema walkover.biped-gait/1."""
from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, field

import numpy as np

from walkover.common.files import regular_file, write_atomic
from walkover.common.values import BadValue

SCHEMA = "walkover.biped-gait/1"


class BipedGaitFileError(BadValue):
    """A biped gait file that cannot be used (the message says why)."""


@dataclass(frozen=True)
class BipedSpec:
    """What a biped gait is asked for (m, m/s and the margins of (34)-(35))."""

    step_length: float
    speed: float
    epsilon: float = 0.01  # lowest theta_dot^2 along the step ((rad/s)^2)
    epsilon1: float = 0.05
    epsilon2: float = 0.05
    clearance: float = 0.05
    gamma: float = 1e-6  # weight of J_reg = int |w''|^2, w the actuated joints' slopes (the VCG problem's input)
    mu: float = 0.7
    f_min: float = 0.0
    w_cost: float = 1e-3  # weight of the torque cost (scales it near the constraints' size)
    hip_rate: float = 0.05  # least forward hip motion per radian of theta (m/rad)
    landing_speed: float = 0.1  # least downward speed of the swing foot at touchdown (m/s)
    max_torque: float | None = None  # every motor's |tau| along the limit cycle at most this (N m); None: no budget


@dataclass
class BipedGait:
    """A synthesized biped gait: samples of sigma and u over theta, its limit cycle and what it asks of the robot."""

    robot: str
    spec: BipedSpec
    theta: np.ndarray
    q: np.ndarray
    u: np.ndarray
    delta: float
    M_b: float
    eigenvalue: float
    theta_dot_b: float
    period: float
    solver: dict = field(default_factory=dict)
    name: str = ""

    @property
    def theta_b(self) -> float:
        return float(self.theta[-1])

    @property
    def scuff_depth(self) -> float:
        """How far the swing foot passes below the ground between the impacts (m; 0 if it never does)."""
        from walkover.theory.biped import symbolic

        z = np.array(symbolic(self.robot)["swing_foot"](self.q[1:-1].T))[1]
        return float(max(0.0, -z.min())) if z.size else 0.0

    @property
    def speed(self) -> float:
        return self.spec.step_length / self.period


    def to_dict(self) -> dict:
        return {"schema": SCHEMA, "name": self.name, "robot": self.robot, "spec": asdict(self.spec),
                "delta": self.delta, "M_b": self.M_b, "eigenvalue": self.eigenvalue, "theta_dot_b": self.theta_dot_b,
                "period": self.period, "speed": self.speed, "theta_b": self.theta_b, "solver": self.solver,
                "theta": self.theta.tolist(), "q": self.q.tolist(), "u": self.u.tolist()}

    def save(self, path: str | os.PathLike) -> None:
        write_atomic(path, json.dumps(self.to_dict(), indent=1, allow_nan=False))

    @classmethod
    def from_dict(cls, d: dict) -> BipedGait:
        if not isinstance(d, dict) or d.get("schema") != SCHEMA:
            raise BipedGaitFileError(f"not a biped gait file (schema {SCHEMA})")
        try:
            from walkover.theory.biped import load

            n = load(d["robot"]).n
            theta, q, u = (np.asarray(d[k], float) for k in ("theta", "q", "u"))
            if q.shape != (len(theta), n) or u.shape != (len(theta), n - 1) or not np.all(np.isfinite(q)):
                raise ValueError("samples of the wrong shape or not finite")
            nums = [float(d[k]) for k in ("delta", "M_b", "eigenvalue", "theta_dot_b", "period")]
            if not all(math.isfinite(x) for x in nums):
                raise ValueError("a prediction is not finite")
            return cls(d["robot"], BipedSpec(**d["spec"]), theta, q, u, *nums, dict(d.get("solver", {})),
                       str(d.get("name", "")))
        except (KeyError, TypeError, ValueError, ModuleNotFoundError) as e:
            raise BipedGaitFileError(f"invalid biped gait file: {e}") from None

    @classmethod
    def load(cls, path: str | os.PathLike) -> BipedGait:
        regular_file(path, BipedGaitFileError, max_bytes=50_000_000)
        try:
            with open(path) as fh:
                d = json.load(fh)
        except (OSError, ValueError) as e:
            raise BipedGaitFileError(f"{path}: not readable JSON ({e})") from None
        return cls.from_dict(d)


def is_biped_file(path) -> bool:
    """Whether a file's first bytes name the biped gait schema (cheap, for dispatching commands). Only a regular
    file is opened: a FIFO would block the command until something wrote to it."""
    if not os.path.isfile(path):
        return False
    try:
        with open(path, "rb") as fh:
            return SCHEMA.encode() in fh.read(200)
    except OSError:
        return False


__all__ = ["BipedSpec", "BipedGait", "BipedGaitFileError", "SCHEMA", "is_biped_file"]
