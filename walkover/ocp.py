"""An optimal control problem written in its own words, and its direct-collocation transcription.

`Ocp` holds states, controls, free scalars, the ODE, boundary conditions, path constraints and
costs as CasADi SX expressions over a normalised horizon tau in [0, 1]. `Collocation` turns it
into one IPOPT problem (Legendre collocation, N intervals of degree d, path constraints at every
collocation point and interior node, so they hold between nodes too). Build once, solve many.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np


@dataclass
class Constraint:
    """lb <= expr <= ub with numeric bounds (put parameters into expr, not into the bounds)."""

    name: str
    expr: ca.SX
    lb: float | np.ndarray
    ub: float | np.ndarray


@dataclass
class Ocp:
    """dx/dtheta = ode(x, v, z, par) on theta in [0, horizon(z, par)]; tau = theta / horizon."""

    x: ca.SX  # states
    v: ca.SX  # controls (piecewise constant)
    z: ca.SX  # free decision scalars (e.g. theta_b, a tangent angle)
    par: ca.SX  # numeric problem data given at solve time
    tau: ca.SX  # normalised phase, available to path constraints
    ode: ca.SX
    horizon: ca.SX
    x_initial: ca.SX  # x(0) = x_initial(z, par)
    terminal: list[Constraint] = field(default_factory=list)  # in x (meaning x(1)), z, par
    path: list[Constraint] = field(default_factory=list)  # in x, v, z, par, tau; open interval
    scalar: list[Constraint] = field(default_factory=list)  # in z, par only
    lagrange: ca.SX | float = 0.0  # integrand, integrated over theta
    mayer: ca.SX | float = 0.0  # in x (at the end), z, par
    smoothing: ca.SX | float = 0.0  # weight on the integral of (dv/dtheta)^2
    z_bounds: tuple = (-np.inf, np.inf)


@dataclass
class Solution:
    success: bool
    status: str
    iterations: int
    solve_seconds: float
    tau: np.ndarray  # all collocation points and nodes, increasing
    x: np.ndarray  # states there (rows)
    v: np.ndarray  # control per interval
    z: np.ndarray
    cost: float
    violations: dict  # constraint name -> largest violation at the returned point
    multipliers: dict  # constraint name -> largest |multiplier| (which constraint binds)


def _bounds(b, n: int) -> np.ndarray:
    arr = np.asarray(b, dtype=float).reshape(-1)
    return np.full(n, arr[0]) if arr.size == 1 else arr


class Collocation:
    """Legendre direct collocation of an `Ocp`: N intervals, degree d."""

    def __init__(self, ocp: Ocp, intervals: int = 40, degree: int = 3, ipopt: dict | None = None):
        self.ocp, self.N, self.d = ocp, intervals, degree
        nx, nv, nz = ocp.x.numel(), ocp.v.numel(), ocp.z.numel()
        tc = [0.0] + ca.collocation_points(degree, "legendre")
        C = np.zeros((degree + 1, degree + 1))
        Dend = np.zeros(degree + 1)
        B = np.zeros(degree + 1)
        for j in range(degree + 1):
            poly = np.poly1d([1.0])
            for r in range(degree + 1):
                if r != j:
                    poly *= np.poly1d([1.0, -tc[r]]) / (tc[j] - tc[r])
            Dend[j] = poly(1.0)
            dp = np.polyder(poly)
            for r in range(degree + 1):
                C[j, r] = dp(tc[r])
            B[j] = np.polyint(poly)(1.0)
        self.tc = np.array(tc)
        args = [ocp.x, ocp.v, ocp.z, ocp.par]
        f_ode = ca.Function("ode", args, [ocp.ode, ocp.lagrange])
        f_path = ca.Function("path", args + [ocp.tau], [ca.vertcat(*[c.expr for c in ocp.path])])
        f_term = ca.Function("term", [ocp.x, ocp.z, ocp.par], [ca.vertcat(*[c.expr for c in ocp.terminal]), ocp.mayer])
        f_x0 = ca.Function("x0", [ocp.z, ocp.par], [ocp.x_initial])
        f_T = ca.Function("T", [ocp.z, ocp.par], [ocp.horizon])
        Z = ca.SX.sym("Z", nz)
        par = ca.SX.sym("P", ocp.par.numel())
        T = f_T(Z, par)
        h = 1.0 / intervals
        w, g, groups = [Z], [], {}

        def add(name, expr):
            start = sum(e.numel() for e in g)
            g.append(expr)
            groups.setdefault(name, []).extend(range(start, start + expr.numel()))

        lbg, ubg = [], []

        def add_c(name, expr, lb, ub):
            add(name, expr)
            lbg.append(_bounds(lb, expr.numel()))
            ubg.append(_bounds(ub, expr.numel()))

        Xk = ca.SX.sym("X0", nx)
        w.append(Xk)
        add_c("initial state", Xk - f_x0(Z, par), 0.0, 0.0)
        J = 0.0
        self._layout = []  # (tau, slice of state in w) for every point
        Vs = []
        path_lb = [c.lb for c in ocp.path]
        path_ub = [c.ub for c in ocp.path]
        path_names = [c.name for c in ocp.path]
        path_sizes = [c.expr.numel() for c in ocp.path]

        def add_path(xx, vv, tau_val):
            vals = f_path(xx, vv, Z, par, tau_val)
            o = 0
            for name, n_, lb, ub in zip(path_names, path_sizes, path_lb, path_ub):
                add_c(name, vals[o : o + n_], lb, ub)
                o += n_

        for k in range(intervals):
            Vk = ca.SX.sym(f"V{k}", nv)
            w.append(Vk)
            Vs.append(Vk)
            Xc = [ca.SX.sym(f"X{k}_{j}", nx) for j in range(1, degree + 1)]
            w.extend(Xc)
            Xend = Dend[0] * Xk
            pts = [Xk] + Xc
            for j in range(1, degree + 1):
                xp = sum(C[r, j] * pts[r] for r in range(degree + 1))
                fj, qj = f_ode(pts[j], Vk, Z, par)
                add_c("dynamics", h * T * fj - xp, 0.0, 0.0)
                J = J + B[j] * qj * h * T
                Xend = Xend + Dend[j] * pts[j]
                add_path(pts[j], Vk, (k + tc[j]) * h)
            if k > 0:
                add_path(Xk, Vk, k * h)
            Xk = ca.SX.sym(f"X{k + 1}", nx)
            w.append(Xk)
            add_c("dynamics", Xend - Xk, 0.0, 0.0)
        term, mayer = f_term(Xk, Z, par)
        o = 0
        for c in ocp.terminal:
            n_ = c.expr.numel()
            add_c(c.name, term[o : o + n_], c.lb, c.ub)
            o += n_
        if ocp.scalar:
            f_sc = ca.Function("sc", [ocp.z, ocp.par], [ca.vertcat(*[c.expr for c in ocp.scalar])])
            sv = f_sc(Z, par)
            o = 0
            for c in ocp.scalar:
                n_ = c.expr.numel()
                add_c(c.name, sv[o : o + n_], c.lb, c.ub)
                o += n_
        J = J + mayer
        f_sm = ca.Function("sm", [ocp.par], [ocp.smoothing])
        wsm = f_sm(par)
        for k in range(intervals - 1):
            dv = (Vs[k + 1] - Vs[k]) / (h * T)
            J = J + wsm * ca.sumsqr(dv) * h * T
        self.w = ca.vertcat(*w)
        self._g_groups = groups
        self.lbg, self.ubg = np.concatenate(lbg), np.concatenate(ubg)
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-9,
                "ipopt.max_iter": 400, "ipopt.mu_strategy": "adaptive"}
        opts.update(ipopt or {})
        self.solver = ca.nlpsol("gait", "ipopt", {"x": self.w, "p": par, "f": J, "g": ca.vertcat(*g)}, opts)
        self.nx, self.nv, self.nz = nx, nv, nz
        # index maps into w
        stride = nv + degree * nx + nx
        base = nz + nx
        taus, xs = [0.0], [np.arange(nz, nz + nx)]
        vs = []
        for k in range(intervals):
            o = base + k * stride
            vs.append(np.arange(o, o + nv))
            for j in range(degree):
                taus.append((k + tc[j + 1]) * h)
                xs.append(np.arange(o + nv + j * nx, o + nv + (j + 1) * nx))
            taus.append((k + 1) * h)
            xs.append(np.arange(o + nv + degree * nx, o + stride))
        self.tau = np.array(taus)
        self._xi, self._vi = np.array(xs), np.array(vs)
        self._zi = np.arange(nz)
        self.lbx = np.full(self.w.numel(), -np.inf)
        self.ubx = np.full(self.w.numel(), np.inf)
        self.lbx[self._zi], self.ubx[self._zi] = ocp.z_bounds

    def solve(self, par, z0, x_guess, v_guess, z_bounds=None) -> Solution:
        """Solve with numeric data `par`; guesses are z0, x_guess(tau) -> rows, v_guess(tau_mid)."""
        w0 = np.zeros(self.w.numel())
        w0[self._zi] = z0
        w0[self._xi.reshape(-1)] = np.asarray(x_guess(self.tau)).reshape(-1)
        mid = (np.arange(self.N) + 0.5) / self.N
        w0[self._vi.reshape(-1)] = np.asarray(v_guess(mid)).reshape(-1)
        lbx, ubx = self.lbx.copy(), self.ubx.copy()
        if z_bounds is not None:
            lbx[self._zi], ubx[self._zi] = z_bounds
        t0 = time.perf_counter()
        r = self.solver(x0=w0, p=par, lbg=self.lbg, ubg=self.ubg, lbx=lbx, ubx=ubx)
        wall = time.perf_counter() - t0
        st = self.solver.stats()
        wv = np.array(r["x"]).reshape(-1)
        gv = np.array(r["g"]).reshape(-1)
        lam = np.array(r["lam_g"]).reshape(-1)
        viol = np.maximum(self.lbg - gv, 0.0) + np.maximum(gv - self.ubg, 0.0)
        violations = {n: float(viol[i].max()) for n, i in self._g_groups.items()}
        multipliers = {n: float(np.abs(lam[i]).max()) for n, i in self._g_groups.items()}
        return Solution(
            success=bool(st["success"]),
            status=str(st["return_status"]),
            iterations=int(st["iter_count"]),
            solve_seconds=wall,
            tau=self.tau,
            x=wv[self._xi],
            v=wv[self._vi],
            z=wv[self._zi],
            cost=float(r["f"]),
            violations=violations,
            multipliers=multipliers,
        )
