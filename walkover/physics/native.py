"""tau* as a native MuJoCo control callback: the controller's CasADi code generated as C, plus the
joint reading and the spline lookup, so RK4's four controller evaluations per step cost no Python.

Same numbers as the Python callback (a test holds them equal); used when a C compiler is present,
otherwise the Python callback runs. With frictional contact leg 1 is always the stance leg
(Walker.swap_legs), so the pins' state is not read.
"""
from __future__ import annotations

import ctypes
import functools
import os

import mujoco

from walkover.physics.compiled import _flat, build_library
from walkover.physics.controller import ControllerOutput, phase_function, torque_function

WRAPPER = r"""
#include <math.h>
#include <mujoco/mujoco.h>

static double in_phase[10], out_phase[1], in_tau[17], out_tau[4];
static const double *arg_phase[16], *arg_tau[16];
static double *res_phase[16], *res_tau[16];
static casadi_int iw_buf[64];
static double w_buf[4096];
static double *knots = 0, *coef = 0;
static int nint = 0, qa1, qa2, va1, va2, eq1, act, has_limit = 0;
static double limit = 0.0;
double walkover_last[5];

static double wrap(double x, double low) { return x - 2 * M_PI * floor((x - low) / (2 * M_PI)); }

void walkover_configure(const double* phase_tail, const double* tau_tail, double* k, double* c, int n,
                        int qadr1, int qadr2, int vadr1, int vadr2, int eq, int hip, int lim_on, double lim) {
  for (int i = 0; i < 8; i++) in_phase[2 + i] = phase_tail[i];
  for (int i = 0; i < 10; i++) in_tau[7 + i] = tau_tail[i];
  knots = k; coef = c; nint = n; qa1 = qadr1; qa2 = qadr2; va1 = vadr1; va2 = vadr2; eq1 = eq; act = hip;
  has_limit = lim_on; limit = lim;
  arg_phase[0] = in_phase; res_phase[0] = out_phase; arg_tau[0] = in_tau; res_tau[0] = out_tau;
}

void walkover_control(const mjModel* m, mjData* d) {
  double a1 = d->qpos[qa1], r = d->qpos[qa2], w1 = d->qvel[va1], wr = d->qvel[va2];
  int s1 = eq1 < 0 ? 1 : d->eq_active[eq1];  /* eq1 < 0: frictional contact, leg 1 always stands */
  /* theory.model.other_leg when leg 2 stands (a test holds the two equal) */
  double q1 = s1 ? a1 : a1 + r + M_PI, q2 = s1 ? r : -r, v1 = s1 ? w1 : w1 + wr, v2 = s1 ? wr : -wr;
  q1 = wrap(q1, -M_PI / 2); q2 = wrap(q2, -M_PI);
  in_phase[0] = q1; in_phase[1] = q2;
  phase_flat(arg_phase, res_phase, iw_buf, w_buf, 0);
  double th = out_phase[0];
  int lo = 0, hi = nint;               /* interval i with knots[i] <= th, clamped to [0, nint - 1] */
  while (hi - lo > 1) { int mid = (lo + hi) / 2; if (knots[mid] <= th) lo = mid; else hi = mid; }
  const double* cc = coef + 4 * lo;
  double dx = th - knots[lo];
  double S0 = ((cc[0] * dx + cc[1]) * dx + cc[2]) * dx + cc[3];
  double S1 = (3 * cc[0] * dx + 2 * cc[1]) * dx + cc[2];
  double S2 = 6 * cc[0] * dx + 2 * cc[1];
  in_tau[0] = q1; in_tau[1] = q2; in_tau[2] = v1; in_tau[3] = v2; in_tau[4] = S0; in_tau[5] = S1; in_tau[6] = S2;
  tau_star_flat(arg_tau, res_tau, iw_buf, w_buf, 0);
  double tau = out_tau[0];
  if (has_limit) tau = tau < -limit ? -limit : (tau > limit ? limit : tau);
  d->ctrl[act] = s1 ? tau : -tau;
  walkover_last[0] = tau; walkover_last[1] = out_tau[1]; walkover_last[2] = out_tau[2];
  walkover_last[3] = th; walkover_last[4] = out_tau[3];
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
    include = os.path.join(os.path.dirname(mujoco.__file__), "include")
    so = build_library("walkover_control", fns, WRAPPER, (include,), mujoco.__version__)
    if so is None:
        return None
    dp, ip = ctypes.POINTER(ctypes.c_double), ctypes.c_int
    so.walkover_configure.argtypes = [dp, dp, dp, dp, ip, ip, ip, ip, ip, ip, ip, ip, ctypes.c_double]
    return so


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
        self._coef = (arr * (4 * len(S.c)))(*[v for row in S.c for v in row])
        qa, va = walker.qpos.address, walker.qvel.address
        lim = ctrl.torque_limit
        so.walkover_configure(self._phase_tail, self._tau_tail, self._knots, self._coef, S.n + 1, qa["q1"], qa["q2"],
                              va["q1"], va["q2"], -1 if walker.contact == "friction" else walker.eq[1],
                              walker.ctrl.address["hip"], 0 if lim is None else 1, 0.0 if lim is None else float(lim))
        self.callback = ctypes.cast(so.walkover_control, self.CALLBACK)
        self._last = (arr * 5).in_dll(so, "walkover_last")

    @property
    def last(self) -> ControllerOutput:
        v = self._last
        return ControllerOutput(v[0], v[1], v[2], v[3], v[4])


__all__ = ["library", "NativeLoop"]
