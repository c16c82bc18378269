"""An optimal control problem written in its own words, and its transcriptions: collocation and B-splines.

`Ocp` declares named states, controls, free variables (such as a free horizon) and parameters,
then the dynamics, boundary conditions, path constraints and costs as CasADi SX expressions over a
normalised phase tau in [0, 1]. The transcription is chosen separately, as in rockit:
`ocp.method(Collocation(intervals=40, degree=3, scheme="legendre"))` or, for dynamics that are chains
of integrators with quadratures, `ocp.method(Spline(intervals=12))` builds one IPOPT problem that is
solved many times with different parameter values. Path constraints hold at every collocation or
Gauss point and interior node, so they hold between nodes too.
"""
from __future__ import annotations

import contextlib
import functools
import json
import signal
import threading
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from walkover.common.values import choice, integer

# scipy (0.7 s to import) is imported where it is used: the command line builds NLPs meanwhile (problem.prefetch)

SCHEMES = ("legendre", "radau")
WITHOUT_RESTORATION = (("ipopt.max_resto_iter", 0),)  # IPOPT stops where it would enter its restoration phase
REPORT_PER_SPAN = 8  # a spline solution's states are reported this many times per span (and at the Gauss points)


@dataclass
class Constraint:
    """lb <= expr <= ub with numeric bounds (put parameters into expr, not into the bounds)."""

    name: str
    expr: ca.SX
    lb: float | np.ndarray
    ub: float | np.ndarray
    ends: bool = False  # a path constraint that holds at tau = 0 and 1 too


@dataclass
class Ocp:
    """dx/dtheta = ode(x, v, z, par, tau) on theta in [0, horizon]; tau = theta / horizon is the normalised phase."""

    tau: ca.SX = field(default_factory=lambda: ca.SX.sym("tau"))
    ode: ca.SX | None = None
    horizon: ca.SX | float = 1.0
    x_initial: ca.SX | None = None  # x(0) = x_initial(z, par)
    terminal: list[Constraint] = field(default_factory=list)  # in x (meaning x(1)), z, par
    path: list[Constraint] = field(default_factory=list)  # in x, v, z, par, tau
    scalar: list[Constraint] = field(default_factory=list)  # in z, par only
    lagrange: ca.SX | float = 0.0  # integrand, integrated over theta
    mayer: ca.SX | float = 0.0  # in x (at the end), z, par
    smoothing: ca.SX | float = 0.0  # J_reg's integrand over theta, in x, v, control_rate, z, par
    outputs: dict = field(default_factory=dict)  # name -> expression in x, z, par, tau, reported with solutions
    _decl: dict = field(default_factory=lambda: {"state": [], "control": [], "variable": [], "parameter": []})
    _bounds: dict = field(default_factory=dict)
    _units: dict = field(default_factory=dict)  # a state's or a constraint's name -> the unit of its rows
    _rate: ca.SX | None = None

    # --- declarations ---
    def _declare(self, kind: str, name: str, n: int) -> ca.SX:
        if any(name == k for decls in self._decl.values() for k, _ in decls):
            raise ValueError(f"'{name}' is declared twice")
        sym = ca.SX.sym(name, n)
        self._decl[kind].append((name, sym))
        return sym

    def state(self, name: str, n: int = 1, unit: str = "") -> ca.SX:
        """A state; its unit is that of the rows the transcription writes on it ("dynamics of q")."""
        sym = self._declare("state", name, n)
        self._units[name] = unit
        return sym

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

    def output(self, name: str, expr) -> None:
        """A quantity of the solution (say, the configuration a formulation's states imply), in x, z, par, tau:
        every `Solution` reports it at its phases, so no consumer derives it again."""
        self.outputs[name] = expr

    def subject_to(self, where: str, name: str, expr, lb, ub, unit: str = "", ends: bool = False) -> None:
        """where: 'terminal' (x means x(1)), 'path' (every point inside the horizon; with `ends`, at tau = 0 and 1
        as well) or 'scalar' (variables and parameters only); `unit` is that of expr, in which a failed solve
        reports the violation. A path row is left off the ends by default because the boundary conditions fix the
        configuration there, often on a geometric row's edge (the swing foot's clearance is 0 at both ends)."""
        where = choice("where", where, ("terminal", "path", "scalar"))
        if ends and where != "path":
            raise ValueError("only a path constraint can hold at the ends as well")
        getattr(self, where).append(Constraint(name, expr, lb, ub, ends))
        self._units[name] = unit

    def at_ends(self) -> list[Constraint]:
        """The path constraints that hold at tau = 0 and 1 as well."""
        return [c for c in self.path if c.ends]

    # --- layout ---
    def unit(self, row: str) -> str:
        """The unit of a group of constraint rows: the constraint's, or for a transcription's rows on a state
        ("dynamics of q", `_Builder.add_per_state`) the state's; "" where none was declared."""
        return self._units.get(row) or self._units.get(row.rpartition(" of ")[2], "")

    def names(self, kind: str) -> list[str]:
        return [k for k, _ in self._decl[kind]]

    def sizes(self, kind: str) -> list[int]:
        return [s.numel() for _, s in self._decl[kind]]

    def stacked(self, kind: str) -> ca.SX:
        decls = self._decl[kind]
        return ca.vertcat(*[s for _, s in decls]) if decls else ca.SX(0, 1)

    @property
    def control_rate(self) -> ca.SX:
        """dv/dtheta, for the smoothing integrand (the controls are then continuous, or differenced)."""
        if self._rate is None:
            self._rate = ca.SX.sym("dv", self.v.numel())
        return self._rate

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

    def method(self, transcription: Collocation | Spline) -> TranscribedNlp:
        """Transcribe the problem; returns the built NLP, solved with `.solve(...)`."""
        return transcription.build(self)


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

    def build(self, ocp: Ocp) -> CollocationNlp:
        return CollocationNlp(ocp, self)

    def restore(self, ocp: Ocp, objects: list, library: str | None = None) -> CollocationNlp:
        return CollocationNlp.from_objects(ocp, self, objects, library)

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


@dataclass(frozen=True)
class Spline:
    """B-splines for an `Ocp` whose dynamics are chains of integrators ending in the controls, plus
    quadratures (states whose rate involves no quadrature): each chain's head is a clamped B-spline of
    `degree` on `intervals` uniform spans, so the chain's dynamics hold exactly; quadratures are integrated
    on `points` Gauss-Legendre points per span, where the path constraints hold too (and at the span ends)."""

    intervals: int = 20
    degree: int = 3
    points: int = 3
    extra: int = 0  # path constraints also at this many evenly spaced points inside each span
    ipopt: tuple = ()
    report: int = 0  # solutions report on this many evenly spaced intervals (0: REPORT_PER_SPAN per span)

    def __post_init__(self):
        integer("intervals", self.intervals, low=1, high=2000)  # one span: a Bezier polynomial
        integer("degree", self.degree, low=2, high=12)
        integer("points", self.points, low=1, high=40)
        integer("extra", self.extra, low=0, high=100)
        integer("report", self.report, low=0, high=5000)

    def build(self, ocp: Ocp) -> SplineNlp:
        return SplineNlp(ocp, self)

    def restore(self, ocp: Ocp, objects: list, library: str | None = None) -> SplineNlp:
        return SplineNlp.from_objects(ocp, self, objects, library)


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
    outputs: dict = field(default_factory=dict)  # the Ocp's outputs at tau (rows)
    # the iteration of the returned iterate, where an unconverged solve returned its best feasible one
    # (`solve(feasible=...)`); None where it returned its last
    best_iteration: int | None = None


def _violation(g: np.ndarray, lbg: np.ndarray, ubg: np.ndarray) -> np.ndarray:
    """How far each constraint row lies outside its bounds (0 where it holds), in the row's own unit."""
    return np.maximum(lbg - g, 0.0) + np.maximum(g - ubg, 0.0)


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

    def add_per_state(self, ocp: Ocp, name: str, expr, rows=None) -> None:
        """expr = 0, its rows on the stacked states `rows` (default all), grouped by state ("dynamics of q") so
        that a violation has the state's unit; the rows keep their order."""
        owner = [k for k, n in zip(ocp.names("state"), ocp.sizes("state")) for _ in range(n)]
        rows = range(len(owner)) if rows is None else rows
        start = 0
        for i in range(1, len(rows) + 1):
            if i == len(rows) or owner[rows[i]] != owner[rows[start]]:
                self.add(f"{name} of {owner[rows[start]]}", expr[start:i], 0.0, 0.0)
                start = i

    def add_all(self, constraints, values):
        o = 0
        for c in constraints:
            n = c.expr.numel()
            self.add(c.name, values[o:o + n], c.lb, c.ub)
            o += n


def _add_at_ends(ocp: Ocp, build: _Builder, Z, par, first: tuple, last: tuple) -> None:
    """The path constraints that hold at the ends too, at tau = 0 and 1 (state and control there)."""
    rows = ocp.at_ends()
    if not rows:
        return
    f_ends = ca.Function("path_at_ends", [ocp.x, ocp.v, ocp.z, ocp.par, ocp.tau], [ca.vertcat(*[c.expr for c in rows])])
    for (x, v), tau in ((first, 0.0), (last, 1.0)):
        build.add_all(rows, f_ends(x, v, Z, par, tau))


class _IterationReport(ca.Callback):
    """IPOPT's iteration callback: every `every` iterations, the objective and the worst constraint violation; it
    also stops IPOPT at one solve's own iteration limit, below the NLP's `ipopt.max_iter`, and keeps the iterate
    of least objective among those feasible to a tolerance (`start`)."""

    def __init__(self, nx: int, ng: int, np_: int, lbg, ubg, every: int = 25):
        ca.Callback.__init__(self)
        self.nx, self.ng, self.np_, self.lbg, self.ubg, self.every = nx, ng, np_, lbg, ubg, every
        self.start(None)
        self.construct("iteration_report", {})

    def start(self, report, limit: int | None = None, feasible: float | None = None) -> None:
        self.report, self.k, self.interrupted, self.limit, self.capped = report, 0, False, limit, False
        self.feasible, self.best = feasible, None  # best: (objective, iteration, x, lam_g)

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
        if self.interrupted:
            return [1]  # IPOPT stops: User_Requested_Stop
        self.k += 1
        if self.limit is not None and self.k > self.limit:  # IPOPT calls back at iteration 0 too
            self.capped = True
            return [1]
        reporting = self.report is not None and self.k % self.every == 0
        if reporting or self.feasible is not None:
            out = ca.nlpsol_out()
            g, f = np.array(arg[out.index("g")]).reshape(-1), float(arg[out.index("f")])
            worst = float(_violation(g, self.lbg, self.ubg).max(initial=0.0))
            if self.feasible is not None and worst <= self.feasible and (self.best is None or f < self.best[0]):
                self.best = (f, self.k - 1, np.array(arg[out.index("x")]).reshape(-1),
                             np.array(arg[out.index("lam_g")]).reshape(-1))
            if reporting:
                self.report(f"    IPOPT iteration {self.k}: objective {f:.6g}, largest constraint violation {worst:.3g}")
        return [0]


@contextlib.contextmanager
def _stopped_by_interrupt(report: _IterationReport):
    """Ctrl-C during a solve stops IPOPT at its next iteration, and KeyboardInterrupt is raised once it has
    returned: raised inside IPOPT's callback, CasADi would swallow it and the solve (and the run) went on.
    Only where Ctrl-C means KeyboardInterrupt, in the main thread (the only one signals reach)."""
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield
        return

    def stop(_signum, _frame):
        report.interrupted = True

    signal.signal(signal.SIGINT, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if report.interrupted:
        raise KeyboardInterrupt


def _outputs(ocp: Ocp, x: np.ndarray, z: np.ndarray, par: np.ndarray, tau: np.ndarray) -> dict:
    """The Ocp's outputs at each reported phase, as rows."""
    out = {}
    for name, expr in ocp.outputs.items():
        f = ca.Function(name, [ocp.x, ocp.z, ocp.par, ocp.tau], [expr]).map(len(tau))
        out[name] = np.array(f(x.T, np.tile(z[:, None], len(tau)), np.tile(par[:, None], len(tau)), tau[None, :])).T
    return out


def _f(name, args, expr) -> ca.Function:
    return ca.Function(name, args, [expr])


def _boundary(ocp, Z, par, build, Xend):
    """Terminal and scalar constraints; returns the Mayer term (one function with the terminal rows, so
    the two share their subexpressions as the NLP's derivatives see them)."""
    term = ca.Function("term", [ocp.x, ocp.z, ocp.par], [ca.vertcat(*[c.expr for c in ocp.terminal]), ocp.mayer])
    rows, mayer = term(Xend, Z, par)
    build.add_all(ocp.terminal, rows)
    if ocp.scalar:
        sc = ca.Function("sc", [ocp.z, ocp.par], [ca.vertcat(*[c.expr for c in ocp.scalar])])
        build.add_all(ocp.scalar, sc(Z, par))
    return mayer


class TranscribedNlp:
    """One IPOPT problem built from an `Ocp`, solved many times; subclasses lay out the decision variables.

    What a solve needs besides the `Ocp` (the NLP's expression graph, bounds, layout) can be saved as a list
    of CasADi objects and restored without rebuilding (see nlp_cache)."""

    ocp: Ocp
    tau: np.ndarray  # the phases where solutions report their states
    N: int
    _arrays: tuple = ("lbg", "ubg", "tau", "_zi")  # numeric layout, saved as DMs
    _functions: tuple = ("_nlp",)  # CasADi Functions
    _meta: tuple = ("N", "n_w", "_g_groups")  # plain values, saved as JSON

    def _finish(self, build: _Builder, w: ca.SX, par: ca.SX, J: ca.SX) -> None:
        # the robot's parameters enter every point alike: common subexpressions shrink the graphs IPOPT evaluates
        f, g = ca.cse([J, ca.vertcat(*build.g)])
        self._nlp = ca.Function("nlp", [w, par], [f, g], ["x", "p"], ["f", "g"])
        self.n_w = w.numel()
        self._g_groups = build.groups
        self.lbg, self.ubg = np.concatenate(build.lbg), np.concatenate(build.ubg)
        self._make_solver()

    def _make_solver(self, library: str | None = None) -> None:
        """IPOPT on this NLP: CasADi derives the derivatives IPOPT calls, or, given a `library` compiled from
        them (`compiled_functions`), loads them ready-made, which takes milliseconds instead of a second."""
        self._progress = _IterationReport(self.n_w, len(self.lbg), self._nlp.numel_in(1), self.lbg, self.ubg)
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-9,
                "ipopt.max_iter": 400, "ipopt.mu_strategy": "adaptive", "iteration_callback": self._progress,
                **dict(self.method.ipopt)}
        nlp = self._nlp
        if library is not None:
            nlp = ca.external("nlp", library)
            opts.update({option: ca.external(name, library) for name, option in self._derivatives().items()})
            # without derivatives of `nlp` CasADi cannot form the Lagrangian's gradient it would recompute f, g and
            # the bound multipliers with; IPOPT's own final f, g and multipliers are returned instead
            opts.update(no_nlp_grad=True, calc_f=False, calc_g=False, calc_lam_x=False, calc_lam_p=False)
        self._nlpsol, self._variants = (nlp, opts), {}
        self.solver = ca.nlpsol("gait", "ipopt", nlp, opts)

    def _solver_with(self, options: tuple):
        """This IPOPT with some of its options changed, as (key, value) pairs, made on first use from the derivative
        functions `solver` already has, so nothing is derived again."""
        if not options:
            return self.solver
        if options not in self._variants:
            nlp, opts = self._nlpsol
            derived = {option: self.solver.get_function(name) for name, option in self._derivatives().items()}
            self._variants[options] = ca.nlpsol("gait", "ipopt", nlp, {**opts, **derived, **dict(options)})
        return self._variants[options]

    def _derivatives(self) -> dict:
        """IPOPT's derivative functions as CasADi names them, and the nlpsol option that supplies each."""
        exact = dict(self.method.ipopt).get("ipopt.hessian_approximation", "exact") == "exact"
        return {"nlp_grad_f": "grad_f", "nlp_jac_g": "jac_g", **({"nlp_hess_l": "hess_lag"} if exact else {})}

    def compiled_functions(self) -> list:
        """What a compiled library of this NLP holds: the NLP (f, g) and the derivatives IPOPT calls, as
        CasADi derived them for this solver."""
        return [self._nlp] + [self.solver.get_function(name) for name in self._derivatives()]

    def to_objects(self) -> list:
        """The built NLP as CasADi-serializable objects (restored by `from_objects`)."""
        arrays = [np.asarray(getattr(self, k)) for k in self._arrays]
        meta = {**{k: getattr(self, k) for k in self._meta},
                "_layout": [[list(a.shape), a.dtype.kind == "i"] for a in arrays]}
        return [json.dumps(meta)] + [getattr(self, k) for k in self._functions] + [ca.DM(a.astype(float)) for a in arrays]

    @classmethod
    def from_objects(cls, ocp: Ocp, method, objects: list, library: str | None = None) -> TranscribedNlp:
        self = cls.__new__(cls)
        self.ocp, self.method = ocp, method
        meta, rest = json.loads(objects[0]), objects[1:]
        for k in cls._meta:
            setattr(self, k, meta[k])
        for k, f in zip(cls._functions, rest):
            setattr(self, k, f)
        for k, a, (shape, integral) in zip(cls._arrays, rest[len(cls._functions):], meta["_layout"]):
            arr = np.array(a).reshape(shape)  # DMs are matrices: back to the saved shape and kind
            setattr(self, k, arr.astype(int) if integral else arr)
        self._restore()
        self._make_solver(library)
        return self

    def _restore(self) -> None:
        """Derived attributes after `from_objects`."""

    def _initial(self, w0: np.ndarray, z0: np.ndarray, par: np.ndarray, x_guess, v_guess) -> None:
        """Fill the trajectory part of the start w0 from the guesses."""
        raise NotImplementedError

    def _trajectory(self, wv: np.ndarray, par: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States at self.tau (rows) and controls at the interval midpoints from a solution vector."""
        raise NotImplementedError

    def solve(self, parameters: dict, variables: dict, x_guess, v_guess, bounds: dict | None = None,
              progress=None, max_iterations: int | None = None, feasible: float | None = None,
              restoration: bool = True, ipopt: tuple = ()) -> Solution:
        """Solve for parameter values and starting variables by name; guesses x_guess(tau) -> rows, v_guess(tau_mid).

        `progress(text)`, if given, hears from IPOPT every 25 iterations. `max_iterations`: this solve's iteration
        limit, if below the NLP's; a solve stopped there ends as IPOPT's own limit does, Maximum_Iterations_Exceeded.
        `feasible`: a solve that does not converge returns, instead of its last iterate, the iterate of least
        objective among those with every constraint met to this (in each row's unit), if there is one and the last
        is not better (`Solution.best_iteration` says which). `restoration=False`: the solve ends where IPOPT would
        enter its restoration phase, with the status Stopped_At_Restoration_Phase. `ipopt`: IPOPT options of this
        solve alone, as (key, value) pairs (say, another start for the multipliers, or an `ipopt.max_iter` above the NLP's).
        """
        ocp = self.ocp
        par = ocp.pack("parameter", parameters)
        w0 = np.zeros(self.n_w)
        w0[self._zi] = ocp.pack("variable", variables)
        self._initial(w0, w0[self._zi], par, x_guess, v_guess)
        lbx, ubx = np.full(self.n_w, -np.inf), np.full(self.n_w, np.inf)
        lbx[self._zi], ubx[self._zi] = ocp.variable_bounds(bounds)
        options = tuple(ipopt) + (() if restoration else WITHOUT_RESTORATION)
        solver = self._solver_with(options)
        max_iter = dict(options).get("ipopt.max_iter", self._nlpsol[1]["ipopt.max_iter"])  # this solve's own
        t0 = time.perf_counter()
        self._progress.start(progress, max_iterations, feasible)
        try:
            with _stopped_by_interrupt(self._progress):
                r = solver(x0=w0, p=par, lbg=self.lbg, ubg=self.ubg, lbx=lbx, ubx=ubx)
        finally:
            capped, best = self._progress.capped, self._progress.best
            self._progress.start(None)
        wall = time.perf_counter() - t0
        st = solver.stats()
        success = bool(st["success"]) and not capped
        status = "Maximum_Iterations_Exceeded" if capped else str(st["return_status"])
        if not restoration and status == "Maximum_Iterations_Exceeded" and st["iter_count"] < max_iter:
            # IPOPT reports its restoration limit as its iteration limit
            status = "Stopped_At_Restoration_Phase"
        wv, gv, lam = (np.array(r[k]).reshape(-1) for k in ("x", "g", "lam_g"))
        viol = _violation(gv, self.lbg, self.ubg)
        f, best_iteration = float(r["f"]), None
        if not success and best is not None and (viol.max(initial=0.0) > feasible or best[0] < f):
            f_best, g_best = (np.array(v).reshape(-1) for v in self._nlp(best[2], par))  # evaluated again
            v_best = _violation(g_best, self.lbg, self.ubg)
            if v_best.max(initial=0.0) <= feasible:
                wv, gv, lam, viol, f, best_iteration = best[2], g_best, best[3], v_best, float(f_best[0]), best[1]
        x, v = self._trajectory(wv, par)
        z = wv[self._zi]
        return Solution(
            success=success,
            status=status, iterations=int(st["iter_count"]),
            solve_seconds=wall, tau=self.tau, x=x, v=v, z=ocp.unpack("variable", z),
            cost=f,
            violations={n: float(viol[i].max()) for n, i in self._g_groups.items()},
            multipliers={n: float(np.abs(lam[i]).max()) for n, i in self._g_groups.items()},
            outputs=_outputs(ocp, x, z, par, self.tau), best_iteration=best_iteration,
        )


class CollocationNlp(TranscribedNlp):
    """An `Ocp` transcribed by `Collocation`: states and controls at the points are the decision variables."""

    _arrays = (*TranscribedNlp._arrays, "_xi", "_vi")

    def __init__(self, ocp: Ocp, method: Collocation):
        self.ocp, self.method = ocp, method
        self.N, self.d = method.intervals, method.degree
        self.tc, C, Dend, B = method.coefficients()
        Z, par = ca.SX.sym("Z", ocp.z.numel()), ca.SX.sym("P", ocp.par.numel())
        build = _Builder()
        w, J, Xend, Vs, Xs = self._intervals(ocp, Z, par, build, C, Dend, B)
        J = J + _boundary(ocp, Z, par, build, Xend)
        J = self._smoothing(ocp, Z, par, Vs, Xs, J)
        self._index_maps(ocp)
        self._finish(build, ca.vertcat(*w), par, J)

    def _intervals(self, ocp, Z, par, build, C, Dend, B):
        """Decision variables and collocation equations interval by interval, in the NLP's variable order."""
        nx, nv, d, N = ocp.x.numel(), ocp.v.numel(), self.d, self.N
        args = [ocp.x, ocp.v, ocp.z, ocp.par]
        f_ode = ca.Function("ode", args + [ocp.tau], [ocp.ode, ocp.lagrange])
        f_path = ca.Function("path", args + [ocp.tau], [ca.vertcat(*[c.expr for c in ocp.path])])
        T = _f("T", [ocp.z, ocp.par], ocp.horizon)(Z, par)
        h = 1.0 / N
        Xk = ca.SX.sym("X0", nx)
        w, J, Vs, Xs = [Z, Xk], 0.0, [], [Xk]
        build.add_per_state(ocp, "initial state", Xk - _f("x0", [ocp.z, ocp.par], ocp.x_initial)(Z, par))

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
                fj, qj = f_ode(pts[j], Vk, Z, par, (k + self.tc[j]) * h)
                build.add_per_state(ocp, "dynamics", h * T * fj - xp)
                J = J + B[j] * qj * h * T
                Xend = Xend + Dend[j] * pts[j]
                add_path(pts[j], Vk, (k + self.tc[j]) * h)
            if k > 0:
                add_path(Xk, Vk, k * h)
            Xk = ca.SX.sym(f"X{k + 1}", nx)
            w.append(Xk)
            Xs.append(Xk)
            build.add_per_state(ocp, "dynamics", Xend - Xk)
        _add_at_ends(ocp, build, Z, par, (Xs[0], Vs[0]), (Xk, Vs[-1]))
        self._T = T
        return w, J, Xk, Vs, Xs

    def _smoothing(self, ocp, Z, par, Vs, Xs, J):
        """J + the integral of the smoothing integrand, the controls' rate differenced between intervals."""
        sm = ca.Function("sm", [ocp.x, ocp.v, ocp.control_rate, ocp.z, ocp.par], [ocp.smoothing])
        h = 1.0 / self.N
        for k in range(self.N - 1):
            dv = (Vs[k + 1] - Vs[k]) / (h * self._T)
            J = J + sm(Xs[k + 1], Vs[k], dv, Z, par) * h * self._T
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

    def _initial(self, w0, z0, par, x_guess, v_guess) -> None:
        w0[self._xi.reshape(-1)] = np.asarray(x_guess(self.tau)).reshape(-1)
        w0[self._vi.reshape(-1)] = np.asarray(v_guess((np.arange(self.N) + 0.5) / self.N)).reshape(-1)

    def _trajectory(self, wv, par):
        return wv[self._xi], wv[self._vi]


def integrator_chains(ocp: Ocp) -> tuple[list[tuple[list[int], int]], list[int]]:
    """The Ocp's dynamics as chains x_a' = x_b, ..., x_c' = v_k (states in order, control index) and the
    remaining quadrature states, whose rates must not involve one another; ValueError otherwise."""
    x, v, ode = ocp.x, ocp.v, ocp.ode
    nx, nv = x.numel(), v.numel()
    succ = {}
    for i in range(nx):
        for kind, sym, n in (("x", x, nx), ("v", v, nv)):
            for j in range(n):
                if ca.is_equal(ode[i], sym[j]):
                    succ[i] = (kind, j)
    targets = {j for kind, j in succ.values() if kind == "x"}
    chains = []
    for head in (i for i in succ if i not in targets):
        states, i = [head], head
        while succ[i][0] == "x":
            i = succ[i][1]
            if i not in succ:
                raise ValueError(f"state {ocp.names('state')} #{i} ends a chain without reaching a control")
            states.append(i)
        chains.append((states, succ[i][1]))
    quadratures = [i for i in range(nx) if i not in succ]
    if sorted(k for _, k in chains) != list(range(nv)):
        raise ValueError("the spline transcription needs each control at the end of exactly one chain of integrators")
    coupled = [i for i in quadratures if ca.depends_on(ode[i], x[quadratures])]
    if coupled:
        raise ValueError(f"state(s) {coupled} are neither in a chain of integrators nor quadratures (their rates "
                         "depend on such states): the spline transcription cannot carry them; use Collocation")
    return chains, quadratures


class SplineNlp(TranscribedNlp):
    """An `Ocp` transcribed by `Spline`: the decision variables are the free variables and the chains'
    B-spline coefficients; states, controls and quadratures at the points are expressions of them."""

    _functions = (*TranscribedNlp._functions, "_traj", "_Tf")
    _meta = (*TranscribedNlp._meta, "chains", "quadratures")

    def __init__(self, ocp: Ocp, method: Spline):
        self.ocp, self.method = ocp, method
        self.N, p, d = method.intervals, method.degree, method.points
        self.chains, self.quadratures = integrator_chains(ocp)
        if any(len(states) >= p for states, _ in self.chains):
            raise ValueError(f"a B-spline of degree {p} cannot carry a chain of {max(len(s) for s, _ in self.chains)} "
                             "integrators and the derivative of its control: raise the degree")
        nx, nv, N = ocp.x.numel(), ocp.v.numel(), self.N
        gauss = _gauss_points(d)
        _, B = _gauss_integration(gauss)
        points = np.r_[0.0, np.concatenate([np.r_[(k + gauss) / N, (k + 1) / N] for k in range(N)])]
        mid = (np.arange(N) + 0.5) / N
        self._restore()
        basis = self._basis

        def design(tau, r):
            return ca.DM(basis(tau, nu=r))

        Z, par = ca.SX.sym("Z", ocp.z.numel()), ca.SX.sym("P", ocp.par.numel())
        coef = [ca.SX.sym(f"c{k}", self._nc) for k in range(len(self.chains))]
        T = _f("T", [ocp.z, ocp.par], ocp.horizon)(Z, par)
        self._Tf = ca.Function("T", [Z, par], [T])

        def chain_values(tau):
            """States (chains only; quadratures zero), controls and the controls' rates at phases tau (rows)."""
            X, Vc, rate = ca.SX.zeros(len(tau), nx), ca.SX.zeros(len(tau), nv), ca.SX.zeros(len(tau), nv)
            for (states, k), c in zip(self.chains, coef):
                for r, i in enumerate(states):
                    X[:, i] = ca.mtimes(design(tau, r), c) / T**r
                Vc[:, k] = ca.mtimes(design(tau, len(states)), c) / T ** len(states)
                rate[:, k] = ca.mtimes(design(tau, len(states) + 1), c) / T ** (len(states) + 1)
            return X, Vc, rate

        f_ode = ca.Function("ode", [ocp.x, ocp.v, ocp.z, ocp.par, ocp.tau], [ocp.ode, ocp.lagrange])
        f_path = ca.Function("path", [ocp.x, ocp.v, ocp.z, ocp.par, ocp.tau],
                             [ca.vertcat(*[c.expr for c in ocp.path])])
        sm = ca.Function("sm", [ocp.x, ocp.v, ocp.control_rate, ocp.z, ocp.par], [ocp.smoothing])
        x0 = _f("x0", [ocp.z, ocp.par], ocp.x_initial)(Z, par)
        h, quad = 1.0 / N, self.quadratures
        # each span: the rates of the quadratures and the integrands at its Gauss points, and the quadratures'
        # values at its start
        g_tau = np.concatenate([(k + gauss) / N for k in range(N)])
        Xg, Vg, rate_g = chain_values(g_tau)
        starts, rates, J = [x0[quad]], [], 0.0
        for k in range(N):
            rk, lk = [], []
            for j in range(d):
                i = k * d + j
                f_i, l_i = f_ode(Xg[i, :].T, Vg[i, :].T, Z, par, g_tau[i])
                rk.append(f_i[quad])
                lk.append(l_i)
            rates.append(rk)
            starts.append(starts[-1] + h * T * sum(B[r] * rk[r] for r in range(d)))
            J = J + h * T * sum(B[r] * lk[r] for r in range(d))

        def states(tau):
            """All states and the controls at phases tau: chains from the splines, quadratures integrated on the
            Gauss points' interpolant of their rates."""
            X, Vc, _ = chain_values(tau)
            span = [min(int(t * N), N - 1) for t in tau]
            A, _ = _gauss_integration(gauss, np.array([t * N - k for t, k in zip(tau, span)]))
            for i, (a, k) in enumerate(zip(A, span)):
                X[i, quad] = (starts[k] + h * T * sum(a[r] * rates[k][r] for r in range(d))).T
            return X, Vc

        build = _Builder()
        chain_states = [i for chain, _ in self.chains for i in chain]
        X, Vc = states(points)
        build.add_per_state(ocp, "initial state", X[0, chain_states].T - x0[chain_states], chain_states)
        path_tau = np.unique(np.r_[points, np.linspace(0.0, 1.0, (method.extra + 1) * N + 1)])[1:-1]
        Xp, Vp = states(path_tau)
        for i in range(len(path_tau)):
            build.add_all(ocp.path, f_path(Xp[i, :].T, Vp[i, :].T, Z, par, path_tau[i]))
        Xe, Ve = states(np.array([0.0, 1.0]))
        _add_at_ends(ocp, build, Z, par, (Xe[0, :].T, Ve[0, :].T), (Xe[1, :].T, Ve[1, :].T))
        J = J + _boundary(ocp, Z, par, build, X[-1, :].T)
        # the smoothing integrand on the Gauss points: exact where the control's rate is a polynomial of degree
        # below d on each span
        Xg, _ = states(g_tau)
        for m in range(N):
            J = J + h * T * sum(B[j] * sm(Xg[m * d + j, :].T, Vg[m * d + j, :].T, rate_g[m * d + j, :].T, Z, par)
                                for j in range(d))
        w = ca.vertcat(Z, *coef)
        self._zi = np.arange(Z.numel())
        # solutions report on a finer grid than the constraints' points, so smoothing them loses nothing
        self.tau = np.unique(np.r_[points, np.linspace(0.0, 1.0, (method.report or REPORT_PER_SPAN * N) + 1)])
        X, _ = states(self.tau)
        _, Vmid, _ = chain_values(mid)
        self._traj = ca.Function("trajectory", [w, par], [X, Vmid])
        self._finish(build, w, par, J)

    def _restore(self) -> None:
        p = self.method.degree
        knots = np.r_[np.zeros(p), np.linspace(0.0, 1.0, self.N + 1), np.ones(p)]
        self._nc = self.N + p
        from scipy.interpolate import BSpline

        self._basis = BSpline(knots, np.eye(self._nc), p)

    def _initial(self, w0, z0, par, x_guess, v_guess) -> None:
        """Each chain's coefficients by least squares on the guessed head and its first derivative."""
        T = float(self._Tf(z0, par))
        tau = np.linspace(0.0, 1.0, 8 * self.N + 1)
        xg = np.asarray(x_guess(tau))
        o = self._zi.size
        for states, _ in self.chains:
            rows = [self._basis(tau, nu=r) / T**r for r in range(min(2, len(states)))]
            rhs = [xg[:, i] for i in states[:len(rows)]]
            w0[o:o + self._nc] = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)[0]
            o += self._nc

    def _trajectory(self, wv, par):
        X, Vmid = self._traj(wv, par)
        return np.array(X), np.array(Vmid)


def _gauss_points(d: int) -> np.ndarray:
    """The d Gauss-Legendre points on [0, 1] (CasADi's up to 9, NumPy's beyond)."""
    if d <= 9:
        return np.array(ca.collocation_points(d, "legendre"))
    return 0.5 * (np.polynomial.legendre.leggauss(d)[0] + 1.0)


def _gauss_integration(points: np.ndarray, at: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A[j, r] = integral from 0 to at[j] (default: the points) and B[r] = integral from 0 to 1 of the r-th
    Lagrange basis polynomial on the points: a quadrature's values there and at the span's end."""
    integrals = _lagrange_integrals(tuple(points.tolist()))
    at = points if at is None else at
    A = np.stack([integral(at) - integral(0.0) for integral in integrals], axis=-1)
    return A, np.array([integral(1.0) - integral(0.0) for integral in integrals])


@functools.lru_cache(maxsize=16)
def _lagrange_integrals(points: tuple) -> tuple:
    """The antiderivatives of the Lagrange basis polynomials on the points (a Bezier transcription asks for them at
    hundreds of phases: built once)."""
    d, integrals = len(points), []
    for r in range(d):
        poly = np.poly1d([1.0])
        for m in range(d):
            if m != r:
                poly *= np.poly1d([1.0, -points[m]]) / (points[r] - points[m])
        integrals.append(np.polyint(poly))
    return tuple(integrals)
