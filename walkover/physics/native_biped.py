"""A biped's VHC controller as a native MuJoCo control callback: the phase, the gait's cubic splines (with
controller.continuation past their end) and the feedback linearization in C, so RK4's four controller
evaluations per step cost no Python. Same numbers as the Python callback (a test holds the walks equal).
"""
from __future__ import annotations

import ctypes
import functools
import glob
import os

import mujoco

from walkover.common.compiled import _flat, build_library
from walkover.physics.biped_control import phase_function, torque_function
from walkover.physics.controller import BLEND, CONTINUATION_C

MAXJ = 8  # actuated joints the C buffers hold (RABBIT has 4)

WRAPPER = r"""
#include <math.h>
#include <mujoco/mujoco.h>
""" + CONTINUATION_C + r"""
#define MAXJ 8
static double in_s[MAXJ + 1], out_s[1], in_tau[5 * MAXJ + 4], out_tau[4 * MAXJ];
static const double *arg_s[16], *arg_tau[16];
static double *res_s[16], *res_tau[16];
static casadi_int iw_buf[256];
static double w_buf[65536];
static const double *knots = 0, *coef = 0;  /* coef[(interval * 4 + power) * m + joint]: c3, c2, c1, c0 */
static double end_val[3][MAXJ], s_a = 0, x_end = 0, blend = 0.002, kp = 0, kd = 0;
static int n = 0, m = 0, nint = 0, qadr = 0, vadr = 0;
double biped_last[3 * MAXJ + 1];  /* tau, h, hdot (m each), then s */

void biped_configure(int dof, int qpos_adr, int qvel_adr, const double* k, const double* c, int intervals,
                     const double* ends, double phase_start, double phase_end, double gain_p, double gain_d,
                     double blend_width) {
  n = dof; m = dof - 1; qadr = qpos_adr; vadr = qvel_adr; knots = k; coef = c; nint = intervals;
  for (int r = 0; r < 3; r++) for (int j = 0; j < m; j++) end_val[r][j] = ends[r * m + j];
  s_a = phase_start; x_end = phase_end; kp = gain_p; kd = gain_d; blend = blend_width;
  arg_s[0] = in_s; res_s[0] = out_s; arg_tau[0] = in_tau; res_tau[0] = out_tau;
}

void biped_control(const mjModel* mm, mjData* d) {
  for (int i = 0; i < n; i++) { in_s[i] = d->qpos[qadr + i]; in_tau[i] = d->qpos[qadr + i];
                                in_tau[n + i] = d->qvel[vadr + i]; }
  s_flat(arg_s, res_s, iw_buf, w_buf, 0);
  double x = s_a - out_s[0];  /* increasing along the step */
  double* p0 = in_tau + 2 * n; double* p1 = p0 + m; double* p2 = p1 + m;
  if (x > x_end) {                /* controller.continuation, joint by joint */
    for (int j = 0; j < m; j++) {
      double S[3];
      continuation(end_val[0][j], end_val[1][j], end_val[2][j], x - x_end, blend, S);
      p0[j] = S[0]; p1[j] = -S[1]; p2[j] = S[2];
    }
  } else {
    int lo = 0, hi = nint;        /* interval i with knots[i] <= x, clamped to [0, nint - 1] */
    while (hi - lo > 1) { int mid = (lo + hi) / 2; if (knots[mid] <= x) lo = mid; else hi = mid; }
    double dx = x - knots[lo];
    for (int j = 0; j < m; j++) {
      const double* cc = coef + 4 * lo * m + j;
      double c3 = cc[0], c2 = cc[m], c1 = cc[2 * m], c0 = cc[3 * m];
      p0[j] = ((c3 * dx + c2) * dx + c1) * dx + c0;
      p1[j] = -((3 * c3 * dx + 2 * c2) * dx + c1);
      p2[j] = 6 * c3 * dx + 2 * c2;
    }
  }
  in_tau[2 * n + 3 * m] = kp; in_tau[2 * n + 3 * m + 1] = kd;
  biped_tau_flat(arg_tau, res_tau, iw_buf, w_buf, 0);
  for (int j = 0; j < m; j++) d->ctrl[j] = out_tau[j];
  for (int j = 0; j < 3 * m; j++) biped_last[j] = out_tau[j];
  biped_last[3 * m] = out_tau[3 * m];
}

/* physics.biped.walk_biped's loop without leaving C for as long as nothing happens: it returns, before doing any of
   it, at the first iteration with a touchdown, a fall or a sample due (Python does that one), or after `budget`. */
typedef struct {
  int foot_sw, foot_st, hip, sample_every, have_prev;
  long k;
  double reach, mid, max_step_time, t0, h, fn, prev_h, scuff;
  double* prev_state;
} biped_loop_t;

int biped_steps(const mjModel* mm, mjData* d, biped_loop_t* s, long budget) {
  for (long it = 0; it < budget; it++) {
    const double *f = d->site_xpos + 3 * s->foot_sw, *r = d->site_xpos + 3 * s->foot_st;
    for (int i = 0; i < n; i++) in_s[i] = d->qpos[qadr + i];
    s_flat(arg_s, res_s, iw_buf, w_buf, 0);
    double ph = out_s[0];
    int ahead = f[0] - r[0] > s->reach, finite = 1;
    if (s->have_prev && f[2] <= 0.0 && 0.0 < s->prev_h && ahead && ph < s->mid) return 1;
    for (int i = 0; i < mm->nv; i++) finite &= isfinite(d->qvel[i]);
    if (d->site_xpos[3 * s->hip + 2] < 0.2 || !finite || d->time - s->t0 > s->max_step_time) return 2;
    if (s->k % s->sample_every == 0) return 3;
    if (ph >= s->mid || !ahead) s->scuff = fmax(s->scuff, -f[2]);
    for (int j = 0; j < m; j++) s->h = fmax(s->h, fabs(biped_last[m + j]));
    for (int i = 0, seen = 0; i < d->nefc; i++)   /* the pin's third row: the normal force */
      if (d->efc_type[i] == mjCNSTR_EQUALITY && seen++ == 2) { s->fn = fmin(s->fn, d->efc_force[i]); break; }
    mj_getState(mm, d, s->prev_state, mjSTATE_INTEGRATION);
    s->prev_h = f[2];
    s->have_prev = 1;
    mj_step(mm, d);
    s->k++;
  }
  return 0;
}
"""


@functools.cache
def library(name: str):
    """Build (once, cached on disk by content hash) and load the robot's callback library; None without a
    compiler or a MuJoCo library to link against."""
    fns = [_flat(phase_function(name)), _flat(torque_function(name))]
    for f in fns:
        if f.sz_w() > 65536 or f.sz_iw() > 256 or f.sz_arg() > 16 or f.sz_res() > 16:
            return None
    folder = os.path.dirname(mujoco.__file__)
    libmujoco = sorted(glob.glob(os.path.join(folder, "libmujoco.so*")))
    if not libmujoco:
        return None
    link = (libmujoco[0], f"-Wl,-rpath,{folder}")
    so = build_library(f"biped_control_{name}", fns, WRAPPER, (os.path.join(folder, "include"),),
                       mujoco.__version__, link)
    if so is None:
        return None
    dp, ip, dd = ctypes.POINTER(ctypes.c_double), ctypes.c_int, ctypes.c_double
    so.biped_configure.argtypes = [ip, ip, ip, dp, dp, ip, dp, dd, dd, dd, dd, dd]
    so.biped_steps.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.POINTER(BipedLoop), ctypes.c_long]
    so.biped_steps.restype = ip
    return so


class BipedLoop(ctypes.Structure):
    """biped_loop_t: where the sites are, the step's thresholds, and what the loop carries between calls."""

    _fields_ = [(k, ctypes.c_int) for k in ("foot_sw", "foot_st", "hip", "sample_every", "have_prev")] + \
               [("k", ctypes.c_long)] + \
               [(k, ctypes.c_double) for k in ("reach", "mid", "max_step_time", "t0", "h", "fn", "prev_h", "scuff")] + \
               [("prev_state", ctypes.POINTER(ctypes.c_double))]


class BipedSteps:
    """walk_biped's uneventful iterations in C (biped_steps): it comes back at the first one that has a touchdown,
    a fall or a sample due, untouched, for the Python loop to do, or after BUDGET_STEPS (so Ctrl-C is seen)."""

    BUDGET_STEPS = 20_000

    def __init__(self, so, walker, prev_state, reach: float, mid: float, max_step_time: float, sample_every: int):
        s = self.state = BipedLoop()
        s.foot_sw, s.foot_st, s.hip = walker.foot[2], walker.foot[1], walker.hip
        s.sample_every, s.reach, s.mid, s.max_step_time = sample_every, reach, mid, max_step_time
        self._prev = prev_state  # the buffer the touchdown search rolls back to; C writes into it
        s.prev_state = prev_state.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        self.so, self._m, self._d = so, walker.m._address, walker.d._address

    def __call__(self, k: int, prev_h, stats: dict, scuff: float) -> tuple[int, float | None, float]:
        """Step from the loop's (k, prev_h, stats, scuff); returns them as C leaves them (stats in place)."""
        s = self.state
        s.k, s.have_prev, s.prev_h, s.scuff = k, prev_h is not None, prev_h or 0.0, scuff
        s.t0, s.h, s.fn = stats["t0"], stats["h"], stats["fn"]
        self.so.biped_steps(self._m, self._d, ctypes.byref(s), self.BUDGET_STEPS)
        stats.update(h=s.h, fn=s.fn)
        return s.k, s.prev_h if s.have_prev else None, s.scuff


class NativeBipedControl:
    """The native callback configured for one BipedController; `last_h` reads its latest output."""

    CALLBACK = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)

    def __init__(self, so, ctrl, qpos_adr: int = 2, qvel_adr: int = 2):
        arr = ctypes.c_double
        m = ctrl.n - 1
        if m > MAXJ:
            raise ValueError(f"the native biped callback holds at most {MAXJ} actuated joints, not {m}")
        self._knots = (arr * len(ctrl._x))(*ctrl._x)
        coef = ctrl._c  # [power, interval, joint]
        self._coef = (arr * coef.size)(*coef.transpose(1, 0, 2).reshape(-1))
        self._ends = (arr * (3 * m))(*[float(v) for e in ctrl._end for v in e])
        so.biped_configure(ctrl.n, qpos_adr, qvel_adr, self._knots, self._coef, len(ctrl._x) - 1, self._ends,
                           ctrl.s_a, ctrl.x_end, ctrl.kp, ctrl.kd, BLEND)
        self.callback = ctypes.cast(so.biped_control, self.CALLBACK)
        self._last = (arr * (3 * MAXJ + 1)).in_dll(so, "biped_last")
        self.m, self._so = m, so

    @property
    def last_h(self):
        return self._last[self.m:2 * self.m]


__all__ = ["library", "NativeBipedControl", "BipedSteps"]
