"""`walkover demo` and `walkover figures`: the paper's story end to end, checked in physics.

Synthesizes the beta = pi/4 gaits (J1, J2), validates both in MuJoCo, shows what the paper's
velocity relabelling does in physics, pushes the robot as in Fig. 10, walks a 2 degree slope
uphill, walks a pin-free gait on frictional contact (and shows the J1 gait losing its footing
there), and writes recordings (MCAP + rerun), figures and a summary table.
"""
from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass, field

from walkover.gait.checks import check_gait
from walkover.gait.gait import Gait
from walkover.synthesis.synthesize import synthesize, synthesize_pin_free
from walkover.theory.cycle import cycle_profile
from walkover.theory.params import Params
from walkover.validation.evaluate import evaluate, paper_push, recovery, start_speed
from walkover.workflows import figures as F
from walkover.workflows.experiments import recorded_run

FIG11_APERTURES = (30, 40, 50, 60)
MU = 0.6  # the friction coefficient the pin-free gait is designed for, and walks on


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


@dataclass
class Story:
    gaits: dict = field(default_factory=dict)
    runs: dict = field(default_factory=dict)  # name -> (RunResult, verdict, mcap path, rrd path)
    push: object = None
    aperture_gaits: dict = field(default_factory=dict)
    bipeds: dict = field(default_factory=dict)  # robot -> (BipedGait, BipedRun, verdict, MCAP path)


BIPED_FIGURES = {"threelink": "biped_threelink.png", "rabbit": "biped_rabbit.png", "acrobot": "biped_compass.png"}


def collect(out_dir: str, steps: int = 20, rerun: bool = True, progress=_say, bipeds: tuple = ("threelink",)) -> Story:
    """Every gait and run the demo and the figures need, and the walks of `bipeds` (robots, the acrobot's being the
    compass gait); runs are recorded under out_dir."""
    os.makedirs(out_dir, exist_ok=True)
    story = Story()
    cases = (("beta45-J1", Params(), "J1", "physical"), ("beta45-J2", Params(), "J2", "physical"),
             ("beta45-J2-paper-relabel", Params(), "J2", "paper"), ("beta45-J1-uphill2", Params(slope_deg=2.0), "J1",
                                                                   "physical"))
    n_tasks = len(cases) + 2 + 7 + len(bipeds)  # the gaits, the pin-free search, Fig. 11's apertures, seven runs, bipeds
    k = 0

    def tick(text):
        nonlocal k
        k += 1
        progress(f"[{k}/{n_tasks}] {text}")

    for name, params, cost, relabel in cases:
        tick(f"synthesizing {name}")
        g = synthesize(params, 45.0, cost, relabel=relabel)
        path = os.path.join(out_dir, f"demo-{name}.json")
        g.save(path)
        story.gaits[name] = Gait.load(path)
    tick(f"searching a pin-free walkover (mu = {MU})")
    path = os.path.join(out_dir, "demo-pin-free.json")
    synthesize_pin_free(Params(), friction=MU).save(path)
    story.gaits["pin-free"] = Gait.load(path)
    tick(f"synthesizing the apertures of Fig. 11: {FIG11_APERTURES}")
    story.aperture_gaits = {rf"$\beta$ = {b}°": synthesize(Params(), b, "J1") for b in FIG11_APERTURES}

    def physics(name, gait, n, pushes=(), perturb=0.15, verdict=None, contact="pin"):
        tick(f"{'disturbing' if pushes else 'validating'} {name} in MuJoCo ({n} steps, {contact})")
        base = (name if not pushes else name + "-push") + ("-friction" if contact == "friction" else "")
        rrd = os.path.join(out_dir, f"demo-{base}.rrd") if rerun else None
        wd0 = start_speed(gait, perturb) if perturb else None
        verdict = verdict or (lambda r: evaluate(gait, r, perturbed=bool(perturb)))
        res, out, path, _ = recorded_run(gait, n, verdict, record=os.path.join(out_dir, f"demo-{base}.mcap"),
                                         rerun=f"save:{rrd}" if rrd else "none", pushes=pushes,
                                         initial_theta_dot=wd0, command="walkover demo", contact=contact, mu=MU)
        story.runs[base] = (res, out, path, rrd)

    physics("beta45-J1", story.gaits["beta45-J1"], steps)
    physics("beta45-J2", story.gaits["beta45-J2"], steps)
    physics("beta45-J2-paper-relabel", story.gaits["beta45-J2-paper-relabel"], 3, perturb=0.0)
    g1 = story.gaits["beta45-J1"]
    story.push = paper_push(g1)
    physics("beta45-J1", g1, max(12, steps - 4), pushes=[story.push], perturb=0.0,
            verdict=lambda r: {**evaluate(g1, r, perturbed=False), **recovery(g1, r, story.push)})
    physics("beta45-J1-uphill2", story.gaits["beta45-J1-uphill2"], steps)
    physics("pin-free", story.gaits["pin-free"], max(8, steps // 2), contact="friction")
    physics("beta45-J1", g1, 3, contact="friction")
    for robot in bipeds:
        tick(f"synthesizing the {robot} {'compass' if robot == 'acrobot' else 'walking'} gait and walking it in MuJoCo "
             f"({max(12, steps // 2)} steps)")
        story.bipeds[robot] = _biped(robot, out_dir, max(12, steps // 2))
    return story


def _biped(robot: str, out_dir: str, steps: int) -> tuple:
    """A planar biped (Section X): its default gait, synthesized, walked from +15 % off its cycle, recorded."""
    from walkover.gait.biped import BipedGait
    from walkover.synthesis.biped import default_spec, synthesize_biped
    from walkover.validation.evaluate import evaluate_biped
    from walkover.workflows.experiments import recorded_biped_walk

    path = os.path.join(out_dir, f"demo-{robot}.json")
    synthesize_biped(robot, default_spec(robot)).save(path)
    gait = BipedGait.load(path)
    mcap = os.path.join(out_dir, f"demo-{robot}.mcap")
    run, out, _ = recorded_biped_walk(gait, steps, lambda r: evaluate_biped(gait, r, steps), record=mcap,
                                      start_scale=1.15, command="walkover demo")
    return gait, run, out, mcap


def make_figures(story: Story, folder: str) -> list[str]:
    g1, g2 = story.gaits["beta45-J1"], story.gaits["beta45-J2"]
    run1 = story.runs["beta45-J1"][0]
    paths = [
        F.save(F.vhc_curves({"J1 + $J_{reg}$ (path length)": g1, "J2 + $J_{reg}$ (eigenvalue)": g2},
                            r"Fig. 6: VHCs at $\beta = \pi/4$"), folder, "fig6_vhc_beta45.png"),
        F.save(F.ground_force(run1, g1, cycle_profile(g1)), folder, "fig7_grf.png"),
        F.save(F.strobe(g1), folder, "fig8_strobe.png"),
        F.save(F.phase_portrait(run1, g1), folder, "fig9_phase_portrait.png"),
        F.save(F.disturbance(story.runs["beta45-J1-push"][0], story.push), folder, "fig10_disturbance.png"),
        F.save(F.vhc_curves(story.aperture_gaits, "Fig. 11: J1 VHCs for several apertures"), folder,
               "fig11_vhc_apertures.png"),
        F.save(F.vhc_curves({"2 deg uphill, J1": story.gaits["beta45-J1-uphill2"]},
                            r"Fig. 12: VHC on a 2° uphill slope, $\beta = \pi/4$"), folder, "fig12_vhc_uphill.png"),
        F.save(F.admissible_map(Params()), folder, "prop2_admissible_tangents.png"),
        F.save(F.paper_claims({"J1": g1, "J2": g2}, {k: story.runs[f"beta45-{k}"][1]["measured"]["eigenvalue"]
                                                     for k in ("J1", "J2")},
                              {"J1": g1, "J2": g2, **story.aperture_gaits}, story.runs["beta45-J1-push"][0], story.push, g1),
               folder, "paper_claims.png"),
        F.save(F.frictional_walk(story.runs["pin-free-friction"][0], story.gaits["pin-free"],
                                 cycle_profile(story.gaits["pin-free"]), MU), folder, "pin_free_friction.png"),
    ]
    paths += [F.save(F.biped_walk(gait, run), folder, BIPED_FIGURES[robot]) for robot, (gait, run, _, _) in story.bipeds.items()]
    return paths


def summary_rows(story: Story) -> list[dict]:
    rows = []
    for name, (res, out, path, rrd) in story.runs.items():
        p, m = out["predicted"], out["measured"]
        rows.append({"case": name, "steps": res.steps_completed, "fell": res.fell,
                     "theta_dot_b": (p["theta_dot_b"], m["theta_dot_b"]), "eigenvalue": (p["eigenvalue"], m["eigenvalue"]),
                     "period": (p["period"], m["period"]), "min_normal": out["grf"]["min_normal"],
                     "passed": out["passed"], "failed": [c["name"] for c in out["checks"] if not c["passed"]],
                     "recovered": out.get("recovered"), "mcap": path, "rrd": rrd, "fall_reason": res.fall_reason})
    return rows


def run_demo(out_dir: str = "recordings", quick: bool = False) -> int:
    t0 = time.perf_counter()
    story = collect(out_dir, steps=8 if quick else 20)
    _say(f"[figures] writing {os.path.join(out_dir, 'figures')}/")
    figs = make_figures(story, os.path.join(out_dir, "figures"))
    rows = summary_rows(story)
    print("\nSynthesis (each gait re-checked from its file: G.A-G.C)")
    print(f"{'gait':26s} {'tangent':>8s} {'delta':>7s} {'eigen':>7s} {'solve s':>8s}  checks")
    for name, g in story.gaits.items():
        ok = check_gait(g).passed
        print(f"{name:26s} {g.tangent_deg:8.2f} {g.delta:7.4f} {g.eigenvalue:7.4f} {g.solver['solve_seconds']:8.3f}  "
              f"{'pass' if ok else 'FAIL'}")
    print(f"\nPhysics (MuJoCo, VHC controller; pinned foot, or -friction: point feet on mu = {MU}, no pin): "
          "predicted / measured")
    print(f"{'run':28s} {'steps':>5s} {'theta_dot_b':>17s} {'eigenvalue':>15s} {'period (s)':>15s} {'min Fn':>8s}  verdict")

    def pair(x, fmt):
        a, b = x
        fb = "   nan" if b != b else format(b, fmt)
        return f"{format(a, fmt)}/{fb}"

    expected_ok = True
    for r in rows:
        if r["case"].endswith("paper-relabel"):
            caught = any(n.startswith("hybrid invariance") for n in r["failed"])
            verdict = "caught: hybrid invariance fails in physics" if caught else "NOT caught"
            expected_ok &= caught
        elif r["case"] == "beta45-J1-friction":
            caught = r["fell"] and r["fall_reason"].startswith("stance foot")
            verdict = f"caught: {r['fall_reason']}" if caught else "NOT caught"
            expected_ok &= caught
        elif r["case"].endswith("-push"):
            verdict = f"recovered: {r['recovered']}"
            expected_ok &= bool(r["recovered"])
        else:
            verdict = "all checks pass" if r["passed"] else "FAILED: " + "; ".join(r["failed"])
            expected_ok &= r["passed"]
        print(f"{r['case']:28s} {r['steps']:5d} {pair(r['theta_dot_b'], '8.4f'):>17s} {pair(r['eigenvalue'], '7.4f'):>15s} "
              f"{pair(r['period'], '7.4f'):>15s} {r['min_normal']:8.2f}  {verdict}")
    for robot, (bg, brun, bout, _) in story.bipeds.items():
        bm = bout["measured"]
        bverdict = "all checks pass" if bout["passed"] else "FAILED: " + "; ".join(
            c["name"] for c in bout["checks"] if not c["passed"])
        expected_ok &= bout["passed"]
        print(f"{robot + ' (biped, pinned)':28s} {brun.steps_completed:5d} "
              f"{pair((bg.theta_dot_b, bm['theta_dot_b']), '8.4f'):>17s} {pair((bg.eigenvalue, bm['eigenvalue']), '7.4f'):>15s} "
              f"{pair((bg.period, bm['period']), '7.4f'):>15s} {bm['min_normal_force']:8.2f}  {bverdict}")
    print("\nRecordings (open a .rrd with `rerun FILE.rrd`, an .mcap with `rerun FILE.mcap`, Foxglove, or "
          "`walkover replay FILE.mcap --save OUT.rrd`):")
    for r in rows:
        print(f"  {r['mcap']}" + (f"   {r['rrd']}" if r["rrd"] else ""))
    for _, _, _, bmcap in story.bipeds.values():
        print(f"  {bmcap}")
    print("Figures:")
    for f in figs:
        print(f"  {f}")
    print(f"\ndemo finished in {time.perf_counter() - t0:.0f} s: " +
          ("every outcome as expected" if expected_ok else "SOME OUTCOMES UNEXPECTED"))
    return 0 if expected_ok else 1


def run_figures(out_dir: str) -> int:
    story = collect(os.path.join(out_dir, "runs"), steps=20, rerun=False, bipeds=tuple(BIPED_FIGURES))
    for f in make_figures(story, out_dir):
        print(f)
    return 0
