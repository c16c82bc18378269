"""rerun review of a run, live or replayed from its MCAP: the robot, plots, phase portrait, events.

One logger serves both: `Review.samples()` takes arrays (a whole recording, or a step's worth of
samples while a run goes) and sends them in bulk with `send_columns`. Sinks: save:PATH.rrd,
serve (rerun's gRPC server and web viewer, on loopback unless bound elsewhere), connect:URL, none.
"""
from __future__ import annotations

import atexit
import bisect
import contextlib
import ipaddress
import math
import os
import re
import signal
import socket
import subprocess
import sys
import time

import numpy as np

from walkover.common.lazy import lazy_import
from walkover.common.values import BadValue
from walkover.physics.values import SAMPLE_FIELDS

# rerun takes 0.6 s to import: a run whose review is off (--rerun none, the default) never loads it
rr = lazy_import("rerun")

SINK_HELP = "save:PATH.rrd | serve | connect:URL | none"
PHASE_Y = 0.25  # the phase view draws theta_dot / 4 up, so a cycle (theta ~ 2 rad, theta_dot ~ 8 rad/s) fills it
LEG_COLORS = ([70, 140, 255], [255, 150, 40])  # stance leg blue, swing leg orange: both clear on a dark background
RUN_COLORS = ({"branch": [255, 150, 40], "predicted": [255, 215, 160]},  # two runs compared: first orange, second blue
              {"branch": [90, 150, 255], "predicted": [185, 210, 255]})
CONNECT_URL = re.compile(r"rerun\+https?://[A-Za-z0-9.\-]+(:\d{1,5})?(/proxy)?|rerun\+https?://\[[0-9a-fA-F:]+\](:\d{1,5})?(/proxy)?")
LOOPBACK = "127.0.0.1"
GRPC_PORT, WEB_PORT = 9876, 9090
PLOTS = {
    "plots/q": ("q1", "q2"),
    "plots/theta_dot": ("theta_dot",),
    "plots/h": ("h",),
    "plots/grf": ("grf_normal", "grf_tangential", "zero"),
    "plots/friction_ratio": ("friction_ratio",),
    "plots/tau": ("tau",),
}


class SinkError(BadValue):
    """A --rerun sink that cannot be used (the message says which forms are accepted)."""


def _listening(port: int, host: str) -> bool:
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as s:
        s.settimeout(0.2)
        return s.connect_ex((host, port)) == 0


def serve(bind: str = LOOPBACK) -> subprocess.Popen:
    """rerun's own server (gRPC on 9876, web viewer on 9090) bound to `bind`; the SDK's serve_grpc has no bind
    address and listens on every interface, so walkover starts the server itself."""
    try:
        ipaddress.ip_address(bind)
    except ValueError:
        raise SinkError(f"--bind {bind!r} is not an IP address (e.g. 127.0.0.1, or 0.0.0.0 for every interface)") \
            from None
    if not ipaddress.ip_address(bind).is_loopback:
        print(f"warning: the rerun review listens on {bind}: anyone who can reach this machine on ports "
              f"{GRPC_PORT} and {WEB_PORT} can watch it", file=sys.stderr, flush=True)
    probe = LOOPBACK if bind in ("0.0.0.0", "::") else bind
    if _listening(GRPC_PORT, probe) or _listening(WEB_PORT, probe):
        raise SinkError(f"port {GRPC_PORT} or {WEB_PORT} is already in use (another rerun server?); stop it first")
    proc = subprocess.Popen([sys.executable, "-m", "rerun", "--serve-web", "--bind", bind, "--port", str(GRPC_PORT),
                             "--web-viewer-port", str(WEB_PORT)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**os.environ, "RERUN_ANALYTICS": "false"},
                            start_new_session=True)  # Ctrl-C reaches walkover, which flushes, then stops it
    deadline = time.monotonic() + 30.0
    while not (_listening(GRPC_PORT, probe) and _listening(WEB_PORT, probe)):
        if proc.poll() is not None or time.monotonic() > deadline:
            os.killpg(proc.pid, signal.SIGKILL)
            raise SinkError(f"the rerun server did not start on {bind}:{GRPC_PORT} (exit {proc.poll()})")
        time.sleep(0.1)
    return proc


def parse_sink(text: str | None) -> tuple[str, str]:
    text = text or "none"
    if text in ("none", "serve"):
        return text, ""
    kind, _, arg = text.partition(":")
    if kind == "save" and arg.endswith(".rrd"):
        return kind, arg
    if kind == "connect" and arg:
        url = text[len("connect:"):]
        if not CONNECT_URL.fullmatch(url):
            raise SinkError(f"--rerun connect:{url}: the URL must look like rerun+http://HOST:PORT/proxy "
                            "(what 'rerun' prints when it starts)")
        return kind, url
    raise SinkError(f"--rerun '{text}' must be one of {SINK_HELP} (save needs a .rrd path)")


def _plot_views(roots=("",)):
    """The time plots, each holding the same quantity of every run given (one run, or two side by side)."""
    rrb = rr.blueprint

    def contents(entity):
        return [f"{_join(r, entity)}/**" for r in roots]

    return [rrb.TimeSeriesView(name=title, origin="/", contents=contents(entity), **extra)
            for entity, title, extra in (
                ("plots/q", "q1, q2 (rad)", {}),
                ("plots/theta_dot", "theta_dot (rad/s)", {}),
                ("plots/h", "constraint error h (rad)", {}),
                ("plots/grf", "stance-foot force Fn, Ft (N), zero line", {}),
                # Fn -> 0+ at lift-off sends the ratio far above any mu: the axis shows the range that matters
                ("plots/friction_ratio", "|Ft|/Fn with the friction limit mu (undefined where Fn <= 0: left out)",
                 {"axis_y": rrb.ScalarAxis(range=(0.0, 2.0))}),
                ("plots/tau", "hip torque (N m) and pushes (N)", {}))]


def blueprint(roots=("",), labels=None) -> rr.blueprint.Blueprint:
    """The review of one run, or (two roots) two runs side by side: robots and phase portraits per run,
    every time plot overlaying both, one event log each."""
    rrb = rr.blueprint
    prefix = [f"{lab}: " for lab in labels] if labels else [""] * len(roots)
    robots = [rrb.Spatial2DView(name=f"{pre}robot, following the hip (red: hip path, green: swing foot, yellow: impacts)",
                                origin=_join(r, "robot"),
                                visual_bounds=rrb.VisualBounds2D(x_range=[-2.2, 2.2], y_range=[-2.2, 0.3]))
              for r, pre in zip(roots, prefix)]
    phases = [rrb.Spatial2DView(name=f"{pre}phase portrait, theta (rad) across, theta_dot (rad/s) up; predicted "
                                     "limit cycle, impact jumps (yellow)",
                                origin=_join(r, "phase"),
                                visual_bounds=rrb.VisualBounds2D(x_range=[-0.3, 2.2], y_range=[-2.4, 0.25]))
              for r, pre in zip(roots, prefix)]
    logs = [rrb.TextLogView(name=f"{pre}events", origin=_join(r, "events")) for r, pre in zip(roots, prefix)]
    if len(roots) == 1:
        left = rrb.Vertical(*robots, *phases, *logs, row_shares=[3, 2, 1])
    else:
        left = rrb.Vertical(rrb.Horizontal(*robots), rrb.Horizontal(*phases), rrb.Horizontal(*logs),
                            row_shares=[3, 2, 1])
    return rrb.Blueprint(
        rrb.Horizontal(left, rrb.Vertical(*_plot_views(roots)), column_shares=[3, 2]),
        rrb.TimePanel(timeline="sim_time"),  # open on simulation time; per-step views keep the `step` timeline
        collapse_panels=True,
    )


def _join(root: str, entity: str) -> str:
    return f"{root}/{entity}" if root else entity


class Review:
    """A rerun recording stream for one run."""

    def __init__(self, sink: str, name: str, params, recording_id: str | None = None, bind: str = LOOPBACK,
                 mu: float | None = None, root: str = "", label: str | None = None, share: Review | None = None,
                 layout: rr.blueprint.Blueprint | None = None):
        """`mu`: the friction limit drawn on the |Ft|/Fn plot. `root`, `label`, `share`: one run of a
        comparison, logged under `root` into the stream of `share` (the first run's review)."""
        self.kind, self.arg = (share.kind, share.arg) if share else parse_sink(sink)
        self.enabled = self.kind != "none"
        self.params, self.mu, self.root, self.label = params, mu, root, label
        a = 0.0 if params is None else params.slope  # None: a robot without the acrobot's Params, on level ground
        self._c, self._s = math.cos(a), math.sin(a)
        self.url = None
        self._server = None
        self._last_theta = None
        self._impact_times: list[float] = []  # the step() ends so far: an event's step is how many came before it
        self.colors = RUN_COLORS[1 if share else 0] if root else {"branch": [90, 150, 255], "predicted": [230, 80, 80]}
        if share is not None:
            self.rec = share.rec
            self._static()
            return
        self.rec = rr.RecordingStream("walkover", recording_id=recording_id) if self.enabled else None
        if not self.enabled:
            return
        layout = layout or blueprint()
        if self.kind == "save":
            self.rec.save(self.arg, default_blueprint=layout)
        elif self.kind == "connect":
            try:
                self.rec.connect_grpc(self.arg, default_blueprint=layout)
            except (RuntimeError, ValueError) as e:
                raise SinkError(f"--rerun connect:{self.arg}: rerun cannot use it ({e})") from None
        elif self.kind == "serve":
            self._server = serve(bind)
            atexit.register(self.stop)  # whatever ends the process (Ctrl-C mid-replay too) ends the server
            self.url = f"rerun+http://{LOOPBACK if bind in ('0.0.0.0', '::') else bind}:{GRPC_PORT}/proxy"
            self.rec.connect_grpc(self.url, default_blueprint=layout)
            print(f"rerun: gRPC server at {self.url}; web viewer at http://{bind}:{WEB_PORT} "
                  f"(or run: rerun --connect {self.url})", file=sys.stderr, flush=True)
        self.rec.send_recording_name(name)
        self._static()

    def _e(self, entity: str) -> str:
        return _join(self.root, entity)

    # --- geometry: 2D views, x along the level world, y = -height (rerun's 2D y points down) ---
    def _world(self, x, z):
        return self._c * x - self._s * z, self._s * x + self._c * z

    def _xy(self, x, z):
        wx, wz = self._world(np.asarray(x, float), np.asarray(z, float))
        return np.column_stack([np.atleast_1d(wx), -np.atleast_1d(wz)])

    def _static(self):
        ground = rr.LineStrips2D([self._xy([-2.0, 60.0], [0.0, 0.0])], colors=[[150, 150, 150]], radii=0.01)
        self.rec.log(self._e("robot/world/ground"), ground, static=True)
        self.rec.log(self._e("robot/world/legs"), rr.LineStrips2D.from_fields(colors=list(LEG_COLORS), radii=[0.025]),
                     static=True)
        self.rec.log(self._e("robot/world/hip"), rr.Points2D.from_fields(radii=[0.05], colors=[[255, 255, 255]]), static=True)
        self.rec.log(self._e("phase/axes"), rr.LineStrips2D([[[0.0, 0.0], [2.0, 0.0]], [[0.0, 0.0], [0.0, -10.0 * PHASE_Y]]],
                                                   colors=[[120, 120, 120]], radii=0.01), static=True)
        ticks = [(x, 0.0, f"{x:g} rad") for x in (1.0, 2.0)] + [(0.0, -PHASE_Y * y, f"{y:g} rad/s") for y in (2, 4, 6, 8)]
        self.rec.log(self._e("phase/axes/ticks"), rr.Points2D([[x, y] for x, y, _ in ticks], labels=[t for *_, t in ticks],
                                                     radii=0.02, colors=[[160, 160, 160]]), static=True)
        self.rec.log(self._e("plots/grf/zero"), rr.SeriesLines(colors=[[150, 150, 150]], names=["0"]), static=True)
        if self.mu is not None and math.isfinite(self.mu):
            self.rec.log(self._e("plots/friction_ratio/mu"), rr.SeriesLines(colors=[[230, 80, 80]], names=[f"mu = {self.mu:g}"]),
                         static=True)
        if self.label:  # a comparison: every series says which run it belongs to, in the run's colour
            base = np.asarray(self.colors["branch"], float)
            for entity, names in {**PLOTS, "plots/tau": ("tau", "push_fx")}.items():
                for i, n in enumerate(x for x in names if x != "zero"):  # a run's second series: a paler shade
                    shade = (base + (255 - base) * 0.55 * i).astype(int).tolist()
                    self.rec.log(self._e(f"{entity}/{n}"), rr.SeriesLines(names=[f"{self.label}: {n}"], colors=[shade]),
                                 static=True)

    # --- data ---
    def samples(self, s: dict) -> None:
        """Arrays keyed like the MCAP Sample message plus 't' (seconds)."""
        if not self.enabled or len(s["t"]) == 0:
            return
        t = np.asarray(s["t"], float)
        idx = [rr.TimeColumn("sim_time", duration=t), rr.TimeColumn("step", sequence=np.asarray(s["step"], int))]
        cols = dict(s)
        cols["zero"] = np.zeros_like(t)
        for entity, names in PLOTS.items():
            for n in names:
                v = np.asarray(cols[n], float)
                v = np.where(np.isfinite(v), v, np.nan)
                self.rec.send_columns(self._e(f"{entity}/{n}"), indexes=idx, columns=rr.Scalars.columns(scalars=v))
        if self.mu is not None and math.isfinite(self.mu):
            self.rec.send_columns(self._e("plots/friction_ratio/mu"), indexes=idx,
                                  columns=rr.Scalars.columns(scalars=np.full(len(t), float(self.mu))))
        if "push_fx" in cols:
            self.rec.send_columns(self._e("plots/tau/push_fx"), indexes=idx,
                                  columns=rr.Scalars.columns(scalars=np.asarray(cols["push_fx"], float)))
        self._robot(s, t)

    def _robot(self, s, t):
        """Leg segments at ~60 Hz (stance foot, hip, swing foot) in the world frame, the view following the hip."""
        dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
        sel = slice(None, None, max(1, int(round((1 / 60) / max(dt, 1e-9)))))

        def world(x, z):
            return self._xy(np.asarray(x, float)[sel], np.asarray(z, float)[sel])

        ground = np.zeros_like(np.asarray(s["stance_x"], float))
        foot, hip, swing = world(s["stance_x"], ground), world(s["hip_x"], s["hip_z"]), world(s["swing_x"], s["swing_z"])
        strips = np.stack([np.stack([foot, hip], 1), np.stack([hip, swing], 1)], 1).reshape(-1, 2, 2)
        idx = [rr.TimeColumn("sim_time", duration=t[sel]), rr.TimeColumn("step", sequence=np.asarray(s["step"], int)[sel])]
        self.rec.send_columns(self._e("robot/world/legs"), indexes=idx,
                              columns=rr.LineStrips2D.columns(strips=list(strips)).partition([2] * len(hip)))
        self.rec.send_columns(self._e("robot/world/hip"), indexes=idx, columns=rr.Points2D.columns(positions=hip))
        follow = np.column_stack([-hip[:, 0], np.zeros(len(hip)), np.zeros(len(hip))])  # keep the hip mid-view
        self.rec.send_columns(self._e("robot/world"), indexes=idx, columns=rr.Transform3D.columns(translation=follow))

    def predicted_cycle(self, gait) -> None:
        """The limit cycle the theory predicts for `gait` (18), drawn in the phase portrait for comparison."""
        if not self.enabled or not math.isfinite(gait.theta_dot_b):
            return
        from walkover.theory.cycle import cycle_profile

        pr = cycle_profile(gait, n=400)
        self.rec.log(self._e("phase/predicted"), rr.LineStrips2D([np.column_stack([pr.theta, -PHASE_Y * pr.theta_dot])],
                                                        colors=[self.colors["predicted"]], radii=0.02,
                                                        labels=["predicted limit cycle"]), static=True)

    def step(self, k: int, t_end: float, s: dict) -> None:
        """A finished step: its hip and swing-foot paths and its phase-portrait branch."""
        if not self.enabled:
            return
        self._impact_times.append(float(t_end))
        if len(s["t"]) == 0:
            return
        self.rec.set_time("sim_time", duration=float(t_end))
        self.rec.set_time("step", sequence=int(k))
        hip, foot = self._xy(s["hip_x"], s["hip_z"]), self._xy(s["swing_x"], s["swing_z"])
        paths = rr.LineStrips2D([hip, foot], colors=[[230, 80, 80], [90, 200, 120]], radii=0.008)
        self.rec.log(self._e(f"robot/world/paths/step{k:03d}"), paths)
        self.rec.log(self._e(f"robot/world/impacts/step{k:03d}"), rr.Points2D([foot[-1]], colors=[[255, 230, 60]], radii=0.04,
                                                                    labels=[f"impact {k}"]))
        branch = np.column_stack([s["theta"], -PHASE_Y * np.asarray(s["theta_dot"], float)])
        self.rec.log(self._e(f"phase/steps/step{k:03d}"), rr.LineStrips2D([branch], colors=[self.colors["branch"]], radii=0.015))
        if self._last_theta is not None:
            a, b = self._last_theta, branch[0]
            self.rec.log(self._e(f"phase/jumps/step{k:03d}"), rr.LineStrips2D([[a, b]], colors=[[255, 200, 60]], radii=0.01))
        self._last_theta = branch[-1]

    def event(self, t: float, text: str, level: str = "INFO") -> None:
        """A log row at time t, on the step it happened in (the impacts before t), live or replayed."""
        if not self.enabled:
            return
        self.rec.set_time("sim_time", duration=float(t))
        # 1 us of slack: a replayed log time is the impact time rounded to MCAP's nanoseconds
        self.rec.set_time("step", sequence=bisect.bisect_right(self._impact_times, float(t) + 1e-6))
        self.rec.log(self._e("events"), rr.TextLog(text, level=level))

    def close(self) -> None:
        if self.enabled:
            self.rec.flush()
            if self.kind != "serve":
                self.rec.disconnect()

    def stop(self) -> None:
        """End a served review: the viewer server goes away with it (idempotent)."""
        if self._server is not None:
            with contextlib.suppress(Exception):
                self.rec.disconnect()
            # `python -m rerun` runs the viewer binary as its child: stop the whole session
            os.killpg(self._server.pid, signal.SIGTERM)
            self._server.wait(timeout=10)
            self._server = None


class LiveReview:
    """Runner observer that streams to a `Review` one step at a time."""

    FIELDS = (*SAMPLE_FIELDS, "push_fx")

    def __init__(self, review: Review, pushes=()):
        self.review, self.pushes = review, list(pushes)
        self._step = 0
        self._buf = {k: [] for k in self.FIELDS}

    def samples(self, block):
        t = block.columns["t"]
        for k in SAMPLE_FIELDS:
            self._buf[k].append(block.columns[k])
        push = np.zeros_like(t)
        for p in self.pushes:
            push += np.where(p.active(t), p.force[0], 0.0)
        self._buf["push_fx"].append(push)

    def flush(self, t_end: float | None = None) -> None:
        b = {k: np.concatenate(v).astype(float) if v else np.zeros(0) for k, v in self._buf.items()}
        self.review.samples(b)
        self.review.step(self._step + 1, t_end if t_end is not None else (b["t"][-1] if len(b["t"]) else 0.0), b)
        self._buf = {k: [] for k in self.FIELDS}

    def impact(self, imp):
        self.flush(imp.time)
        self._step = imp.step
        self.review.event(imp.time, f"impact {imp.step}: theta_dot- = {imp.theta_dot_minus:.4f} rad/s")

    def disturbance(self, push, active, t):
        self.review.event(t, f"push {'starts' if active else 'ends'}: {tuple(push.force)} N on the {push.body}", "WARN")

    def event(self, t, text, level="info"):
        self.review.event(t, text, {"info": "INFO", "warning": "WARN", "error": "ERROR"}[level])


def friction_limit(gait, contact: str | None, mu: float | None) -> float | None:
    """The mu a run's |Ft|/Fn answers to: the floor's in frictional contact, else the gait's friction budget."""
    if contact == "friction":
        return mu
    return gait.limits.get("friction") if gait is not None else None


def _replay_into(review: Review, recording) -> None:
    if "gait.json" in recording.attachments:
        review.predicted_cycle(recording.gait())
    s = dict(recording.samples)
    s["push_fx"] = np.zeros_like(s["t"])
    for _t, d in recording.disturbances:
        if d.active:
            s["push_fx"][(s["t"] >= d.start) & (s["t"] < d.start + d.duration)] += d.fx
    review.samples(s)
    for k, imp in enumerate(recording.impacts):
        sel = s["step"] == k
        review.step(k + 1, imp.time, {key: v[sel] for key, v in s.items()})
    for t, level, text in recording.logs:
        review.event(t, text, {1: "DEBUG", 2: "INFO", 3: "WARN", 4: "ERROR", 5: "CRITICAL"}.get(level, "INFO"))


def _recording_mu(recording) -> float | None:
    settings = recording.metadata.get("settings", {})
    gait = recording.gait() if "gait.json" in recording.attachments else None
    return friction_limit(gait, settings.get("contact", "pin"), settings.get("mu"))


def replay(recording, sink: str, bind: str = LOOPBACK, labels=None) -> Review:
    """The same review from an MCAP recording alone; given two recordings (and optionally their labels),
    one review comparing them side by side."""
    from walkover.theory.params import Params

    recordings = list(recording) if isinstance(recording, (list, tuple)) else [recording]
    names = [r.metadata.get("walkover", {}).get("gait", "replay") for r in recordings]
    if len(recordings) == 1:
        review = Review(sink, names[0], Params.from_dict(recordings[0].metadata["robot_params"]), bind=bind,
                        mu=_recording_mu(recordings[0]))
        _replay_into(review, recordings[0])
        review.close()
        return review
    labels = list(labels or (names if len(set(names)) == len(names) else [f"run {i + 1}" for i in range(len(names))]))
    roots = [f"runs/{i + 1}" for i in range(len(recordings))]
    first = None
    for rec, root, label in zip(recordings, roots, labels):
        params = Params.from_dict(rec.metadata["robot_params"])
        review = Review(sink, " vs ".join(labels), params, bind=bind, mu=_recording_mu(rec), root=root, label=label,
                        share=first, layout=blueprint(roots, labels) if first is None else None)
        _replay_into(review, rec)
        first = first or review
    first.close()
    return first
