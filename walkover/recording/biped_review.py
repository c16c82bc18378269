"""A planar biped's walk in rerun (`walkover validate BIPED.json --rerun ...`): its links in the world, each
step's hip and swing-foot paths, the joints against time, theta_dot at every impact against the predicted
fixed point, the constraint error per step, and the impacts as events. The links are MuJoCo's own capsules,
placed by its kinematics from the walk's samples, so what is drawn is the model that walked.
"""
from __future__ import annotations

import numpy as np

from walkover.recording.biped_geometry import capsules, kinematics
from walkover.recording.review import Review, _join, rr
from walkover.theory.biped import load


def biped_blueprint(roots=("",), labels=None) -> rr.blueprint.Blueprint:
    """The review of one walk, or (two roots) two walks side by side: a robot view and an event log per walk,
    every plot holding both."""
    rrb = rr.blueprint
    prefix = [f"{lab}: " for lab in labels] if labels else [""] * len(roots)
    robots = [rrb.Spatial2DView(name=f"{pre}robot, following the hip (red: hip path, green: swing foot, yellow: impacts)",
                                origin=_join(r, "robot"),
                                visual_bounds=rrb.VisualBounds2D(x_range=[-1.6, 1.6], y_range=[-1.6, 0.2]))
              for r, pre in zip(roots, prefix)]
    logs = [rrb.TextLogView(name=f"{pre}events", origin=_join(r, "events")) for r, pre in zip(roots, prefix)]
    plots = rrb.Vertical(*[rrb.TimeSeriesView(name=title, origin="/", contents=[f"{_join(r, entity)}/**" for r in roots])
                           for entity, title in (("plots/q", "joint angles q (rad)"),
                                                 ("plots/theta_dot", "theta_dot at impact (rad/s): measured, predicted "
                                                                     "fixed point"),
                                                 ("plots/h", "peak |h| per step (rad)"))])
    if len(roots) == 1:
        left = rrb.Vertical(*robots, *logs, row_shares=[3, 1])
    else:
        left = rrb.Vertical(rrb.Horizontal(*robots), rrb.Horizontal(*logs), row_shares=[3, 1])
    return rrb.Blueprint(rrb.Horizontal(left, plots, column_shares=[3, 2]), rrb.TimePanel(timeline="sim_time"),
                         collapse_panels=True)


class BipedReview(Review):
    """The rerun stream of one biped walk, written after the walk from its samples and impacts."""

    def __init__(self, sink: str, gait, bind: str, root: str = "", label: str | None = None,
                 share: BipedReview | None = None, layout: rr.blueprint.Blueprint | None = None):
        """`root`, `label`, `share`: one walk of a comparison, logged under `root` into the stream of `share`
        (the first walk's review), as Review's are."""
        self.gait = gait
        super().__init__(sink, gait.name, None, bind=bind, root=root, label=label, share=share,
                         layout=layout or biped_blueprint())

    def _static(self):
        pre = f"{self.label}: " if self.label else ""
        ground = rr.LineStrips2D([self._xy([-2.0, 60.0], [0.0, 0.0])], colors=[[150, 150, 150]], radii=0.01)
        self.rec.log(self._e("robot/world/ground"), ground, static=True)
        self.rec.log(self._e("robot/world/hip"), rr.Points2D.from_fields(radii=[0.035], colors=[[255, 255, 255]]),
                     static=True)
        self.rec.log(self._e("plots/theta_dot/predicted"),
                     rr.SeriesLines(colors=[self.colors["predicted"]], names=[f"{pre}predicted fixed point"]), static=True)
        self.rec.log(self._e("plots/theta_dot/measured"),
                     rr.SeriesPoints(colors=[self.colors["branch"]], names=[f"{pre}measured"]), static=True)
        self.rec.log(self._e("plots/h/max_abs_h"), rr.SeriesLines(colors=[self.colors["branch"]], names=[f"{pre}peak |h|"]),
                     static=True)
        for i, joint in enumerate(load(self.gait.robot).joints):
            self.rec.log(self._e(f"plots/q/q{i + 1}"), rr.SeriesLines(names=[f"{pre}q{i + 1} ({joint})"]), static=True)

    def walk(self, run) -> None:
        """The whole walk: links at every sample, the steps' paths, the plots and the impact events."""
        if not self.enabled or not run.t:
            return
        t, q, root = np.asarray(run.t), np.asarray(run.q), np.asarray(run.root)
        step = np.searchsorted([i.time for i in run.impacts], t, side="right")
        idx = [rr.TimeColumn("sim_time", duration=t), rr.TimeColumn("step", sequence=step)]
        segs, hip, swing = kinematics(self.gait.robot, root, q)
        n = segs.shape[1]
        strips = [self._xy(s[:, 0], s[:, 1]) for s in segs.reshape(-1, 2, 2)]
        colors = np.tile(np.array(capsules(self.gait.robot)[2], np.uint8), (len(t), 1))
        self.rec.send_columns(self._e("robot/world/links"), indexes=idx,
                              columns=rr.LineStrips2D.columns(strips=strips, colors=colors,
                                                              radii=np.full(len(strips), 0.02)).partition([n] * len(t)))
        hip_xy = self._xy(hip[:, 0], hip[:, 1])
        self.rec.send_columns(self._e("robot/world/hip"), indexes=idx, columns=rr.Points2D.columns(positions=hip_xy))
        follow = np.column_stack([-hip_xy[:, 0], np.zeros(len(t)), np.zeros(len(t))])
        self.rec.send_columns(self._e("robot/world"), indexes=idx, columns=rr.Transform3D.columns(translation=follow))
        for i in range(q.shape[1]):
            self.rec.send_columns(self._e(f"plots/q/q{i + 1}"), indexes=idx, columns=rr.Scalars.columns(scalars=q[:, i]))
        self._steps(run, t, step, hip, swing)

    def _steps(self, run, t, step, hips, feet) -> None:
        for k, imp in enumerate(run.impacts, start=1):
            sel = step == k - 1
            if sel.any():
                hip, swing = hips[sel], feet[sel]
                self.rec.set_time("sim_time", duration=float(imp.time))
                self.rec.set_time("step", sequence=k)
                self.rec.log(self._e(f"robot/world/paths/step{k:03d}"),
                             rr.LineStrips2D([self._xy(hip[:, 0], hip[:, 1]), self._xy(swing[:, 0], swing[:, 1])],
                                             colors=[[230, 80, 80], [90, 200, 120]], radii=0.008))
                self.rec.log(self._e(f"robot/world/impacts/step{k:03d}"),
                             rr.Points2D([self._xy([swing[-1, 0]], [0.0])[0]], colors=[[255, 230, 60]], radii=0.03,
                                         labels=[f"impact {k}"]))
            self.rec.set_time("sim_time", duration=float(imp.time))
            self.rec.set_time("step", sequence=k)
            self.rec.log(self._e("plots/theta_dot/measured"), rr.Scalars(imp.theta_dot_minus))
            self.rec.log(self._e("plots/theta_dot/predicted"), rr.Scalars(self.gait.theta_dot_b))
            self.rec.log(self._e("plots/h/max_abs_h"), rr.Scalars(imp.max_abs_h))
            self.rec.log(self._e("events"), rr.TextLog(f"impact {k}: theta_dot- = {imp.theta_dot_minus:.5f} rad/s (predicted "
                                              f"{self.gait.theta_dot_b:.5f}), peak |h| {imp.max_abs_h:.2e} rad",
                                              level="INFO"))
        if run.fell:
            self.rec.set_time("sim_time", duration=float(t[-1]))
            self.rec.log(self._e("events"), rr.TextLog(f"fell: {run.fall_reason}", level="ERROR"))


__all__ = ["BipedReview", "biped_blueprint"]
