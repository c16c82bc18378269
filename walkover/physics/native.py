"""tau* as a native MuJoCo control callback: the controller's CasADi code generated as C, plus the
joint reading and the spline lookup, so RK4's four controller evaluations per step cost no Python.

Same numbers as the Python callback (a test holds them equal); used when a C compiler is present,
otherwise the Python callback runs. With frictional contact and on the hinge leg 1 is always the stance
leg (Walker.swap_legs), so the pins' state is not read.
"""
from __future__ import annotations

import contextlib
import ctypes
import functools
import glob
import os

import mujoco
import numpy as np

from walkover.common.compiled import _flat, build_library
from walkover.physics.controller import BLEND, CONTINUATION_C, ControllerOutput, phase_function, torque_function
from walkover.physics.values import READING_BATCH

# a sample row as walkover_steps writes it: the Sample's fields that change within a step
SAMPLE_COLUMNS = ("t", "theta", "theta_dot", "q1", "q2", "qd1", "qd2", "tau", "h", "hdot", "grf_tangential",
                  "grf_normal", "hip_x", "hip_z", "swing_x", "swing_z", "stance_x", "stance_z")

WRAPPER = r"""
#include <math.h>
#include <mujoco/mujoco.h>
""" + f"#define SAMPLE_COLUMNS {len(SAMPLE_COLUMNS)}\n" + CONTINUATION_C + r"""
static double in_phase[10], out_phase[1], in_tau[17], out_tau[4];
static const double *arg_phase[16], *arg_tau[16];
static double *res_phase[16], *res_tau[16];
static casadi_int iw_buf[64];
static double w_buf[4096];
static double *knots = 0, *coef = 0;
static int nint = 0, qa1, qa2, va1, va2, eq1, act, has_limit = 0;
static double limit = 0.0, blend = 0.002;
double walkover_last[5];

static double wrap(double x, double low) { return x - 2 * M_PI * floor((x - low) / (2 * M_PI)); }

/* scene._wrap to the bit: Python's float modulo, (x - low) % (2 pi) + low */
static double py_wrap(double x, double low) {
  double r = fmod(x - low, 2 * M_PI);
  if (r != 0.0) { if (r < 0.0) r += 2 * M_PI; } else r = copysign(0.0, 2 * M_PI);
  return r + low;
}

void walkover_configure(const double* phase_tail, const double* tau_tail, double* k, double* c, int n,
                        int qadr1, int qadr2, int vadr1, int vadr2, int eq, int hip, int lim_on, double lim,
                        double blend_width) {
  blend = blend_width;
  for (int i = 0; i < 8; i++) in_phase[2 + i] = phase_tail[i];
  for (int i = 0; i < 10; i++) in_tau[7 + i] = tau_tail[i];
  knots = k; coef = c; nint = n; qa1 = qadr1; qa2 = qadr2; va1 = vadr1; va2 = vadr2; eq1 = eq; act = hip;
  has_limit = lim_on; limit = lim;
  arg_phase[0] = in_phase; res_phase[0] = out_phase; arg_tau[0] = in_tau; res_tau[0] = out_tau;
}

static double phase_at(double q1, double q2) {
  in_phase[0] = q1; in_phase[1] = q2;
  phase_flat(arg_phase, res_phase, iw_buf, w_buf, 0);
  return out_phase[0];
}

/* tau* at the joint readings (q1, q2, v1, v2): the latest output in walkover_last, the torque within the limit */
static double control_at(double q1, double q2, double v1, double v2) {
  double th = phase_at(q1, q2);
  double S0, S1, S2;
  const double* cc;
  double dx, beyond = 0.0;             /* beyond an end: controller.continuation from that end */
  if (th > knots[nint]) {
    cc = coef + 6 * (nint - 1);
    dx = knots[nint] - knots[nint - 1];
    beyond = th - knots[nint];
  } else if (th < knots[0]) {
    cc = coef;
    dx = 0.0;
    beyond = th - knots[0];
  } else {
    int lo = 0, hi = nint;             /* interval i with knots[i] <= th < knots[i + 1], the last one closed */
    while (hi - lo > 1) { int mid = (lo + hi) / 2; if (knots[mid] <= th) lo = mid; else hi = mid; }
    cc = coef + 6 * lo;
    dx = th - knots[lo];
  }
  /* the quintic's Horner forms, as controller._Curve */
  S0 = ((((cc[0] * dx + cc[1]) * dx + cc[2]) * dx + cc[3]) * dx + cc[4]) * dx + cc[5];
  S1 = (((5 * cc[0] * dx + 4 * cc[1]) * dx + 3 * cc[2]) * dx + 2 * cc[3]) * dx + cc[4];
  S2 = ((20 * cc[0] * dx + 12 * cc[1]) * dx + 6 * cc[2]) * dx + 2 * cc[3];
  if (beyond != 0.0) {
    double S[3];
    continuation(S0, S1, S2, beyond, blend, S);
    S0 = S[0]; S1 = S[1]; S2 = S[2];
  }
  in_tau[0] = q1; in_tau[1] = q2; in_tau[2] = v1; in_tau[3] = v2; in_tau[4] = S0; in_tau[5] = S1; in_tau[6] = S2;
  tau_star_flat(arg_tau, res_tau, iw_buf, w_buf, 0);
  double tau = out_tau[0];
  if (has_limit) tau = tau < -limit ? -limit : (tau > limit ? limit : tau);
  walkover_last[0] = tau; walkover_last[1] = out_tau[1]; walkover_last[2] = out_tau[2];
  walkover_last[3] = th; walkover_last[4] = out_tau[3];
  return tau;
}

void walkover_control(const mjModel* m, mjData* d) {
  double a1 = d->qpos[qa1], r = d->qpos[qa2], w1 = d->qvel[va1], wr = d->qvel[va2];
  int s1 = eq1 < 0 ? 1 : d->eq_active[eq1];  /* eq1 < 0: frictional contact, leg 1 always stands */
  /* theory.model.other_leg when leg 2 stands (a test holds the two equal) */
  double q1 = s1 ? a1 : a1 + r + M_PI, q2 = s1 ? r : -r, v1 = s1 ? w1 : w1 + wr, v2 = s1 ? wr : -wr;
  double tau = control_at(wrap(q1, -M_PI / 2), wrap(q2, -M_PI), v1, v2);
  d->ctrl[act] = s1 ? tau : -tau;
}

/* The run loop's physics steps (runner.Episode.loop, leg 1 standing: on the weld, the hinge or frictional contact)
   without leaving C: the same checks and measurements in the same order. It returns to Python for everything else. */
#define MAXPUSH 8
typedef struct {
  int sw_site, st_site, hip_site, eq, qa1, euler, sample_every, npush, state_size, root;
  double cs, sn, theta_b, max_step_time, step_start;
  int push_body[MAXPUSH], push_site[MAXPUSH], push_state[MAXPUSH];
  double push_f[MAXPUSH][2], push_t0[MAXPUSH], push_t1[MAXPUSH];
  double* prev_state;
  long k, k_step;
  int have_prev, penetrations, below;
  double prev_height, fn_min, ratio_max, h_max, stance_lift, min_h;
  /* frictional contact: the feet's geoms, the step's start (stance foot x, z, leg angle), the run's extremes */
  int friction, st_geom, sw_geom;
  long lost;
  double clearance, foot_radius, lift_failure, slip_failure, foot_start[3], max_slip, max_lift;
  /* samples, a row of SAMPLE_COLUMNS each, written here until the buffer is full (then LOOP_SAMPLE) */
  int qa2, va1, va2, nrows, cap;
  double* rows;
  /* a sampled controller (runner.SampledController): read once per step with the noise rows' errors (none without
     them), the torque held over the step and applied `lag` steps later through the ring `pending` */
  int sampled, lag, head, noise_row, noise_cap;
  double *noise, *pending;
} walkover_loop_t;

enum { LOOP_TOUCHDOWN = 1, LOOP_FALL = 2, LOOP_PUSH = 3, LOOP_SAMPLE = 4, LOOP_BUDGET = 5, LOOP_NOISE = 6 };

static void slope_xy(const walkover_loop_t* s, const double* w, double* out) {
  out[0] = s->cs * w[0] + s->sn * w[2];
  out[1] = -s->sn * w[0] + s->cs * w[2];
}

static void set_pushes(const mjModel* m, mjData* d, const walkover_loop_t* s) {
  for (int i = 0; i < 6 * m->nbody; i++) d->xfrc_applied[i] = 0;
  for (int k = 0; k < s->npush; k++) {
    if (!(s->push_t0[k] <= d->time && d->time < s->push_t1[k])) continue;
    int b = s->push_body[k];
    double f[3] = {s->cs * s->push_f[k][0] - s->sn * s->push_f[k][1], 0.0,
                   s->sn * s->push_f[k][0] + s->cs * s->push_f[k][1]};
    const double* pt = s->push_site[k] >= 0 ? d->site_xpos + 3 * s->push_site[k] : d->xipos + 3 * b;
    double r[3] = {pt[0] - d->xipos[3 * b], pt[1] - d->xipos[3 * b + 1], pt[2] - d->xipos[3 * b + 2]};
    double* x = d->xfrc_applied + 6 * b;
    x[0] += f[0]; x[1] += f[1]; x[2] += f[2];
    x[3] += r[1] * f[2] - r[2] * f[1]; x[4] += r[2] * f[0] - r[0] * f[2]; x[5] += r[0] * f[1] - r[1] * f[0];
  }
}

/* Walker.contact_force on the stance foot: the floor's force on it, world axes */
static void contact_force(const mjModel* m, const mjData* d, int gid, double* out) {
  double f6[6];
  out[0] = out[1] = out[2] = 0.0;
  for (int i = 0; i < d->ncon; i++) {
    const mjContact* c = d->contact + i;
    if (c->geom[0] != gid && c->geom[1] != gid) continue;
    mj_contactForce(m, d, i, f6);
    double sign = c->geom[1] == gid ? 1.0 : -1.0;
    for (int r = 0; r < 3; r++) out[r] += sign * (c->frame[r] * f6[0] + c->frame[3 + r] * f6[1] + c->frame[6 + r] * f6[2]);
  }
}

int walkover_steps(mjModel* m, mjData* d, walkover_loop_t* s, int entry, long budget) {
  double sw[2], st[2];
  for (long n = 0; n < budget; n++) {
    slope_xy(s, d->site_xpos + 3 * s->sw_site, sw);
    slope_xy(s, d->site_xpos + 3 * s->st_site, st);
    /* theta at the true state: the callback's, or (sampled) read here as Walker.joint_coordinates */
    double th = s->sampled ? phase_at(py_wrap(d->qpos[s->qa1], -M_PI / 2), py_wrap(d->qpos[s->qa2], -M_PI))
                           : walkover_last[3];
    if (entry == 0) {
      if (s->have_prev && sw[1] <= 0.0 && 0.0 < s->prev_height && sw[0] > st[0] && th > 0.5 * s->theta_b)
        return LOOP_TOUCHDOWN;
      /* the trailing foot's contact comes back once it has cleared the ground (physics.impact) */
      if (s->friction && !m->geom_contype[s->sw_geom] && sw[1] > s->clearance)
        m->geom_contype[s->sw_geom] = m->geom_conaffinity[s->sw_geom] = 1;
      double hip[2], q1 = py_wrap(d->qpos[s->qa1], -M_PI / 2), slip = 0.0;  /* as Walker.joint_coordinates */
      slope_xy(s, d->site_xpos + 3 * s->hip_site, hip);
      int finite = 1;
      for (int i = 0; i < m->nv; i++) finite &= isfinite(d->qvel[i]);
      if (s->friction) {               /* impact.stance_slip: the rolling taken out */
        slip = fabs(st[0] - s->foot_start[0] + s->foot_radius * (q1 - s->foot_start[2]));
        s->max_slip = fmax(s->max_slip, slip);
        s->max_lift = fmax(s->max_lift, st[1]);
      }
      if (!(0.0 <= q1 && q1 <= M_PI) || hip[1] < 0.0 || th < -0.05 * s->theta_b ||
          d->time - s->step_start > s->max_step_time || !finite ||
          (s->friction && (st[1] > s->lift_failure || slip > s->slip_failure)))
        return LOOP_FALL;
      for (int k = 0; k < s->npush; k++)
        if ((s->push_t0[k] <= d->time && d->time < s->push_t1[k]) != s->push_state[k]) return LOOP_PUSH;
    }
    if (entry <= 1) {
      if (s->sampled) {                /* leg 1 stands: the readings are its joints, the motor's sign is + */
        double z[4] = {0, 0, 0, 0};
        if (s->noise) {
          if (s->noise_row == s->noise_cap) return LOOP_NOISE;
          for (int i = 0; i < 4; i++) z[i] = s->noise[4 * s->noise_row + i];
          s->noise_row++;
        }
        double tau = control_at(py_wrap(d->qpos[s->qa1], -M_PI / 2) + z[0], py_wrap(d->qpos[s->qa2], -M_PI) + z[1],
                                d->qvel[s->va1] + z[2], d->qvel[s->va2] + z[3]);
        if (s->lag > 0) {
          double sent = tau;
          tau = s->pending[s->head];
          s->pending[s->head] = sent;
          s->head = (s->head + 1) % s->lag;
        }
        d->ctrl[act] = tau;
      }
      double fw[3] = {0, 0, 0}, grf[2];
      int found = 0;
      if (s->friction) {
        contact_force(m, d, s->st_geom, fw);
        found = 3;
      } else if (s->eq < 0) {          /* the hinge: its reaction on the root leg, as Walker.pin_force */
        mj_rnePostConstraint(m, d);
        for (; found < 3; found++) fw[found] = d->cfrc_int[6 * s->root + 3 + found];
      }
      for (int i = 0; i < d->nefc && found < 3; i++)
        if (d->efc_type[i] == mjCNSTR_EQUALITY && d->efc_id[i] == s->eq) fw[found++] = d->efc_force[i];
      slope_xy(s, fw, grf);
      if (found < 3) grf[0] = grf[1] = 0.0;
      s->stance_lift = fmax(s->stance_lift, st[1]);
      if (!s->friction || s->k > s->k_step) {  /* a contact's force in its very first step is still building up */
        s->lost += grf[1] <= 0.0;
        s->fn_min = fmin(s->fn_min, grf[1]);
        s->ratio_max = fmax(s->ratio_max, grf[1] > 0 ? fabs(grf[0]) / grf[1] : INFINITY);
      }
      s->h_max = fmax(s->h_max, fabs(walkover_last[1]));
      if (0.0 < th && th < 0.98 * s->theta_b) {
        s->min_h = fmin(s->min_h, sw[1]);
        if (sw[1] < -1e-4 && !s->below) s->penetrations++;
        s->below = sw[1] < -1e-4;
      }
      if (s->k % s->sample_every == 0) {  /* the columns of native.SAMPLE_COLUMNS */
        double* row = s->rows + SAMPLE_COLUMNS * s->nrows++;
        row[0] = d->time; row[1] = th; row[2] = walkover_last[4];
        row[3] = py_wrap(d->qpos[s->qa1], -M_PI / 2); row[4] = py_wrap(d->qpos[s->qa2], -M_PI);
        row[5] = d->qvel[s->va1]; row[6] = d->qvel[s->va2];
        row[7] = walkover_last[0]; row[8] = walkover_last[1]; row[9] = walkover_last[2];
        row[10] = grf[0]; row[11] = grf[1];
        slope_xy(s, d->site_xpos + 3 * s->hip_site, row + 12);
        row[14] = sw[0]; row[15] = sw[1]; row[16] = st[0]; row[17] = st[1];
        if (s->nrows == s->cap) return LOOP_SAMPLE;
      }
    }
    mj_getState(m, d, s->prev_state, mjSTATE_INTEGRATION);
    s->prev_height = sw[1];
    s->have_prev = 1;
    if (s->euler) mj_Euler(m, d); else mj_RungeKutta(m, d, 4);
    s->k++;
    set_pushes(m, d, s);
    mj_forward(m, d);
    entry = 0;
  }
  return LOOP_BUDGET;
}
"""


@functools.cache
def library():
    """Build (once, cached on disk by content hash) and load the callback library; None without a compiler."""
    fns = [_flat(phase_function()), _flat(torque_function())]
    for f in fns:
        sizes = f.sz_w(), f.sz_iw(), f.sz_arg(), f.sz_res()
        if sizes[0] > 4096 or sizes[1] > 64 or sizes[2] > 16 or sizes[3] > 16:
            return None
    folder = os.path.dirname(mujoco.__file__)
    libmujoco = sorted(glob.glob(os.path.join(folder, "libmujoco.so*")))
    # the very file the Python bindings loaded: one MuJoCo in the process, so its control callback is ours
    link = (libmujoco[0], f"-Wl,-rpath,{folder}") if libmujoco else ()
    so = build_library("walkover_control", fns, WRAPPER, (os.path.join(folder, "include"),), mujoco.__version__,
                       link)
    if so is None:
        return None
    dp, ip = ctypes.POINTER(ctypes.c_double), ctypes.c_int
    so.walkover_configure.argtypes = [dp, dp, dp, dp, ip, ip, ip, ip, ip, ip, ip, ip, ctypes.c_double,
                                      ctypes.c_double]
    so.stepping = bool(libmujoco)
    if so.stepping:
        so.walkover_steps.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.POINTER(LoopState), ip, ctypes.c_long]
        so.walkover_steps.restype = ip
    return so


_CLOCK = ctypes.CFUNCTYPE(ctypes.c_double)


@functools.cache
def _no_clock():
    """A C clock that reads 0, as MuJoCo's timer callback: a library of its own, so that a biped's run does not
    build the acrobot's controller for it. None without a C compiler."""
    so = build_library("walkover_clock", [], "double walkover_no_clock(void) { return 0.0; }\n")
    return None if so is None else ctypes.cast(so.walkover_no_clock, _CLOCK)


@contextlib.contextmanager
def timers_off():
    """MuJoCo's profiling timers (mjData.timer) stopped for a run. Without a timer callback MuJoCo reads the
    system clock at every stage of every step: a third of a bare RK4 step on the hinge walker (75x real time
    without, 54x with; benchmarks/bench_validate.py). Nothing in walkover reads the timers; the callback that
    was set before comes back afterwards (it is process-global, like the control callback)."""
    clock = _no_clock()
    if clock is None:
        yield
        return
    previous = mujoco.get_mjcb_time()
    mujoco.set_mjcb_time(clock)
    try:
        yield
    finally:
        mujoco.set_mjcb_time(previous)


MAXPUSH = 8
SAMPLE_ROWS = 1024  # rows buffered in C before it returns to Python with them
TOUCHDOWN, FALL, PUSH, SAMPLE, BUDGET, NOISE = 1, 2, 3, 4, 5, 6  # why walkover_steps returned
_i, _d = ctypes.c_int, ctypes.c_double


class LoopState(ctypes.Structure):
    """walkover_loop_t: the run loop's configuration and the measurements it carries between calls."""

    _fields_ = [(n, _i) for n in ("sw_site", "st_site", "hip_site", "eq", "qa1", "euler", "sample_every", "npush",
                                  "state_size", "root")] + \
               [(n, _d) for n in ("cs", "sn", "theta_b", "max_step_time", "step_start")] + \
               [("push_body", _i * MAXPUSH), ("push_site", _i * MAXPUSH), ("push_state", _i * MAXPUSH),
                ("push_f", (_d * 2) * MAXPUSH), ("push_t0", _d * MAXPUSH), ("push_t1", _d * MAXPUSH),
                ("prev_state", ctypes.POINTER(_d)), ("k", ctypes.c_long), ("k_step", ctypes.c_long)] + \
               [(n, _i) for n in ("have_prev", "penetrations", "below")] + \
               [(n, _d) for n in ("prev_height", "fn_min", "ratio_max", "h_max", "stance_lift", "min_h")] + \
               [(n, _i) for n in ("friction", "st_geom", "sw_geom")] + [("lost", ctypes.c_long)] + \
               [(n, _d) for n in ("clearance", "foot_radius", "lift_failure", "slip_failure")] + \
               [("foot_start", _d * 3)] + [(n, _d) for n in ("max_slip", "max_lift")] + \
               [(n, _i) for n in ("qa2", "va1", "va2", "nrows", "cap")] + [("rows", ctypes.POINTER(_d))] + \
               [(n, _i) for n in ("sampled", "lag", "head", "noise_row", "noise_cap")] + \
               [("noise", ctypes.POINTER(_d)), ("pending", ctypes.POINTER(_d))]


class NativeSteps:
    """Physics steps of a run in C (walkover_steps) until something needs Python: a touchdown, a
    possible fall, a push starting or ending, a full sample buffer, or `budget` steps (so Ctrl-C is seen).
    Samples wait in `rows` (SAMPLE_COLUMNS) until then."""

    BUDGET_STEPS = 20_000

    def __init__(self, so, walker, prev_state):
        self.so, self.walker = so, walker
        s = self.state = LoopState()
        s.sw_site, s.st_site, s.hip_site = walker.site["foot2"], walker.site["foot1"], walker.site["hip"]
        s.eq, s.qa1, s.root = walker.eq.get(1, -1), walker.qpos.address["q1"], walker.body["leg1"]
        s.qa2, s.va1, s.va2 = walker.qpos.address["q2"], walker.qvel.address["q1"], walker.qvel.address["q2"]
        self.rows = np.zeros((SAMPLE_ROWS, len(SAMPLE_COLUMNS)))
        s.rows, s.cap = self.rows.ctypes.data_as(ctypes.POINTER(_d)), SAMPLE_ROWS
        s.euler = int(walker.model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER)
        s.cs, s.sn = walker._cs
        s.friction = int(walker.contact == "friction")
        s.st_geom, s.sw_geom = walker._foot_geom[1], walker._foot_geom[2]
        self._prev = prev_state  # the numpy buffer locate_touchdown rolls back to; C writes into it
        s.prev_state = prev_state.ctypes.data_as(ctypes.POINTER(_d))
        s.state_size = prev_state.size
        self._m, self._d = walker.model._address, walker.data._address

    def pushes(self, pushes) -> None:
        """The push table, resolved for the current stance (leg 1 stands in a native run)."""
        s, w = self.state, self.walker
        s.npush = len(pushes)
        for k, p in enumerate(pushes):
            s.push_body[k] = w.body["leg2" if p.body == "swing" else "leg1"]
            s.push_site[k] = w.site["hip"] if p.body == "hip" else -1
            s.push_f[k][0], s.push_f[k][1] = p.force
            s.push_t0[k], s.push_t1[k] = p.start, p.start + p.duration

    def sample(self, sensing) -> None:
        """Sample the controller once per step as runner.SampledController does: the same reading errors (drawn
        from the sensing's seed) and the torque reaching the motor `sensing.lag` steps later."""
        s = self.state
        s.sampled, s.lag, s.head = 1, sensing.lag(self.walker.model.opt.timestep), 0
        self._pending = np.zeros(max(s.lag, 1))
        s.pending = self._pending.ctypes.data_as(ctypes.POINTER(_d))
        if sensing.noisy:
            self._sensing, self._rng = sensing, np.random.default_rng(sensing.seed)
            self._errors = np.zeros((READING_BATCH, 4))
            s.noise, s.noise_cap = self._errors.ctypes.data_as(ctypes.POINTER(_d)), READING_BATCH
            self.draw_errors()

    def draw_errors(self) -> None:
        """The next READING_BATCH steps' reading errors."""
        self._errors[:] = self._sensing.reading_errors(self._rng, READING_BATCH)
        self.state.noise_row = 0

    def __call__(self, entry: int) -> int:
        return self.so.walkover_steps(self._m, self._d, ctypes.byref(self.state), entry, self.BUDGET_STEPS)

    def take_samples(self) -> np.ndarray:
        """The rows written since the last call (a copy: C writes the next ones into the same buffer)."""
        n, self.state.nrows = self.state.nrows, 0
        return self.rows[:n].copy()


class NativeLoop:
    """Configure the native callback for one controller and walker; `last` reads its latest output."""

    CALLBACK = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)

    def __init__(self, so, walker, ctrl):
        self.so = so
        S = ctrl._S
        arr = ctypes.c_double
        self._phase_tail = (arr * 8)(*ctrl._phase_tail)
        self._tau_tail = (arr * 10)(*ctrl._tau_tail)
        self._knots = (arr * len(S.x))(*S.x)
        self._coef = (arr * (6 * len(S.c)))(*[v for row in S.c for v in row])
        qa, va = walker.qpos.address, walker.qvel.address
        lim = ctrl.torque_limit
        so.walkover_configure(self._phase_tail, self._tau_tail, self._knots, self._coef, S.n + 1, qa["q1"], qa["q2"],
                              va["q1"], va["q2"], -1 if walker.contact != "pin" else walker.eq[1],
                              walker.ctrl.address["hip"], 0 if lim is None else 1, 0.0 if lim is None else float(lim),
                              BLEND)
        self.callback = ctypes.cast(so.walkover_control, self.CALLBACK)
        self._last = (arr * 5).in_dll(so, "walkover_last")

    @property
    def last(self) -> ControllerOutput:
        v = self._last
        return ControllerOutput(v[0], v[1], v[2], v[3], v[4])


__all__ = ["library", "NativeLoop", "NativeSteps", "LoopState", "MAXPUSH", "SAMPLE_COLUMNS", "timers_off"]
