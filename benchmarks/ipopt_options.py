"""The paper's problem (J1, no budgets) under IPOPT options of one's choosing: iterations and solve time per aperture.

Run: .venv/bin/python benchmarks/ipopt_options.py [--beta 20:60:5] [--params lc=0.4] [--repeats 5]
    [--transcription legendre] "ipopt.alpha_for_y=primal" "ipopt.alpha_for_y=bound-mult,ipopt.mu_oracle=probing" ...
Each argument is one variant, comma-separated IPOPT options laid over the NLP's own for that solve alone
(`TranscribedNlp.solve(ipopt=...)`); the first row is the NLP's own options. A cell is IPOPT's iterations, the
median solve time of `--repeats` solves (s) and theta_dot_b (rad/s), or how the solve failed (IPOPT's status, or
a converged solve whose smoothed gait missed a re-check, which `synth`'s retries would solve again on more nodes).
One `synthesize` per solve, without its retries, after one unmeasured solve that builds or loads the NLP
(`walkover cache build` first, to time the compiled NLP the command line uses).
"""
from __future__ import annotations

import argparse
import statistics

from walkover.synthesis import synthesize as S
from walkover.theory.params import Params
from walkover.workflows.sweep import frange


def _value(text: str):
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def variant(text: str) -> tuple:
    """'ipopt.a=1,ipopt.b=x' as (key, value) pairs."""
    return tuple((k, _value(v)) for k, v in (kv.split("=", 1) for kv in text.split(",") if kv))


def solve(params: Params, beta: float, scheme: str, options: tuple = ()):
    """One synthesize() of the paper's problem on the transcription's default resolution, as (gait, solution)."""
    return S._synthesize(params, beta, "J1", "auto", S._resolution(scheme, None), "physical", S.Margins(),
                         S.NO_BUDGETS, scheme, limits={"ipopt": options})


def cell(params: Params, beta: float, options: tuple, scheme: str, repeats: int) -> str:
    times = []
    for _ in range(repeats):
        try:
            gait, sol = solve(params, beta, scheme, options)
        except S.SynthesisError as e:
            if e.details.get("after_smoothing"):
                return "converged; the smoothed gait failed its re-checks"
            attempts = e.details.get("attempts") or [{}]
            return f"failed ({attempts[-1].get('status', f'exit {e.code}')})"
        times.append(sol.solve_seconds)
    return f"{sol.iterations} / {statistics.median(times):.4f} / {gait.theta_dot_b:.6f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("variants", nargs="*", help="comma-separated IPOPT options, one variant per argument")
    ap.add_argument("--beta", default="20:60:5", help="apertures A:B:STEP or A,B,... in degrees")
    ap.add_argument("--params", default=None, help="robot overrides, e.g. lc=0.4")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--transcription", default=S.SCHEME)
    a = ap.parse_args()
    params = Params().with_overrides(a.params) if a.params else Params()
    betas = frange(a.beta)
    try:
        solve(params, betas[0], a.transcription)  # builds or loads the NLP
    except S.SynthesisError:
        pass
    print("| options | " + " | ".join(f"{b:g} deg" for b in betas) + " |")
    print("|---|" + "---|" * len(betas))
    for text in ["", *a.variants]:
        row = [cell(params, b, variant(text), a.transcription, a.repeats) for b in betas]
        name = text or "the NLP's own"
        print(f"| {name} | " + " | ".join(row) + " |", flush=True)


if __name__ == "__main__":
    main()
