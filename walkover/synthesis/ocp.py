"""An optimal control problem written in its own words, and direct-collocation transcriptions of it.

`Ocp` declares named states, controls, free variables (such as a free horizon) and parameters,
then the dynamics, boundary conditions, path constraints and costs as CasADi SX expressions over a
normalised phase tau in [0, 1]. The transcription is chosen separately, as in rockit:
`ocp.method(Collocation(intervals=40, degree=3, scheme="legendre"))` builds one IPOPT problem that
is solved many times with different parameter values. Path constraints hold at every collocation
point and interior node, so they hold between nodes too.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from walkover.common.values import choice, integer

SCHEMES = ("legendre", "radau")


@dataclass
class Constraint:
    """lb <= expr <= ub with numeric bounds (put parameters into expr, not into the bounds)."""

    name: str
    expr: ca.SX
    lb: float | np.ndarray
    ub: float | np.ndarray


@dataclass
class Ocp:
    """dx/dtheta = ode(x, v, z, par) on theta in [0, horizon]; tau = theta / horizon is the normalised phase."""

    tau: ca.SX = field(default_factory=lambda: ca.SX.sym("tau"))
    ode: ca.SX | None = None
    horizon: ca.SX | float = 1.0
    x_initial: ca.SX | None = None  # x(0) = x_initial(z, par)
    terminal: list[Constraint] = field(default_factory=list)  # in x (meaning x(1)), z, par
    path: list[Constraint] = field(default_factory=list)  # in x, v, z, par, tau
    scalar: list[Constraint] = field(default_factory=list)  # in z, par only
    lagrange: ca.SX | float = 0.0  # integrand, integrated over theta
    mayer: ca.SX | float = 0.0  # in x (at the end), z, par
    smoothing: ca.SX | float = 0.0  # weight on the integral of (dv/dtheta)^2
    _decl: dict = field(default_factory=lambda: {"state": [], "control": [], "variable": [], "parameter": []})
    _bounds: dict = field(default_factory=dict)

    # --- declarations ---
    def _declare(self, kind: str, name: str, n: int) -> ca.SX:
        if any(name == k for decls in self._decl.values() for k, _ in decls):
            raise ValueError(f"'{name}' is declared twice")
        sym = ca.SX.sym(name, n)
        self._decl[kind].append((name, sym))
        return sym

    def state(self, name: str, n: int = 1) -> ca.SX:
        return self._declare("state", name, n)

    def control(self, name: str, n: int = 1) -> ca.SX:
        """Piecewise constant on each interval."""
        return self._declare("control", name, n)

    def variable(self, name: str, n: int = 1, lb=-np.inf, ub=np.inf) -> ca.SX:
        """A free decision scalar (e.g. the free horizon theta_b), with default bounds."""
        sym = self._declare("variable", name, n)
        self._bounds[name] = (lb, ub)
        return sym

    def parameter(self, name: str, n: int = 1) -> ca.SX:
        """Numeric data given at solve time; the built NLP is reused across values."""
        return self._declare("parameter", name, n)

    def subject_to(self, where: str, name: str, expr, lb, ub) -> None:
        """where: 'terminal' (x means x(1)), 'path' (every point) or 'scalar' (variables and parameters only)."""
        getattr(self, choice("where", where, ("terminal", "path", "scalar"))).append(Constraint(name, expr, lb, ub))

    # --- layout ---
    def names(self, kind: str) -> list[str]:
        return [k for k, _ in self._decl[kind]]

    def sizes(self, kind: str) -> list[int]:
        return [s.numel() for _, s in self._decl[kind]]

    def stacked(self, kind: str) -> ca.SX:
        decls = self._decl[kind]
        return ca.vertcat(*[s for _, s in decls]) if decls else ca.SX(0, 1)

    @property
    def x(self) -> ca.SX:
        return self.stacked("state")

    @property
    def v(self) -> ca.SX:
        return self.stacked("control")

    @property
    def z(self) -> ca.SX:
        return self.stacked("variable")

    @property
    def par(self) -> ca.SX:
        return self.stacked("parameter")

    def pack(self, kind: str, values: dict) -> np.ndarray:
        """Values by name -> the stacked vector, every name required."""
        missing = set(self.names(kind)) - set(values)
        unknown = set(values) - set(self.names(kind))
        if missing or unknown:
            raise ValueError(f"{kind} values: missing {sorted(missing)}, unknown {sorted(unknown)}")
        return np.concatenate([np.broadcast_to(np.asarray(values[k], float).reshape(-1), (n,))
                               for k, n in zip(self.names(kind), self.sizes(kind))]) if values else np.zeros(0)

    def unpack(self, kind: str, vector) -> dict:
        out, o = {}, 0
        for k, n in zip(self.names(kind), self.sizes(kind)):
            out[k] = float(vector[o]) if n == 1 else np.asarray(vector[o:o + n], float)
            o += n
        return out

    def variable_bounds(self, overrides: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
        b = {**self._bounds, **(overrides or {})}
        return (self.pack("variable", {k: lo for k, (lo, _) in b.items()}),
                self.pack("variable", {k: hi for k, (_, hi) in b.items()}))

    def method(self, transcription: Collocation) -> CollocationNlp:
        """Transcribe the problem; returns the built NLP, solved with `.solve(...)`."""
        return CollocationNlp(self, transcription)


@dataclass(frozen=True)
class Collocation:
    """Direct collocation: `intervals` intervals, polynomials of `degree` on `scheme` points."""

    intervals: int = 40
    degree: int = 3
    scheme: str = "legendre"
    ipopt: tuple = ()  # extra IPOPT options as (key, value) pairs (hashable, so a transcription can be cached)

    def __post_init__(self):
        integer("intervals", self.intervals, low=2, high=2000)
        integer("degree", self.degree, low=1, high=9)
        choice("scheme", self.scheme, SCHEMES)

    def coefficients(self):
        """Collocation points tc (with 0), derivative matrix C, end-point weights D and quadrature weights B."""
        d = self.degree
        tc = [0.0] + ca.collocation_points(d, self.scheme)
        C, Dend, B = np.zeros((d + 1, d + 1)), np.zeros(d + 1), np.zeros(d + 1)
        for j in range(d + 1):
            poly = np.poly1d([1.0])
            for r in range(d + 1):
                if r != j:
                    poly *= np.poly1d([1.0, -tc[r]]) / (tc[j] - tc[r])
            Dend[j] = poly(1.0)
            dp = np.polyder(poly)
            for r in range(d + 1):
                C[j, r] = dp(tc[r])
            B[j] = np.polyint(poly)(1.0)
        return np.array(tc), C, Dend, B


@dataclass
class Solution:
    success: bool
    status: str
    iterations: int
    solve_seconds: float
    tau: np.ndarray  # all collocation points and nodes, increasing
    x: np.ndarray  # states there (rows)
    v: np.ndarray  # control per interval
    z: dict  # free variables by name
    cost: float
    violations: dict  # constraint name -> largest violation at the returned point
    multipliers: dict  # constraint name -> largest |multiplier| (which constraint binds)


def _bounds(b, n: int) -> np.ndarray:
    arr = np.asarray(b, dtype=float).reshape(-1)
    return np.full(n, arr[0]) if arr.size == 1 else arr


class _Builder:
    """Accumulates the NLP's constraint rows, their bounds and the name of the group each belongs to."""

    def __init__(self):
        self.g, self.lbg, self.ubg, self.groups, self.n = [], [], [], {}, 0

    def add(self, name, expr, lb, ub):
        self.g.append(expr)
        self.groups.setdefault(name, []).extend(range(self.n, self.n + expr.numel()))
        self.n += expr.numel()
        self.lbg.append(_bounds(lb, expr.numel()))
        self.ubg.append(_bounds(ub, expr.numel()))

    def add_all(self, constraints, values):
        o = 0
        for c in constraints:
            n = c.expr.numel()
            self.add(c.name, values[o:o + n], c.lb, c.ub)
            o += n


class _IterationReport(ca.Callback):
    """IPOPT's iteration callback: every `every` iterations, the objective and the worst constraint violation."""

    def __init__(self, nx: int, ng: int, np_: int, lbg, ubg, every: int = 25):
        ca.Callback.__init__(self)
        self.nx, self.ng, self.np_, self.lbg, self.ubg, self.every = nx, ng, np_, lbg, ubg, every
        self.report, self.k = None, 0
        self.construct("iteration_report", {})

    def start(self, report) -> None:
        self.report, self.k = report, 0

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        n = {"x": self.nx, "lam_x": self.nx, "g": self.ng, "lam_g": self.ng, "lam_p": self.np_, "f": 1}
        return ca.Sparsity.dense(n[ca.nlpsol_out(i)], 1) if ca.nlpsol_out(i) in n else ca.Sparsity(0, 0)

    def eval(self, arg):
        self.k += 1
        if self.report is not None and self.k % self.every == 0:
            g = np.array(arg[ca.nlpsol_out().index("g")]).reshape(-1)
            worst = float(max(np.max(self.lbg - g, initial=0.0), np.max(g - self.ubg, initial=0.0)))
            self.report(f"    IPOPT iteration {self.k}: objective {float(arg[ca.nlpsol_out().index('f')]):.6g}, "
                        f"largest constraint violation {worst:.3g}")
        return [0]


class CollocationNlp:
    """An `Ocp` transcribed by `Collocation`: one IPOPT problem, built once, solved many times."""

    def __init__(self, ocp: Ocp, method: Collocation):
        self.ocp, self.method = ocp, method
        self.N, self.d = method.intervals, method.degree
        self.tc, C, Dend, B = method.coefficients()
        Z, par = ca.SX.sym("Z", ocp.z.numel()), ca.SX.sym("P", ocp.par.numel())
        build = _Builder()
        w, J, Xend, Vs = self._intervals(ocp, Z, par, build, C, Dend, B)
        J = J + self._boundary(ocp, Z, par, build, Xend)
        J = self._smoothing(ocp, Z, par, Vs, J)
        self.w = ca.vertcat(*w)
        self._g_groups = build.groups
        self.lbg, self.ubg = np.concatenate(build.lbg), np.concatenate(build.ubg)
        self._progress = _IterationReport(self.w.numel(), len(self.lbg), par.numel(), self.lbg, self.ubg)
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-9,
                "ipopt.max_iter": 400, "ipopt.mu_strategy": "adaptive", "iteration_callback": self._progress,
                **dict(method.ipopt)}
        self.solver = ca.nlpsol("gait", "ipopt", {"x": self.w, "p": par, "f": J, "g": ca.vertcat(*build.g)}, opts)
        self._index_maps(ocp)

    @staticmethod
    def _f(name, args, expr) -> ca.Function:
        return ca.Function(name, args, [expr])

    def _intervals(self, ocp, Z, par, build, C, Dend, B):
        """Decision variables and collocation equations interval by interval, in the NLP's variable order."""
        nx, nv, d, N = ocp.x.numel(), ocp.v.numel(), self.d, self.N
        args = [ocp.x, ocp.v, ocp.z, ocp.par]
        f_ode = ca.Function("ode", args, [ocp.ode, ocp.lagrange])
        f_path = ca.Function("path", args + [ocp.tau], [ca.vertcat(*[c.expr for c in ocp.path])])
        T = self._f("T", [ocp.z, ocp.par], ocp.horizon)(Z, par)
        h = 1.0 / N
        Xk = ca.SX.sym("X0", nx)
        w, J, Vs = [Z, Xk], 0.0, []
        build.add("initial state", Xk - self._f("x0", [ocp.z, ocp.par], ocp.x_initial)(Z, par), 0.0, 0.0)

        def add_path(xx, vv, tau_val):
            build.add_all(ocp.path, f_path(xx, vv, Z, par, tau_val))

        for k in range(N):
            Vk = ca.SX.sym(f"V{k}", nv)
            Xc = [ca.SX.sym(f"X{k}_{j}", nx) for j in range(1, d + 1)]
            w += [Vk, *Xc]
            Vs.append(Vk)
            pts = [Xk] + Xc
            Xend = Dend[0] * Xk
            for j in range(1, d + 1):
                xp = sum(C[r, j] * pts[r] for r in range(d + 1))
                fj, qj = f_ode(pts[j], Vk, Z, par)
                build.add("dynamics", h * T * fj - xp, 0.0, 0.0)
                J = J + B[j] * qj * h * T
                Xend = Xend + Dend[j] * pts[j]
                add_path(pts[j], Vk, (k + self.tc[j]) * h)
            if k > 0:
                add_path(Xk, Vk, k * h)
            Xk = ca.SX.sym(f"X{k + 1}", nx)
            w.append(Xk)
            build.add("dynamics", Xend - Xk, 0.0, 0.0)
        self._T = T
        return w, J, Xk, Vs

    def _boundary(self, ocp, Z, par, build, Xend):
        """Terminal and scalar constraints; returns the Mayer term (one function with the terminal rows, so
        the two share their subexpressions as the NLP's derivatives see them)."""
        term = ca.Function("term", [ocp.x, ocp.z, ocp.par], [ca.vertcat(*[c.expr for c in ocp.terminal]), ocp.mayer])
        rows, mayer = term(Xend, Z, par)
        build.add_all(ocp.terminal, rows)
        if ocp.scalar:
            sc = ca.Function("sc", [ocp.z, ocp.par], [ca.vertcat(*[c.expr for c in ocp.scalar])])
            build.add_all(ocp.scalar, sc(Z, par))
        return mayer

    def _smoothing(self, ocp, Z, par, Vs, J):
        """J + the weighted integral of (dv/dtheta)^2, added term by term."""
        wsm = self._f("sm", [ocp.par], ocp.smoothing)(par)
        h = 1.0 / self.N
        for k in range(self.N - 1):
            dv = (Vs[k + 1] - Vs[k]) / (h * self._T)
            J = J + wsm * ca.sumsqr(dv) * h * self._T
        return J

    def _index_maps(self, ocp):
        """Where each point's state and each interval's control sit in the NLP's variable vector."""
        nx, nv, nz, d, N = ocp.x.numel(), ocp.v.numel(), ocp.z.numel(), self.d, self.N
        stride, base, h = nv + d * nx + nx, nz + nx, 1.0 / N
        taus, xs, vs = [0.0], [np.arange(nz, nz + nx)], []
        for k in range(N):
            o = base + k * stride
            vs.append(np.arange(o, o + nv))
            for j in range(d):
                taus.append((k + self.tc[j + 1]) * h)
                xs.append(np.arange(o + nv + j * nx, o + nv + (j + 1) * nx))
            taus.append((k + 1) * h)
            xs.append(np.arange(o + nv + d * nx, o + stride))
        self.tau = np.array(taus)
        self._xi, self._vi, self._zi = np.array(xs), np.array(vs), np.arange(nz)

    def solve(self, parameters: dict, variables: dict, x_guess, v_guess, bounds: dict | None = None,
              progress=None) -> Solution:
        """Solve for parameter values and starting variables by name; guesses x_guess(tau) -> rows, v_guess(tau_mid).

        `progress(text)`, if given, hears from IPOPT every 25 iterations.
        """
        ocp = self.ocp
        w0 = np.zeros(self.w.numel())
        w0[self._zi] = ocp.pack("variable", variables)
        w0[self._xi.reshape(-1)] = np.asarray(x_guess(self.tau)).reshape(-1)
        w0[self._vi.reshape(-1)] = np.asarray(v_guess((np.arange(self.N) + 0.5) / self.N)).reshape(-1)
        lbx, ubx = np.full(self.w.numel(), -np.inf), np.full(self.w.numel(), np.inf)
        lbx[self._zi], ubx[self._zi] = ocp.variable_bounds(bounds)
        t0 = time.perf_counter()
        self._progress.start(progress)
        try:
            r = self.solver(x0=w0, p=ocp.pack("parameter", parameters), lbg=self.lbg, ubg=self.ubg, lbx=lbx, ubx=ubx)
        finally:
            self._progress.start(None)
        wall = time.perf_counter() - t0
        st = self.solver.stats()
        wv, gv, lam = (np.array(r[k]).reshape(-1) for k in ("x", "g", "lam_g"))
        viol = np.maximum(self.lbg - gv, 0.0) + np.maximum(gv - self.ubg, 0.0)
        return Solution(
            success=bool(st["success"]), status=str(st["return_status"]), iterations=int(st["iter_count"]),
            solve_seconds=wall, tau=self.tau, x=wv[self._xi], v=wv[self._vi], z=ocp.unpack("variable", wv[self._zi]),
            cost=float(r["f"]),
            violations={n: float(viol[i].max()) for n, i in self._g_groups.items()},
            multipliers={n: float(np.abs(lam[i]).max()) for n, i in self._g_groups.items()},
        )
