"""How large the bipeds' symbolic graphs are: the model's functions, the VCG's two input forms and the gait
NLP's functions as IPOPT evaluates them, in CasADi operations (Function.n_instructions), as a table.

Run: .venv/bin/python benchmarks/biped_graphs.py [--robots rabbit,threelink,acrobot] [--nodes N]
The evaluation cost of an SX function is proportional to its operations, so the Hessian's count is what
an IPOPT iteration pays for derivatives. Run it with PYTHONPATH at another checkout to compare (rows that
checkout does not have print "-").
"""
from __future__ import annotations

import argparse

from walkover.synthesis import biped as B
from walkover.theory.biped import symbolic
from walkover.theory.biped_vcg import curve_functions, vcg_functions


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", default="rabbit,threelink,acrobot")
    ap.add_argument("--nodes", type=int, default=getattr(B, "NODES", 30))
    a = ap.parse_args()
    rows = [("model", "D"), ("model", "coriolis"), ("model", "grf"), ("vcg", "field"), ("vcg", "slopes"),
            ("curve", "torques"), ("curve", "grf"), ("nlp", "nlp_g"), ("nlp", "nlp_jac_g"), ("nlp", "nlp_hess_l")]
    robots = a.robots.split(",")
    counts = {}
    for name in robots:
        sources = {"model": symbolic(name), "vcg": vcg_functions(name), "curve": curve_functions(name)}
        solver = B.biped_nlp(name, a.nodes, "vcg", B.BEZIER_DEGREE).solver
        for kind, fn in rows:
            if kind == "nlp":
                counts[name, kind, fn] = solver.get_function(fn).n_instructions()
            elif fn in sources[kind]:
                counts[name, kind, fn] = sources[kind][fn].n_instructions()
    print(f"operations (CasADi instructions), gait NLP on {a.nodes} intervals")
    print(f"{'function':24s}" + "".join(f"{r:>14s}" for r in robots))
    for kind, fn in rows:
        cells = [counts.get((r, kind, fn)) for r in robots]
        print(f"{kind + ' ' + fn:24s}" + "".join(f"{'-' if c is None else c:>14}" for c in cells))


if __name__ == "__main__":
    main()
