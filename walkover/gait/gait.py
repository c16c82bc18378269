"""The gait: a VHC q = sigma(theta), its implicit form h(q), and the versioned JSON gait file.

The curve is held in the commuting coordinates of `vcg`: s = S(theta) with t = t(q+) + theta, S a
quintic spline through the samples clamped to the endpoint controls u_a, u_b (footnote 8; files written
before the quintic say nothing and are read with the clamped cubic they were written with). Then
sigma solves the VCG exactly with u = S', hybrid invariance holds exactly at the ends, and
h(q) = s(q) - S(t(q) - t(q+)) is a global implicit form with dh, d2h for a controller.
"""
from __future__ import annotations

import functools
import json
import math
import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from walkover.common.files import regular_file, write_atomic
from walkover.common.values import BadValue, instance, json_safe
from walkover.gait.checks import check_gait
from walkover.theory.model import RELABELS, Acrobot
from walkover.theory.params import Params, ParamsError
from walkover.theory.vcg import Coordinates, coordinate_functions, endpoints

if TYPE_CHECKING:
    from scipy.interpolate import PPoly

# scipy (0.7 s to import) is imported where it is used: a sweep starts its workers before its points need it

SCHEMA = "walkover.gait/1"
MIN_SAMPLES = 200
MAX_SAMPLES = 20_000  # synthesis writes 801; checks and the controller's spline grow with the count
MAX_FILE_BYTES = 50_000_000
# S is C4: the controller's torque uses S'', and a cubic's piecewise-linear S'' puts a kink in the closed loop at
# every sample, which RK4 crosses at a phase of its grid that differs from step to step (the measured cycle then
# wandered by 4e-5 from step to step at 0.5 ms; with a quintic it repeats to 1e-10). A file says which it was
# written with: the budgets it claims were computed on that curve (files without the field: the cubic).
CURVE_DEGREE = 5
CURVE_DEGREES = (3, 5)
LEGACY_CURVE_DEGREE = 3


class GaitFileError(BadValue):
    """A gait file that cannot be used (the message says what is wrong)."""


@dataclass(frozen=True)
class Curve:
    """sigma(theta) on [0, theta_b] and the implicit constraint h(q) = 0."""

    coords: Coordinates
    t_plus: float
    S: PPoly  # of the gait's curve_degree on each interval between samples
    theta_b: float
    samples: tuple = ()  # (theta, q2) the curve was built from: Newton's start when inverting s = G(q2)

    def sigma(self, theta) -> np.ndarray:
        """q = sigma(theta), rows."""
        theta = np.atleast_1d(np.asarray(theta, float))
        guess = np.interp(theta, *self.samples) if self.samples else None
        return self.coords.q_of_ts(self.t_plus + theta, self.S(theta), guess)

    def u(self, theta) -> np.ndarray:
        """Virtual control u(theta) = S'(theta) of the VCG (20)."""
        return self.S(np.atleast_1d(theta), 1)

    def du(self, theta) -> np.ndarray:
        return self.S(np.atleast_1d(theta), 2)

    def derivatives(self, theta) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """sigma, sigma', sigma'' (rows) from s = S(theta), t = t+ + theta."""
        theta = np.atleast_1d(np.asarray(theta, float))
        q = self.sigma(theta)
        S1, S2 = self.S(theta, 1), self.S(theta, 2)
        _, F1, F2 = self.coords.F(q[:, 1])
        _, G1, G2 = self.coords.G(q[:, 1])
        q2d = S1 / G1
        q2dd = (S2 - G2 * q2d**2) / G1
        fs = self.coords.f_sign
        dq = np.column_stack([F1 * q2d - fs, q2d])
        ddq = np.column_stack([F2 * q2d**2 + F1 * q2dd, q2dd])
        return q, dq, ddq

    def phase(self, q) -> float:
        """theta(q) = t(q) - t(q+): the phase of any configuration, on or off the curve."""
        return float(self.coords.t(q)[0] - self.t_plus)

    def h(self, q) -> tuple[float, np.ndarray, np.ndarray]:
        """h(q) = s(q) - S(t(q) - t+), its gradient and Hessian (for the controller tau*)."""
        q = np.asarray(q, float)
        p = self.coords.params.vector()
        theta = float(implicit_function()(q, [0.0, 0.0, 0.0], p, self.coords.f_sign, self.t_plus)[0])
        S3 = [float(self.S(theta, k)) for k in range(3)]
        _, hv, dh, d2h = implicit_function()(q, S3, p, self.coords.f_sign, self.t_plus)
        return float(hv), np.array(dh).reshape(-1), np.array(d2h)


@functools.cache
def implicit_function() -> ca.Function:
    """(q, [S, S', S''] at theta(q), p, f_sign, t+) -> theta(q), h, dh, d2h: the one derivation of h."""
    q, S3, p = ca.SX.sym("q", 2), ca.SX.sym("S", 3), ca.SX.sym("p", 6)
    fs, tp = ca.SX.sym("f_sign"), ca.SX.sym("t_plus")
    F, F1, F2 = coordinate_functions()["F"](q[1], p)
    G, G1, G2 = coordinate_functions()["G"](q[1], p)
    theta = fs * (F - q[0]) - tp
    dt = fs * ca.vertcat(-1.0, F1)
    h = G - S3[0]
    dh = ca.vertcat(0.0, G1) - S3[1] * dt
    d2h = ca.diag(ca.vertcat(0.0, G2)) - S3[2] * ca.mtimes(dt, dt.T) - S3[1] * fs * ca.diag(ca.vertcat(0.0, F2))
    return ca.Function("implicit", [q, S3, p, fs, tp], [theta, h, dh, d2h],
                       ["q", "S", "p", "f_sign", "t_plus"], ["theta", "h", "dh", "d2h"])


def clamped_spline(theta, s, u, degree: int = CURVE_DEGREE) -> PPoly:
    """S of `degree` through (theta, s) with S' = u at both ends (footnote 8), as a piecewise polynomial with one
    interval per pair of samples. The quintic also has S'' = u' (from the samples of u) at both ends; its
    coefficients are the Taylor coefficients at each interval's left end."""
    from scipy.interpolate import CubicSpline, PPoly, make_interp_spline

    if degree == 3:
        return CubicSpline(theta, s, bc_type=((1, u[0]), (1, u[-1])))
    du = CubicSpline(theta, u)([theta[0], theta[-1]], 1)
    b = make_interp_spline(theta, s, k=degree, bc_type=([(1, u[0]), (2, du[0])], [(1, u[-1]), (2, du[1])]))
    c = [b(theta[:-1], degree - j) / math.factorial(degree - j) for j in range(degree + 1)]
    return PPoly(np.array(c), theta)


def build_curve(params: Params, f_sign: float, theta, q, u, degree: int = CURVE_DEGREE) -> Curve:
    """Clamped spline of s against theta through the samples (footnote 8, in (t, s))."""
    coords = Coordinates(params, f_sign)
    theta, q, u = np.asarray(theta, float), np.asarray(q, float), np.asarray(u, float)
    t_plus = float(coords.t(q[0])[0])
    S = clamped_spline(theta, coords.s(q), u, degree)
    return Curve(coords, t_plus, S, float(theta[-1]), (theta, q[:, 1]))


@dataclass
class Gait:
    """A synthesized walkover gait: samples of sigma, u and the predicted limit cycle."""

    params: Params
    beta_deg: float
    cost: str
    tangent_deg: float
    relabel: str
    theta: np.ndarray
    q: np.ndarray
    u: np.ndarray
    delta: float
    eigenvalue: float
    theta_dot_b: float
    period: float
    theta_b: float
    f_sign: float = 1.0
    margins: dict = field(default_factory=dict)
    solver: dict = field(default_factory=dict)
    budgets: dict = field(default_factory=dict)  # what the gait asks of the robot (budgets.budgets)
    limits: dict = field(default_factory=dict)  # the budgets it was synthesized under (None: no limit)
    name: str = ""
    curve_degree: int = CURVE_DEGREE  # the spline S is read back with (LEGACY_CURVE_DEGREE for older files)

    @property
    def beta(self) -> float:
        return math.radians(self.beta_deg)

    @functools.cached_property
    def curve(self) -> Curve:
        return build_curve(self.params, self.f_sign, self.theta, self.q, self.u, self.curve_degree)

    @functools.cached_property
    def model(self) -> Acrobot:
        return Acrobot(self.params)

    @functools.cached_property
    def peak_joint_acceleration(self) -> float:
        """max |q''| (rad/s^2) along the limit cycle (theory.cycle.cycle_profile), looked up once per gait."""
        from walkover.theory.cycle import cycle_profile

        return float(np.abs(cycle_profile(self).qdd).max())

    def to_dict(self) -> dict:
        return {
            "schema": SCHEMA,
            "name": self.name,
            "params": self.params.to_dict(),
            "beta_deg": self.beta_deg,
            "cost": self.cost,
            "tangent_deg": self.tangent_deg,
            "relabel": self.relabel,
            "f_sign": self.f_sign,
            "theta_b": self.theta_b,
            "delta": self.delta,
            "eigenvalue": self.eigenvalue,
            "theta_dot_b": self.theta_dot_b,
            "period": self.period,
            "margins": self.margins,
            "solver": self.solver,
            "budgets": json_safe(self.budgets),
            "limits": json_safe(self.limits),
            "theta": self.theta.tolist(),
            "q": self.q.tolist(),
            "u": self.u.tolist(),
            "curve_degree": self.curve_degree,
        }

    def save(self, path: str | os.PathLike) -> None:
        """Write the gait file atomically: a failed write leaves no half-written file."""
        write_atomic(path, json.dumps(self.to_dict(), indent=1, allow_nan=False) + "\n")

    @classmethod
    def from_dict(cls, d: dict, verify: bool = True) -> Gait:
        gait = _parse(d)
        if verify:
            report = check_gait(gait)
            if not report.claims_hold:
                raise GaitFileError("the gait's samples do not satisfy what the file claims: " + report.claims_summary())
        return gait

    @classmethod
    def load(cls, path: str | os.PathLike, verify: bool = True) -> Gait:
        instance("path", path, (str, os.PathLike))
        regular_file(path, GaitFileError, MAX_FILE_BYTES)
        try:
            with open(path) as fh:
                d = json.load(fh, parse_constant=_no_constant)
        except (OSError, UnicodeDecodeError) as e:
            raise GaitFileError(f"{path}: cannot read ({e})") from None
        except json.JSONDecodeError as e:
            raise GaitFileError(
                f"{path}: not JSON ({e.msg} at line {e.lineno}); a gait file is written by 'walkover synth'"
            ) from None
        except RecursionError:
            raise GaitFileError(f"{path}: JSON nested too deeply to be a gait file") from None
        except GaitFileError as e:
            raise GaitFileError(f"{path}: {e}") from None
        try:
            return cls.from_dict(d, verify)
        except GaitFileError as e:
            raise GaitFileError(f"{path}: {e}") from None


def _no_constant(name: str):
    """JSON has no NaN or Infinity; walkover writes null for them, so a file holding them was not written by it."""
    raise GaitFileError(f"'{name}' is not JSON (walkover writes null for a value that is not finite)")


def _number(d: dict, key: str, finite: bool = True) -> float:
    if key not in d:
        raise GaitFileError(f"missing field '{key}'")
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise GaitFileError(f"field '{key}' must be a number, got {type(v).__name__}")
    if finite and not math.isfinite(v):
        raise GaitFileError(f"field '{key}' is not finite ({v})")
    return float(v)


def _parse(d) -> Gait:
    if not isinstance(d, dict):
        raise GaitFileError("a gait file holds one JSON object")
    schema = d.get("schema")
    if schema != SCHEMA:
        raise GaitFileError(f"unknown schema {schema!r}; this walkover reads '{SCHEMA}'")
    if not isinstance(d.get("params"), dict):
        raise GaitFileError("missing or malformed 'params' object")
    try:
        params = Params.from_dict(d["params"])
    except (ParamsError, TypeError) as e:
        raise GaitFileError(f"invalid params: {e}") from None
    relabel = d.get("relabel")
    if relabel not in RELABELS:
        raise GaitFileError(f"'relabel' must be one of {RELABELS}, got {relabel!r}")
    beta_deg = _number(d, "beta_deg")
    if not 0 < beta_deg < 180:
        raise GaitFileError(f"beta_deg={beta_deg} must lie in (0, 180)")
    try:
        theta = np.asarray(d["theta"], dtype=float)
        q = np.asarray(d["q"], dtype=float)
        u = np.asarray(d["u"], dtype=float)
    except KeyError as e:
        raise GaitFileError(f"missing field {e}") from None
    except (TypeError, ValueError):
        raise GaitFileError("'theta', 'q' and 'u' must be arrays of numbers") from None
    n = theta.shape[0] if theta.ndim == 1 else -1
    if not MIN_SAMPLES <= n <= MAX_SAMPLES:
        raise GaitFileError(f"'theta' must be a list of {MIN_SAMPLES} to {MAX_SAMPLES} numbers (walkover synth writes "
                            f"801), got {n if n >= 0 else 'something else'}")
    if q.shape != (n, 2) or u.shape != (n,):
        raise GaitFileError(f"'q' must be {n} pairs and 'u' {n} numbers, got shapes {q.shape} and {u.shape}")
    for name, arr in (("theta", theta), ("q", q), ("u", u)):
        if not np.all(np.isfinite(arr)):
            raise GaitFileError(f"'{name}' holds non-finite values")
    if theta[0] != 0.0 or np.any(np.diff(theta) <= 0):
        raise GaitFileError("'theta' must start at 0 and increase strictly")
    f_sign = _number(d, "f_sign") if "f_sign" in d else 1.0
    if f_sign not in (1.0, -1.0):
        raise GaitFileError("'f_sign' must be 1 or -1")
    qp, qm = endpoints(math.radians(beta_deg))
    for label, got, want in (("first", q[0], qp), ("last", q[-1], qm)):
        if np.max(np.abs(got - want)) > 1e-6:
            raise GaitFileError(f"the {label} sample {got.tolist()} is not the endpoint {want.tolist()} of beta={beta_deg} (3)")
    margins = d.get("margins", {})
    solver = d.get("solver", {})
    budgets = d.get("budgets", {})
    limits = d.get("limits", {})
    if not all(isinstance(x, dict) for x in (margins, solver, budgets, limits)):
        raise GaitFileError("'margins', 'solver', 'budgets' and 'limits' must be objects")
    degree = d.get("curve_degree", LEGACY_CURVE_DEGREE)
    if isinstance(degree, bool) or degree not in CURVE_DEGREES:
        raise GaitFileError(f"'curve_degree' must be one of {CURVE_DEGREES} (the spline S is read back with), got "
                            f"{degree!r}")
    return Gait(
        params=params, beta_deg=beta_deg, cost=str(d.get("cost", "")), tangent_deg=_number(d, "tangent_deg"),
        relabel=relabel, theta=theta, q=q, u=u, delta=_number(d, "delta"), eigenvalue=_number(d, "eigenvalue"),
        theta_dot_b=_number(d, "theta_dot_b", finite=False), period=_number(d, "period", finite=False),
        theta_b=_number(d, "theta_b"), f_sign=f_sign, margins=margins, solver=solver, budgets=budgets,
        limits=limits, name=str(d.get("name", "")), curve_degree=int(degree),
    )
