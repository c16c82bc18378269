"""The paper's open question (Section XII): the VCG against a Bezier HZD design on the same problems.

Each problem is solved by both methods from the same random starts (a tangent in Proposition 2's band and
a random shape), with the same specifications, margins and IPOPT options; every gait is re-checked and
walked in MuJoCo. `representable` asks whether one phase tau(q) can carry the VCG's gait at all.
"""
from __future__ import annotations

import math
import statistics
from dataclasses import asdict, dataclass, field

import numpy as np

from walkover.synthesis.problem import PHASES
from walkover.synthesis.synthesize import InitialGuess, SynthesisError, synthesize, tangent_band
from walkover.theory.params import Params
from walkover.theory.vcg import admissible_tangents

METHODS = {"vcg": "legendre", "bezier": "bezier"}  # method -> the synthesis scheme that carries it
SHAPE_RAD = 0.3  # standard deviation of each random shape amplitude (rad of q2)
SHAPE_TERMS = 3
WALK_STEPS = 20
START_PERTURB = 0.15  # validate's default: the walk starts 15 % off the cycle's theta_dot


@dataclass(frozen=True)
class Problem:
    """One comparison problem: the acrobot walkover at an aperture and slope (the paper's problem), or with a
    `robot` a walking gait of the planar-biped problem (Section X) at a step length and speed."""

    name: str
    beta_deg: float = math.nan
    slope_deg: float = 0.0
    robot: str | None = None
    step_length: float = 0.5
    speed: float = 0.6

    @property
    def params(self) -> Params:
        return Params(slope_deg=self.slope_deg)

    @property
    def walkover(self) -> bool:
        return self.robot is None

    def spec(self):
        from walkover.synthesis.biped import default_spec

        return default_spec(self.robot, self.step_length, self.speed)


PROBLEMS = (Problem("walkover beta=30", 30.0), Problem("walkover beta=45", 45.0), Problem("walkover beta=60", 60.0),
            Problem("walkover beta=45, 2 deg uphill", 45.0, 2.0), Problem("acrobot compass gait", robot="acrobot"),
            Problem("RABBIT walking", robot="rabbit"))


@dataclass
class Attempt:
    """One solve from one start: what IPOPT did, and whether the gait holds up."""

    problem: str
    method: str
    seed: int
    converged: bool
    passes_check: bool
    solve_seconds: float
    iterations: int
    status: str
    # the walkover's J1, the path length in the configuration plane (rad), measured on the gait file; a biped's
    # optimal cost, w_cost times the integral of |tau|^2 dt per metre, the same integrand for both methods
    cost: float = math.nan
    eigenvalue: float = math.nan
    tau_peak: float = math.nan  # the walkover's peak hip torque on the limit cycle (N m)
    walks: bool | None = None  # walked WALK_STEPS steps in MuJoCo with every validate check passing
    why: str = ""
    curve: np.ndarray | None = field(default=None, repr=False)  # q along the gait, for the figure

    def to_dict(self) -> dict:
        d = asdict(self)
        d.pop("curve")
        return d


def random_guess(rng: np.random.Generator, problem: Problem) -> InitialGuess:
    """A start both methods get alike: for the walkover a tangent uniform in Proposition 2's band, and normal
    shape amplitudes (SHAPE_TERMS per actuated joint) on the default guess's curve."""
    if problem.walkover:
        lo, hi = tangent_band(admissible_tangents(problem.params, math.radians(problem.beta_deg)))
        return InitialGuess(math.degrees(float(rng.uniform(lo, hi))),
                            tuple(float(a) for a in rng.normal(0.0, SHAPE_RAD, SHAPE_TERMS)))
    from walkover.theory.biped import load

    joints = load(problem.robot).n - 1
    return InitialGuess(None, tuple(float(a) for a in rng.normal(0.0, SHAPE_RAD, SHAPE_TERMS * joints)))


def path_length(q: np.ndarray) -> float:
    """J1 on the samples: the curve's length in the (q1, q2) plane."""
    return float(np.sum(np.linalg.norm(np.diff(q, axis=0), axis=1)))


def solve(problem: Problem, method: str, seed: int, guess: InitialGuess, degree: int | None = None,
          phase: str | None = None) -> tuple:
    """(Attempt, gait or None) from `guess`: the paper's problem (J1, no budgets, default margins) for the
    walkover, the biped problem (torque cost per metre) otherwise; `phase` a walkover Bezier design's."""
    if not problem.walkover:
        return _solve_biped(problem, method, seed, guess, degree)
    try:
        g = synthesize(problem.params, problem.beta_deg, "J1", "auto", scheme=METHODS[method],
                       degree=degree if method == "bezier" else None, guess=guess,
                       phase=phase if method == "bezier" else None)
    except SynthesisError as e:
        tried = e.details.get("attempts", [{}])
        converged = bool(e.details.get("after_smoothing"))
        return Attempt(problem.name, method, seed, converged, False,
                       float(sum(t.get("solve_seconds", 0.0) for t in tried)),
                       int(sum(t.get("iterations", 0) for t in tried)), tried[-1].get("status", "refused") if tried
                       else "refused", why=str(e).split(";")[0][:160]), None
    return Attempt(problem.name, method, seed, True, True, g.solver["solve_seconds"], g.solver["iterations"],
                   g.solver["status"], path_length(g.q), g.eigenvalue, g.budgets.get("tau_peak", math.nan),
                   curve=g.q), g


def _solve_biped(problem: Problem, method: str, seed: int, guess: InitialGuess, degree: int | None) -> tuple:
    from walkover.gait.biped_checks import check_biped
    from walkover.synthesis.biped import BipedSynthesisError, synthesize_biped

    try:
        g = synthesize_biped(problem.robot, problem.spec(), method=method, degree=degree if method == "bezier" else None,
                             shape=guess.shape)
    except BipedSynthesisError as e:
        return Attempt(problem.name, method, seed, False, False, e.solve_seconds, e.iterations, e.status,
                       why=str(e)[:160]), None
    checks = check_biped(g)
    failed = [c["name"] for c in checks if not c["passed"]]
    return Attempt(problem.name, method, seed, True, not failed, g.solver["solve_seconds"], g.solver["iterations"],
                   g.solver["status"], g.solver["cost"], g.eigenvalue, why="; ".join(failed), curve=g.q), g


def walk(gait) -> tuple[bool, str]:
    """Whether the gait walks WALK_STEPS steps in MuJoCo with every check of `walkover validate` passing."""
    from walkover.gait.biped import BipedGait
    from walkover.physics.runner import run
    from walkover.validation.evaluate import evaluate, evaluate_biped, start_speed

    if isinstance(gait, BipedGait):
        from walkover.physics.biped import walk_biped

        out = evaluate_biped(gait, walk_biped(gait, WALK_STEPS, start_scale=1 + START_PERTURB), WALK_STEPS)
    else:
        out = evaluate(gait, run(gait, WALK_STEPS, initial_theta_dot=start_speed(gait, START_PERTURB)))
    failed = [c["name"] for c in out["checks"] if not c["passed"]]
    return out["passed"], "; ".join(failed)


def representable(gait, degree: int) -> dict:
    """Per candidate phase xi = c . q: does it run one way along the gait (so that a single Bezier phase can
    carry it), how often it turns back, and if it is monotone the largest error of the least-squares Bezier
    fits of `degree` to the actuated joints over tau (rad). The walkover's candidates are PHASES; a biped's
    is its BEZIER_PHASE."""
    from math import comb

    from walkover.gait.biped import BipedGait

    q = np.asarray(gait.q)
    if isinstance(gait, BipedGait):
        import importlib

        candidates = {"virtual stance leg": np.asarray(importlib.import_module(f"walkover.mjcf.{gait.robot}").BEZIER_PHASE)}
    else:
        candidates = {name: np.array([1.0, k]) for name, k in PHASES.items()}
    out = {}
    for name, c in candidates.items():
        xi = q @ c
        d = np.sign(np.diff(xi))
        d = d[d != 0]
        turns = int(np.sum(d[1:] != d[:-1]))
        entry = {"monotone": turns == 0, "turns": turns}
        if turns == 0:
            tau = (xi - xi[0]) / (xi[-1] - xi[0])
            basis = np.column_stack([comb(degree, j) * tau**j * (1 - tau) ** (degree - j) for j in range(degree + 1)])
            coef = np.linalg.lstsq(basis, q[:, 1:], rcond=None)[0]
            entry["fit_error_rad"] = float(np.abs(basis @ coef - q[:, 1:]).max())
        out[name] = entry
    return out


def summary(attempts: list[Attempt]) -> dict:
    """Success rate (a gait that passes `check`), solve-time median and 90th percentile over all starts,
    the best cost with its eigenvalue, and the fraction of the successes that walk."""
    n = len(attempts)
    ok = [a for a in attempts if a.passes_check]
    times = [a.solve_seconds for a in attempts]
    best = min(ok, key=lambda a: a.cost) if ok else None
    return {
        "starts": n,
        "converged_rate": sum(a.converged for a in attempts) / n if n else math.nan,
        "success_rate": len(ok) / n if n else math.nan,
        "median_solve_seconds": statistics.median(times) if times else math.nan,
        "p90_solve_seconds": float(np.percentile(times, 90)) if times else math.nan,
        "best_cost": best.cost if best else math.nan,
        "eigenvalue": best.eigenvalue if best else math.nan,
        "tau_peak": best.tau_peak if best else math.nan,
        "validated": (sum(bool(a.walks) for a in ok) / len(ok)) if ok else 0.0,
    }


__all__ = ["Problem", "PROBLEMS", "Attempt", "METHODS", "random_guess", "solve", "walk", "representable",
           "summary", "path_length"]
