"""The paper's figures, regenerated from real gaits and runs (PNG and PDF, headless).

Every function takes the data it plots (gaits, RunResults) and returns the matplotlib Figure, so
a test can check that the plotted arrays are the run's.
"""
from __future__ import annotations

import math
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.patches as mpatches  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from walkover.theory.vcg import admissible_tangents  # noqa: E402

PI = math.pi
# one style for every figure, sized for a two-column paper (7.16 in wide, 8 pt text)
STYLE = {"font.size": 8, "axes.titlesize": 8, "axes.labelsize": 8, "legend.fontsize": 7, "xtick.labelsize": 7,
         "ytick.labelsize": 7, "legend.framealpha": 0.9, "axes.grid": True, "grid.alpha": 0.25, "lines.linewidth": 1.2}
plt.rcParams.update(STYLE)
COST_COLORS = {"J1": "#c0392b", "J2": "#2c5fb8"}  # the paper's Fig. 6: J1 red, J2 blue


def _config_plane(ax, model=None):
    """S+, S-, the safe set W and (if a model is given) where the swing foot is below the ground."""
    q1 = np.linspace(0, PI, 200)
    ax.fill_between(q1, -2 * q1, 2 * PI - 2 * q1, color="#e8f0e8", label="safe set $W$ (4)")
    ax.plot(q1[q1 <= PI / 2], -2 * q1[q1 <= PI / 2], color="#8e44ad", lw=2, label="$S^-$ (1)")
    ax.plot(q1[q1 >= PI / 2], 2 * PI - 2 * q1[q1 >= PI / 2], color="#27ae60", lw=2, label="$S^+$ (2)")
    if model is not None:
        g1, g2 = np.meshgrid(np.linspace(0, PI, 121), np.linspace(-2 * PI, 2 * PI, 241))
        inside = (g2 >= -2 * g1) & (g2 <= 2 * PI - 2 * g1)
        below = (np.sin(g1) + np.sin(g1 + g2) < 0) & inside
        ax.contourf(g1, g2, below.astype(float), levels=[0.5, 1.5], colors="none", hatches=["///"])
        ax.add_patch(mpatches.Rectangle((0, 0), 0, 0, facecolor="none", edgecolor="grey", hatch="///",
                                        label="swing foot below ground (in $W$)"))
    ax.set_xlim(0, PI)
    ax.set_ylim(-2 * PI, 2 * PI)
    ax.set_xlabel("$q_1$ (rad)")
    ax.set_ylabel("$q_2$ (rad)")


def vhc_curves(gaits: dict, title: str):
    """Figs. 6, 11, 12: VHC curves sigma(theta) with S+, S- and W."""
    fig, ax = plt.subplots(figsize=(3.5, 4.6))
    first = next(iter(gaits.values()))
    _config_plane(ax, first.model)
    for n, (label, g) in enumerate(gaits.items()):
        th = np.linspace(0, g.theta_b, 600)
        q = g.curve.sigma(th)
        color = next((c for cost, c in COST_COLORS.items() if label.startswith(cost)), None)
        ax.plot(q[:, 0], q[:, 1], lw=2, label=label, color=color)
        ax.plot(*g.q[0], "o", color="k", ms=4, label="$q^+$ (start)" if n == 0 else None)
        ax.plot(*g.q[-1], "s", color="k", ms=4, label="$q^-$ (impact)" if n == 0 else None)
    ax.set_title(title)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, borderaxespad=0)
    fig.tight_layout()
    return fig


def _ground_view(ax, title: str, xlabel: str, legend_y: float) -> None:
    """A walker's configurations drawn to scale over the ground line, the paths' legend below."""
    ax.axhline(0, color="grey", lw=1)
    ax.set_aspect("equal")
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("height (m)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, legend_y), ncol=2, borderaxespad=0)


def strobe(gait, n: int = 13):
    """Fig. 8: configurations along the VHC; stance leg blue, swing leg black, hip and foot paths red."""
    fig, ax = plt.subplots(figsize=(3.5, 3.6))  # equal aspect: a single column fits the walkover's loop
    model = gait.model
    th = np.linspace(0, gait.theta_b, 400)
    q = gait.curve.sigma(th)
    hips = np.array([model.hip(x) for x in q])
    feet = np.array([model.swing_foot(x) for x in q])
    ax.plot(hips[:, 0], hips[:, 1], color="#c0392b", lw=1.5, label="hip path")
    ax.plot(feet[:, 0], feet[:, 1], color="#e67e22", lw=1.5, label="swing-foot path")
    for x in gait.curve.sigma(np.linspace(0, gait.theta_b, n)):
        h, f = model.hip(x), model.swing_foot(x)
        ax.plot([0, h[0]], [0, h[1]], color="#2c5fb8", lw=1.2)
        ax.plot([h[0], f[0]], [h[1], f[1]], color="k", lw=1.0, alpha=0.8)
    _ground_view(ax, f"Fig. 8: configurations along the VHC ({gait.name})", "$x$ along the ground (m)", -0.2)
    fig.tight_layout()
    fig.hips, fig.feet = hips, feet
    return fig


def phase_portrait(result, gait, title="Fig. 9: phase portrait, measured in MuJoCo"):
    """Fig. 9: (theta, theta_dot) per step from a run, impacts as dashed jumps."""
    fig, ax = plt.subplots(figsize=(3.5, 2.6))
    bounds = [0.0] + [i.time for i in result.impacts] + [np.inf]
    steps = max(1, len(bounds) - 2)
    prev = None
    for k in range(len(bounds) - 1):
        sel = (result.t >= bounds[k]) & (result.t < bounds[k + 1])
        if not sel.any():
            continue
        th, w = result.theta[sel], result.theta_dot[sel]
        ax.plot(th, w, lw=1.2, color=plt.cm.viridis(k / steps))
        if prev is not None:
            ax.plot([prev[0], th[0]], [prev[1], w[0]], "--", color="grey", lw=0.8)
        prev = (th[-1], w[-1])
    ax.axhline(gait.theta_dot_b, color="#c0392b", lw=0.8, ls=":", label=r"predicted $\dot\theta_b^*$")
    ax.set_xlabel(r"$\theta$ (rad)")
    ax.set_ylabel(r"$\dot\theta$ (rad/s)")
    ax.set_title(title)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.22), borderaxespad=0)  # below: the branches fill the axes
    sm = plt.cm.ScalarMappable(cmap="viridis", norm=plt.Normalize(1, steps + 1))
    fig.colorbar(sm, ax=ax, label="step")
    fig.tight_layout()
    return fig


def ground_force(result, gait, profile=None):
    """Fig. 7: normal force on the stance foot over the steps; below zero a real foot lifts."""
    fig, ax = plt.subplots(figsize=(7.16, 2.6))
    ax.plot(result.t, result.grf[:, 1], lw=1, label="MuJoCo pin force, normal")
    if profile is not None and result.impacts:
        starts = [0.0] + [i.time for i in result.impacts[:-1]]
        for n, t0 in enumerate(starts):  # the limit cycle's force, laid on every step
            ax.plot(t0 + profile.time, profile.grf[:, 1], "--", color="#c0392b", lw=0.8,
                    label="reduced model on the limit cycle,\nfrom each step's start" if n == 0 else None)
    ax.axhline(0, color="k", lw=0.8)
    ax.axhline(gait.model.weight, color="grey", lw=0.8, ls=":", label="robot weight")
    for i in result.impacts:
        ax.axvline(i.time, color="grey", lw=0.4, alpha=0.5)
    ax.set_xlabel("$t$ (s)")
    ax.set_ylabel("normal force $F_n$ (N)")
    ax.set_title("Fig. 7: vertical ground reaction force (negative: the foot would lift)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    fig.tight_layout()
    return fig


def frictional_walk(result, gait, profile, mu: float):
    """Walking on MuJoCo's frictional contact, no pin: normal force and |Ft|/Fn against the reduced model."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.16, 4.4), sharex=True)
    fn = result.grf[:, 1]
    ratio = np.where(fn > 0, np.abs(result.grf[:, 0]) / np.maximum(fn, 1e-12), np.nan)
    a1.plot(result.t, fn, lw=1, label="MuJoCo contact force, normal")
    a2.plot(result.t, ratio, lw=1, label=r"MuJoCo contact $|F_t|/F_n$")
    if result.impacts:
        t0 = result.impacts[-2].time if len(result.impacts) > 1 else 0.0
        pr = profile.grf
        a1.plot(t0 + profile.time, pr[:, 1], "--", color="#c0392b", lw=1, label="reduced model on the cycle")
        a2.plot(t0 + profile.time, np.abs(pr[:, 0]) / pr[:, 1], "--", color="#c0392b", lw=1,
                label="reduced model on the cycle")
    a1.axhline(0, color="k", lw=0.8)
    a1.axhline(gait.model.weight, color="grey", lw=0.8, ls=":", label="robot weight")
    a2.axhline(mu, color="k", lw=0.8, ls=":", label=rf"friction coefficient $\mu$ = {mu:g}")
    for a in (a1, a2):
        for i in result.impacts:
            a.axvline(i.time, color="grey", lw=0.4, alpha=0.5)
        a.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)  # beside: the traces fill the axes
    top = 3 * gait.model.weight
    if np.nanmax(fn) > top:  # a slipping foot's transient would flatten the walk into a line
        a1.set_ylim(min(-1.0, float(np.nanmin(fn)) - 1.0), top)
        a1.text(1.01, 0.0, f"clipped at {top:.1f} N\n(peak {np.nanmax(fn):.1f} N)", transform=a1.transAxes, va="bottom")
    a1.set_ylabel("normal force $F_n$ (N)")
    a2.set_ylabel("$|F_t| / F_n$")
    a2.set_ylim(0, 1.2 * mu)
    a2.set_xlabel("$t$ (s)")
    slip = max((i.foot_drift for i in result.impacts), default=float("nan"))
    a1.set_title(f"{gait.name} on frictional contact, no pin: {result.steps_completed} steps, stance-foot slip "
                 f"<= {slip * 1e3:.2f} mm/step")
    fig.tight_layout()
    return fig


def disturbance(result, push):
    """Fig. 10: state on the constraint manifold before/after the push, and the VHC error h(t)."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(3.5, 4.6))
    before, after = result.t < push.start, result.t >= push.start + push.duration
    during = ~before & ~after
    for sel, c, lab in ((after, "#2c5fb8", "after the push"), (before, "#c0392b", "before the push"),
                        (during, "#e67e22", "during the push")):
        a1.plot(result.theta[sel], result.theta_dot[sel], ".", ms=2.0, color=c, label=lab)
    if after.any():
        i = np.flatnonzero(after)[np.argmin(result.theta_dot[after])]
        a1.plot(result.theta[i], result.theta_dot[i], "*", ms=7, color="k",
                label=rf"near halt: $\dot\theta$ = {result.theta_dot[i]:.2f} rad/s")
    a1.set_xlabel(r"$\theta$ (rad)")
    a1.set_ylabel(r"$\dot\theta$ (rad/s)")
    handles = [Line2D([], [], ls="", marker="o", ms=4, color=c, label=lab)
               for c, lab in (("#c0392b", "before the push"), ("#e67e22", "during the push"), ("#2c5fb8", "after the push"))]
    handles += [h for h in a1.get_legend_handles_labels()[0] if h.get_marker() == "*"]
    a1.legend(handles=handles, loc="upper center")
    a1.set_title(f"Fig. 10: push {push.force[0]:.2f} N for {push.duration:.2f} s at $t$ = {push.start:.2f} s")
    a2.plot(result.t, result.h, lw=1)
    a2.axvspan(push.start, push.start + push.duration, color="#e67e22", alpha=0.2, label="push")
    a2.set_xlabel("$t$ (s)")
    a2.set_ylabel("constraint error $h(q)$")
    a2.legend(loc="upper right")
    fig.tight_layout()
    return fig


def paper_claims(fig6: dict, measured: dict, grf_gaits: dict, push_run, push, push_gait):
    """The paper's qualitative claims laid on our gaits and runs, each panel saying whether it holds here.

    (a) Fig. 6: the J1 and J2 curves both give stable limit cycles (eigenvalue below 1), predicted and
    measured in MuJoCo; (b) Section IX: with no force requirement the normal force turns negative
    somewhere in the step; (c) Fig. 10: after the push the robot comes close to a halt, then converges.
    `fig6`: label -> gait; `measured`: label -> measured eigenvalue; `grf_gaits`: label -> gait.
    """
    from walkover.theory.cycle import cycle_profile

    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(7.16, 3.3))
    claims = {}
    _config_plane(a1)
    stable = []
    for label, g in fig6.items():
        q = g.curve.sigma(np.linspace(0, g.theta_b, 600))
        lam = measured.get(label, math.nan)
        stable.append(g.eigenvalue < 1 and lam < 1)
        a1.plot(q[:, 0], q[:, 1], lw=1.6, color=next((c for k, c in COST_COLORS.items() if label.startswith(k)), None),
                label=rf"{label}: $\delta^2$ {g.eigenvalue:.3f}, MuJoCo {lam:.3f}")
    claims["stable"] = all(stable)
    a1.set_title("(a) Fig. 6: J1, J2 both stable\n" + _verdict(claims["stable"]))
    a1.legend(loc="upper center", bbox_to_anchor=(0.5, -0.3), fontsize=6, borderaxespad=0)
    lifts = {}
    others = [k for k in grf_gaits if k not in COST_COLORS]
    for label, g in grf_gaits.items():
        pr = cycle_profile(g, n=800)
        phase = pr.time / pr.time[-1]
        color = COST_COLORS.get(label) or plt.cm.viridis(0.15 + 0.7 * others.index(label) / max(1, len(others) - 1))
        a2.plot(phase, pr.grf[:, 1] / g.model.weight, lw=1, label=label, color=color)
        lifts[label] = float(pr.grf[:, 1].min())
    a2.axhline(0, color="k", lw=0.8)
    a2.set_ylim(-3, 3)  # the force peaks at many weights just before impact; the sign is what matters here
    a2.axhspan(-3, 0, color="#c0392b", alpha=0.08)
    claims["normal_force_negative"] = all(v < 0 for v in lifts.values())
    claims["min_normal"] = lifts
    a2.set_xlabel("fraction of the step (time)")
    a2.set_ylabel("$F_n$ / weight on the limit cycle")
    a2.set_title("(b) Sec. IX: no force budget, $F_n < 0$\n"
                 f"in {sum(v < 0 for v in lifts.values())} of {len(lifts)} gaits: " + _verdict(claims["normal_force_negative"]))
    a2.legend(loc="upper center", bbox_to_anchor=(0.5, -0.3), ncol=2, fontsize=6, borderaxespad=0)
    r = push_run
    end = push.start + push.duration
    a3.plot(r.t, r.theta_dot, lw=0.8, color="#2c5fb8")
    a3.axvspan(push.start, end, color="#e67e22", alpha=0.25, label="push")
    after = r.t >= end
    i = np.flatnonzero(after)[np.argmin(r.theta_dot[after])] if after.any() else None
    w_min = float(r.theta_dot[i]) if i is not None else math.nan
    last = abs(r.impacts[-1].theta_dot_minus - push_gait.theta_dot_b) / push_gait.theta_dot_b if r.impacts else math.nan
    slowest = float(cycle_profile(push_gait, n=800).theta_dot.min())  # the cycle's own slowest moment
    claims.update(halt_theta_dot=w_min, cycle_slowest_theta_dot=slowest, final_relative_error=last,
                  halt=bool(w_min < 0.5 * slowest and last < 0.01 and not r.fell))
    if i is not None:
        a3.plot(r.t[i], w_min, "*", ms=8, color="k", label=rf"near halt: $\dot\theta$ = {w_min:.2f} rad/s")
    a3.axhline(slowest, color="grey", lw=0.8, ls=":", label=rf"slowest on the cycle: {slowest:.2f} rad/s")
    a3.set_xlabel("$t$ (s)")
    a3.set_ylabel(r"$\dot\theta$ (rad/s)")
    a3.set_title("(c) Fig. 10: near halt after the push,\nthen converges: " + _verdict(claims["halt"]))
    a3.plot([], [], ls="", label=f"last impact: {last:.1e} (relative)\nfrom the fixed point")
    a3.legend(loc="upper center", bbox_to_anchor=(0.5, -0.3), fontsize=6, borderaxespad=0)
    fig.tight_layout()
    fig.claims = claims
    return fig


def _verdict(ok: bool) -> str:
    return "holds here" if ok else "does NOT hold here"


def admissible_map(params, betas_deg=None):
    """Proposition 2 over beta: admissible tangent angles, coloured by the eigenvalue delta^2."""
    betas_deg = np.arange(5, 176, 5) if betas_deg is None else np.asarray(betas_deg)
    fig, axes = plt.subplots(1, 2, figsize=(7.16, 3.0), sharey=True)
    data = {}
    for ax, relabel in zip(axes, ("physical", "paper")):
        xs, ys, cs = [], [], []
        for b in betas_deg:
            A = admissible_tangents(params, math.radians(b), relabel, n=720)
            phi = np.degrees(A.phi[A.admissible])
            xs += [b] * len(phi)
            ys += list(phi)
            cs += list(A.delta[A.admissible] ** 2)
        cs_arr = np.array(cs)
        sc = ax.scatter(xs, ys, c=np.clip(cs_arr, 0, 1.5), s=4, cmap="viridis", vmin=0, vmax=1.5)
        ax.set_title(rf"{relabel} relabelling: admissible $t(\theta_b)$")
        ax.set_xlabel(r"aperture $\beta$ (deg)")
        data[relabel] = (np.array(xs), np.array(ys), cs_arr)
    axes[0].set_ylabel("tangent angle (deg from $+q_1$)")
    fig.colorbar(sc, ax=axes, label=r"eigenvalue $\delta^2$ (clipped at 1.5; stable below 1)")
    fig.data = data
    return fig


def biped_walk(gait, run, n: int = 9):
    """A planar biped's gait and its walk in MuJoCo: configurations along the VHC (MuJoCo's capsules, the hip and
    swing-foot paths), theta_dot at every impact against the predicted fixed point, and the joints against time."""
    from walkover.recording.biped_geometry import capsules, kinematics

    fig, (ax, bx, cx) = plt.subplots(1, 3, figsize=(7.16, 2.6), gridspec_kw={"width_ratios": [1.1, 1, 1.3]})
    q = np.asarray(gait.q)
    k = np.linspace(0, len(q) - 1, 200).round().astype(int)
    _, hips, feet = kinematics(gait.robot, np.zeros((len(k), 2)), q[k])
    ax.plot(hips[:, 0], hips[:, 1], color="#c0392b", lw=1.2, label="hip path")
    ax.plot(feet[:, 0], feet[:, 1], color="#e67e22", lw=1.2, label="swing-foot path")
    snaps = np.linspace(0, len(q) - 1, n).round().astype(int)
    segs, _, _ = kinematics(gait.robot, np.zeros((n, 2)), q[snaps])
    colors = np.array(capsules(gait.robot)[2]) / 255.0
    for i, pose in enumerate(segs):
        for seg, c in zip(pose, colors):
            ax.plot(seg[:, 0], seg[:, 1], color=c, lw=1.0, alpha=0.35 + 0.65 * i / max(1, n - 1))
    _ground_view(ax, f"configurations along the VHC ({gait.robot})", "$x$ (m)", -0.25)
    w = np.array([i.theta_dot_minus for i in run.impacts])
    bx.plot(np.arange(1, len(w) + 1), w, "o-", color="#2c5fb8", ms=3, lw=1, label="measured (MuJoCo)")
    bx.axhline(gait.theta_dot_b, color="#c0392b", ls=":", lw=1, label=r"predicted $\dot\theta_b^*$")
    bx.set_xlabel("step")
    bx.set_ylabel(r"$\dot\theta$ at impact (rad/s)")
    bx.set_title("convergence to the predicted cycle")
    bx.legend(loc="upper right")
    t, qs = np.asarray(run.t), np.asarray(run.q)
    for j in range(qs.shape[1]):
        cx.plot(t, qs[:, j], lw=0.9, label=f"$q_{j + 1}$")
    for imp in run.impacts:
        cx.axvline(imp.time, color="grey", lw=0.4, alpha=0.5)
    cx.set_xlabel("time (s)")
    cx.set_ylabel("joint angle (rad)")
    cx.set_title("the walk: joints, impacts (grey)")
    cx.legend(loc="upper center", bbox_to_anchor=(0.5, -0.25), ncol=min(5, qs.shape[1]), borderaxespad=0)
    fig.tight_layout()
    fig.hips, fig.feet, fig.theta_dot_impacts, fig.t, fig.q = hips, feet, w, t, qs
    return fig


PNG_DPI = 200


def save(fig, folder: str, name: str) -> str:
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, name)
    # one layout pass, at the PNG's resolution, finds the tight box for both files (bbox_inches="tight" would lay
    # out each file twice)
    dpi, fig.dpi = fig.dpi, PNG_DPI
    fig.draw_without_rendering()
    box = fig.get_tightbbox(fig.canvas.get_renderer()).padded(plt.rcParams["savefig.pad_inches"])
    fig.dpi = dpi
    fig.savefig(path, dpi=PNG_DPI, bbox_inches=box)
    fig.savefig(os.path.splitext(path)[0] + ".pdf", bbox_inches=box)  # vector, for the paper
    plt.close(fig)
    return path
