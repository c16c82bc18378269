"""Synthesis meets G.A-G.C after smoothing, across apertures, slopes and parameter sets."""
import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from walkover.gait.checks import check_gait
from walkover.synthesis.synthesize import SynthesisError, synthesize
from walkover.theory.params import Params
from walkover.theory.vcg import admissible_tangents, endpoint_data, proposition1

GAITS = ["gait_j1", "gait_j2", "gait_uphill", "gait_lc", "gait_paper"]


@pytest.mark.parametrize("name", GAITS)
def test_gait_meets_specifications_after_smoothing(name, request):
    g = request.getfixturevalue(name)
    report = check_gait(g)
    assert report.passed, report.text()
    assert 0 < g.eigenvalue < 1 and g.delta > 0
    th = np.linspace(0, g.theta_b, 8001)[1:-1]
    q = g.curve.sigma(th)
    heights = np.array([g.model.swing_foot_height(x) for x in q[::10]])
    assert heights.min() > 0  # swing foot above the ground between impacts
    assert np.all(q[:, 0] > 0) and np.all(q[:, 0] < math.pi)


@pytest.mark.parametrize("name", ["gait_j1", "gait_j2", "gait_uphill"])
def test_free_horizon_of_optimizer_matches_closed_form_theta_b(name, request):
    g = request.getfixturevalue(name)
    assert g.solver["theta_b_optimizer"] == pytest.approx(proposition1(g.params, g.beta).theta_b, abs=1e-6)


def test_j2_gives_faster_convergence_than_j1(gait_j1, gait_j2):
    assert gait_j2.eigenvalue < gait_j1.eigenvalue


def test_uphill_gait_has_slope(gait_uphill):
    assert gait_uphill.params.slope_deg == 2.0 and check_gait(gait_uphill).passed


@pytest.mark.parametrize("beta", [30, 40, 50, 60])
def test_apertures_of_fig11(beta):
    g = synthesize(Params(), beta, "J1")
    assert check_gait(g).passed


def test_fixed_tangent_is_honoured():
    g = synthesize(Params(), 45, "J1", tangent=160.0)
    assert g.tangent_deg == pytest.approx(160.0)
    assert check_gait(g).passed


def test_no_gait_when_proposition2_set_is_empty():
    with pytest.raises(SynthesisError) as e:
        synthesize(Params(), 90, "J1")
    assert e.value.code == 3 and "Proposition 2" in str(e.value)


def test_inadmissible_tangent_names_the_condition():
    with pytest.raises(SynthesisError) as e:
        synthesize(Params(), 45, "J1", tangent=250.0)
    ep = endpoint_data(Params(), math.radians(45), math.radians(250.0))
    failing = [k for k, v in ep.conditions.items() if (v <= 0 if k.startswith("23") else v < 0)]
    assert e.value.code == 3 and failing
    assert all(f"({k})" in str(e.value) for k in failing)


def test_impossible_clearance_fails_with_solver_status():
    from walkover.synthesis.synthesize import Margins

    with pytest.raises(SynthesisError) as e:
        synthesize(Params(), 45, "J1", margins=Margins(clearance=3.0))
    assert e.value.code == 4 and "swing-foot clearance" in str(e.value)


@pytest.mark.parametrize("kw,match", [({"beta_deg": 0}, "beta"), ({"cost": "J3"}, "cost"), ({"nodes": 3}, "nodes"),
                                       ({"relabel": "mirror"}, "relabel")])
def test_bad_arguments(kw, match):
    args = {"params": Params(), "beta_deg": 45, **kw}
    with pytest.raises(ValueError, match=match):
        synthesize(**args)


def test_legendre_and_radau_transcriptions_give_the_same_gait(gait_j1):
    """The transcription is a choice, not part of the problem: two schemes converge to one gait."""
    radau = synthesize(Params(), 45.0, "J1", scheme="radau")
    assert radau.solver["transcription"] == "radau collocation"
    assert abs(radau.tangent_deg - gait_j1.tangent_deg) < 0.05
    assert abs(radau.theta_dot_b / gait_j1.theta_dot_b - 1) < 1e-3
    assert abs(radau.eigenvalue - gait_j1.eigenvalue) < 1e-3
    assert np.abs(radau.curve.sigma(gait_j1.theta) - gait_j1.q).max() < 5e-3


@pytest.fixture(scope="module")
def gait_spline():
    return synthesize(Params(), 45.0, "J1", scheme="spline")


def test_graph_formulation_on_bsplines_gives_the_same_gait(gait_j1, gait_spline):
    """Two formulations (the extended VCG (38) collocated; q2(theta) in the commuting coordinates as a B-spline,
    with theta_b and q1 in closed form) and two transcriptions, one problem: one optimum."""
    s = gait_spline
    assert s.solver["transcription"] == "B-splines of the graph formulation" and check_gait(s).passed
    assert abs(s.tangent_deg - gait_j1.tangent_deg) < 0.05
    assert abs(s.eigenvalue - gait_j1.eigenvalue) < 1e-3
    assert abs(s.solver["objective"] / gait_j1.solver["objective"] - 1) < 5e-3  # J1 + J_reg
    assert abs(s.theta_dot_b / gait_j1.theta_dot_b - 1) < 5e-3
    assert np.abs(s.curve.sigma(gait_j1.theta) - gait_j1.q).max() < 5e-2  # rad; 0.0375 measured


def test_spline_transcription_needs_integrator_chains():
    from walkover.synthesis.ocp import Spline, integrator_chains
    from walkover.synthesis.problem import gait_problem, graph_problem

    chains, quadratures = integrator_chains(graph_problem("physical", True))
    assert chains == [([0, 1], 0)] and quadratures == [2]  # q2' = w, w' = a; V a quadrature
    # (38): q' = f + g(q) u is no chain of integrators
    with pytest.raises(ValueError, match="neither in a chain of integrators nor quadratures"):
        gait_problem("physical", True).method(Spline(10))


@pytest.mark.parametrize("scheme", ["spline", "legendre"])
def test_a_cached_nlp_solves_exactly_as_the_built_one(tmp_path, monkeypatch, scheme):
    """The disk cache restores the expression graph the build made: the same solution to the last bit, and an
    unreadable entry is rebuilt."""
    import walkover.synthesis.synthesize as S
    from walkover.synthesis import nlp_cache
    from walkover.synthesis.ocp import Collocation, Spline
    from walkover.synthesis.problem import gait_problem, graph_problem

    monkeypatch.setenv("WALKOVER_CACHE_DIR", str(tmp_path))
    ocp, method = ((graph_problem("physical", True), Spline(10, 3, 3, 2)) if scheme == "spline" else
                   (gait_problem("physical", True), Collocation(10)))
    built = nlp_cache.build(ocp, method, ("test",))
    [entry] = list(tmp_path.iterdir())
    restored = nlp_cache.build(ocp, method, ("test",))
    assert restored is not built and type(restored) is type(built)
    sols = []
    for nlp in (built, restored):
        monkeypatch.setattr(S, "transcription", lambda *a, nlp=nlp: nlp)
        sols.append(S._synthesize(Params(), 45.0, "J1", "auto", 10, "physical", S.Margins(), S.NO_BUDGETS,
                                  scheme)[1])
    assert np.array_equal(sols[0].x, sols[1].x) and sols[0].cost == sols[1].cost
    long_ago = entry.stat().st_mtime - 40 * 86400.0
    os.utime(entry, (long_ago, long_ago))
    nlp_cache.build(ocp, method, ("test",))
    assert entry.stat().st_mtime > long_ago + 39 * 86400.0  # a load marks the entry used (cache clear --unused-for)
    entry.write_bytes(entry.read_bytes()[:1000])  # a truncated entry
    again = nlp_cache.build(ocp, method, ("test",))
    assert again.n_w == built.n_w and entry.stat().st_size > 1000


def test_a_load_marks_envelope_bounds_and_native_libraries_used(tmp_path, monkeypatch):
    """What `cache clear --unused-for` goes by: reading a kept envelope bound, or loading a native library built
    before, renews the file's time, so only what no run loads ages."""
    import casadi as ca

    from walkover.common.compiled import build_library
    from walkover.synthesis import nlp_cache

    monkeypatch.setenv("WALKOVER_CACHE_DIR", str(tmp_path))
    path = nlp_cache.entry_path(("test",), "envelope", ".json")
    nlp_cache.save_json(path, [0.5, "why"])
    x = ca.SX.sym("x")
    assert build_library("twice", [ca.Function("twice", [x], [2 * x])]) is not None
    [library] = tmp_path.glob("twice-*.so")
    long_ago = time.time() - 40 * 86400.0
    for f in (path, library):
        os.utime(f, (long_ago, long_ago))
    assert nlp_cache.load_json(path) == [0.5, "why"]
    assert build_library("twice", [ca.Function("twice", [x], [2 * x])]) is not None
    assert path.stat().st_mtime > long_ago + 39 * 86400.0 and library.stat().st_mtime > long_ago + 39 * 86400.0


def test_a_solve_with_ipopt_options_of_its_own_reaches_the_same_optimum_and_leaves_the_nlp_as_it_was():
    """The eased retries start IPOPT's bound multipliers at 1 instead of the paper's problem's 0.1, and step the
    constraints' multipliers by the primal step (`problem.EASED_IPOPT`): another path to the same J1 optimum at
    45 deg, and the NLP's own solver is untouched."""
    import walkover.synthesis.synthesize as S
    from walkover.synthesis.problem import EASED_IPOPT, transcription

    nlp = transcription("physical", True, 10)
    own = nlp.solver
    runs = [S._synthesize(Params(), 45.0, "J1", "auto", 10, "physical", S.Margins(), S.NO_BUDGETS, "legendre",
                          limits=limits)[1] for limits in (None, {"ipopt": EASED_IPOPT["legendre"]}, None)]
    assert all(r.success for r in runs) and nlp.solver is own
    assert runs[0].iterations == runs[2].iterations != runs[1].iterations  # the options were this solve's alone
    assert runs[1].cost == pytest.approx(runs[0].cost, rel=1e-9)
    for k in ("theta_b", "V_b", "phi_free"):
        assert runs[1].z[k] == pytest.approx(runs[0].z[k], rel=1e-7, abs=1e-9)


def test_a_compiled_nlp_solves_exactly_as_the_derived_one(tmp_path, monkeypatch):
    """The NLP and IPOPT's derivatives compiled to C (`walkover cache build`) are CasADi's own expressions run as
    machine code instead of by CasADi's virtual machine: the same solution to the last bit. A library that does
    not load is passed over, and the derivatives are derived again."""
    import walkover.synthesis.synthesize as S
    from walkover.synthesis import nlp_cache
    from walkover.synthesis.ocp import WITHOUT_RESTORATION, Collocation
    from walkover.synthesis.problem import gait_problem

    if nlp_cache.compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("WALKOVER_CACHE_DIR", str(tmp_path))
    ocp, method = gait_problem("physical", True), Collocation(10)
    derived = nlp_cache.build(ocp, method, ("test",))
    [row] = nlp_cache.compile_libraries([derived])
    assert row["status"] == "compiled", row
    compiled = nlp_cache.build(ocp, method, ("test",))
    assert compiled.solver.get_function("nlp_jac_g").class_name() == "External"
    assert derived.solver.get_function("nlp_jac_g").class_name() == "SXFunction"
    assert compiled._solver_with(WITHOUT_RESTORATION).get_function("nlp_jac_g").class_name() == "External"
    sols = []
    for nlp in (derived, compiled):
        monkeypatch.setattr(S, "transcription", lambda *a, nlp=nlp: nlp)
        sols.append(S._synthesize(Params(), 45.0, "J1", "auto", 10, "physical", S.Margins(), S.NO_BUDGETS,
                                  "legendre")[1])
    assert sols[0].success and sols[0].iterations == sols[1].iterations
    assert np.array_equal(sols[0].x, sols[1].x) and np.array_equal(sols[0].v, sols[1].v)
    assert sols[0].z == sols[1].z and sols[0].violations == sols[1].violations
    assert nlp_cache.compile_libraries([compiled])[0]["status"] == "already compiled"
    broken = tmp_path / "broken.so"  # replaced as the cache replaces files: the loaded library stays mapped
    broken.write_bytes(b"not a shared library")
    broken.replace(row["library"])
    probe = ("from walkover.synthesis import nlp_cache; from walkover.synthesis.ocp import Collocation; "
             "from walkover.synthesis.problem import gait_problem; nlp = nlp_cache.build(gait_problem('physical', "
             "True), Collocation(10), ('test',)); print(nlp.solver.get_function('nlp_jac_g').class_name())")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)  # a new process:
    assert out.stdout.split()[-1] == "SXFunction"  # this one keeps the library it loaded under that name


def test_one_solves_iteration_limit_stops_ipopt_where_its_own_limit_would(tmp_path, monkeypatch):
    """`TranscribedNlp.solve(max_iterations=k)` (the callback stops IPOPT) ends at the iterate IPOPT's own
    `ipopt.max_iter` = k ends at, bit for bit, and reports it alike; without it the same NLP converges."""
    import walkover.synthesis.synthesize as S
    from walkover.synthesis import nlp_cache
    from walkover.synthesis.ocp import Collocation
    from walkover.synthesis.problem import gait_problem

    monkeypatch.setenv("WALKOVER_CACHE_DIR", str(tmp_path))
    ocp = gait_problem("physical", True)
    nlp = nlp_cache.build(ocp, Collocation(10), ("test",))
    limited = nlp_cache.build(ocp, Collocation(10, ipopt=(("ipopt.max_iter", 7),)), ("test", 7))

    beta = math.radians(45.0)
    adm = admissible_tangents(Params(), beta, "physical")

    def solve(nlp, max_iterations=None):
        return S._solve(nlp, Params(), beta, proposition1(Params(), beta), S.Margins(), "J1", S.NO_BUDGETS, "physical",
                        S.free_tangent_starts(adm)[:1], S.tangent_band(adm, S.BOUND_PAD_DEG), False,
                        limits={"max_iterations": max_iterations})[0]

    free = solve(nlp)
    assert free.success and free.iterations > 7
    capped, own = solve(nlp, 7), solve(limited)
    assert (capped.status, capped.iterations, capped.success) == (own.status, own.iterations, own.success) == (
        "Maximum_Iterations_Exceeded", 7, False)
    assert np.array_equal(capped.x, own.x) and capped.z == own.z and capped.violations == own.violations
    assert solve(nlp).iterations == free.iterations  # the limit is one solve's, not the NLP's


def test_a_solve_without_restoration_ends_where_ipopt_would_enter_it_as_ipopts_own_option_does(tmp_path,
                                                                                               monkeypatch):
    """`TranscribedNlp.solve(restoration=False)` (a second IPOPT on the same derivative functions) ends bit for bit
    where an NLP built with `ipopt.max_resto_iter` 0 ends. At 65 deg with epsilon 1 on 10 intervals IPOPT enters
    its restoration phase early and, left to it, declares the problem infeasible much later; at 45 deg it never
    enters it, and the solve is the unrestricted one."""
    import walkover.synthesis.synthesize as S
    from walkover.synthesis import nlp_cache
    from walkover.synthesis.ocp import Collocation
    from walkover.synthesis.problem import gait_problem

    monkeypatch.setenv("WALKOVER_CACHE_DIR", str(tmp_path))
    ocp = gait_problem("physical", True)
    nlp = nlp_cache.build(ocp, Collocation(10), ("test",))
    own = nlp_cache.build(ocp, Collocation(10, ipopt=(("ipopt.max_resto_iter", 0),)), ("test", "no restoration"))

    def solve(nlp, beta_deg, restoration=True):
        beta = math.radians(beta_deg)
        adm = admissible_tangents(Params(), beta, "physical")
        return S._solve(nlp, Params(), beta, proposition1(Params(), beta), S.Margins(), "J1", S.NO_BUDGETS, "physical",
                        S.free_tangent_starts(adm)[:1], S.tangent_band(adm, S.BOUND_PAD_DEG), False,
                        limits={"restoration": restoration})[0]

    free, stopped, ref = solve(nlp, 65.0), solve(nlp, 65.0, False), solve(own, 65.0)
    assert free.status == "Infeasible_Problem_Detected" and not stopped.success
    assert (stopped.status, ref.status) == ("Stopped_At_Restoration_Phase", "Maximum_Iterations_Exceeded")
    assert stopped.iterations == ref.iterations and 3 * stopped.iterations < free.iterations
    assert np.array_equal(stopped.x, ref.x) and stopped.z == ref.z and stopped.violations == ref.violations
    converged, unrestricted = solve(nlp, 45.0, False), solve(nlp, 45.0)
    assert converged.success and converged.iterations == unrestricted.iterations
    assert np.array_equal(converged.x, unrestricted.x)
    assert solve(nlp, 65.0).iterations == free.iterations  # one solve's choice, not the NLP's


def test_a_stopped_solve_asked_for_its_best_feasible_iterate_returns_the_cheapest_feasible_one(tmp_path, monkeypatch):
    """`solve(feasible=tol)`, as the elastic solve asks: a solve stopped before converging returns, of the iterates
    met to tol, the one of least cost, checked against every iterate reproduced by itself (`max_iterations=j`
    stops at iterate j exactly). J2 started from the J1 optimum: iterate 0 is feasible, the next ones are not."""
    import walkover.synthesis.synthesize as S
    from walkover.synthesis import nlp_cache
    from walkover.synthesis.ocp import Collocation
    from walkover.synthesis.problem import gait_problem

    monkeypatch.setenv("WALKOVER_CACHE_DIR", str(tmp_path))
    nlp = nlp_cache.build(gait_problem("physical", True), Collocation(10), ("test",))
    beta = math.radians(45.0)
    adm = admissible_tangents(Params(), beta, "physical")

    def solve(cost, warm=None, k=None):
        return S._solve(nlp, Params(), beta, proposition1(Params(), beta), S.Margins(), cost, S.NO_BUDGETS, "physical",
                        S.free_tangent_starts(adm)[:1], S.tangent_band(adm, S.BOUND_PAD_DEG), False, warm=warm,
                        warm_only=warm is not None, limits={"max_iterations": k})[0]

    j1 = solve("J1")
    assert j1.success
    iterates = []
    while not iterates or not iterates[-1].success:
        iterates.append(solve("J2", j1, len(iterates)))
    feasible = [i for i, s in enumerate(iterates) if max(s.violations.values()) <= S.ELASTIC_FEASIBLE]
    assert feasible[0] == 0 and feasible[1] > 3  # the J1 optimum, then infeasible iterates for a while
    plain_solve = nlp.solve
    monkeypatch.setattr(nlp, "solve", lambda *a, feasible=None, **kw: plain_solve(*a, feasible=S.ELASTIC_FEASIBLE, **kw))
    for k in (3, feasible[1] + 1):
        kept = solve("J2", j1, k)
        best = min((i for i in feasible if i <= k), key=lambda i: iterates[i].cost)
        assert not kept.success and max(kept.violations.values()) <= S.ELASTIC_FEASIBLE
        assert kept.best_iteration in (best, None) and kept.cost == pytest.approx(iterates[best].cost, rel=1e-12)
        assert np.array_equal(kept.x, iterates[kept.best_iteration if kept.best_iteration is not None else k].x)
    assert solve("J2", j1, 3).best_iteration == 0  # the last iterate, infeasible, is passed over
    assert solve("J2", j1).success  # a converged solve returns its own solution


def test_a_smoothed_gait_without_a_limit_cycle_is_a_synthesis_failure_not_a_traceback(gait_j1):
    """At beta = 120 deg (Proposition 2's sliver) IPOPT can converge to a curve whose smoothed form fails (19): the
    re-check reports it as exit 4, so the retries go on, where computing the cycle's budgets raised ValueError."""
    import dataclasses

    from walkover.gait.specs import NO_BUDGETS
    from walkover.synthesis.synthesize import _rechecked

    no_cycle = dataclasses.replace(gait_j1, theta_dot_b=math.inf, name="no-cycle")
    with pytest.raises(SynthesisError, match="no limit cycle") as e:
        _rechecked(no_cycle, NO_BUDGETS)
    assert e.value.code == 4 and e.value.details["after_smoothing"]


def test_an_nlp_built_on_another_thread_solves_to_the_same_gait():
    """synthesis.problem.prefetch builds an NLP on a second thread (CasADi >= 3.7): the solve that waits for
    it reaches the gait an NLP built in line reaches, to the bit."""
    from walkover.synthesis import problem

    if not problem.PARALLEL_BUILDS:
        pytest.skip("this CasADi's symbolics are not thread-safe: every NLP is built in line")
    structure = problem.structures("physical", "auto", 40, 3, "legendre", "J1", False)[0]
    problem.forget_builds()
    in_line = synthesize(Params(), 40, "J1")
    problem.forget_builds()
    problem.prefetch(structure)
    assert structure in problem._built  # claimed by the other thread before this one asks
    fetched = synthesize(Params(), 40, "J1")
    assert fetched.theta_dot_b == in_line.theta_dot_b and np.array_equal(fetched.q, in_line.q)


@pytest.mark.parametrize("scheme", ["legendre", "spline", "bezier"])
def test_every_row_group_of_the_nlp_has_the_unit_a_failed_solve_names_it_in(scheme):
    """A failed solve names its worst row group with its violation and unit (issue: every number in a message
    carries its unit). The groups partition the NLP's rows, the collocation's defects are grouped per state, and
    each state's rows count what the transcription writes on it."""
    from walkover.synthesis import synthesize as S
    from walkover.synthesis.problem import transcription

    for grf in (False, True) if scheme != "bezier" else (False,):  # the budgeted Bezier NLP is built nowhere else
        nlp = transcription("physical", True, S._resolution(scheme, None), S._degree(scheme, None), grf, scheme, False)
        rows = sorted(i for group in nlp._g_groups.values() for i in group)
        assert rows == list(range(len(nlp.lbg)))
        assert [k for k in nlp._g_groups if not nlp.ocp.unit(k)] == []
        assert ("torque budget" in nlp._g_groups) == grf and nlp.ocp.unit("hip floor") == "m"
        if scheme == "legendre":  # every interval: degree collocation equations and one continuity row per state
            N, d = nlp.N, nlp.method.degree
            assert {k: len(v) for k, v in nlp._g_groups.items() if k.startswith("dynamics")} == {
                "dynamics of q": 2 * N * (d + 1), "dynamics of u": N * (d + 1), "dynamics of V": N * (d + 1)}
            assert nlp.ocp.unit("dynamics of u") == "kg m^2" and nlp.ocp.unit("dynamics of q") == "rad"
            # a path row at every collocation point and inner node; a budget's rows at both ends as well
            inner = N * d + N - 1
            assert len(nlp._g_groups["hip floor"]) == inner
            if grf:
                assert len(nlp._g_groups["torque budget"]) == 2 * (inner + 2)
                assert len(nlp._g_groups["normal-force budget"]) == inner + 2
                assert len(nlp._g_groups["friction cone"]) == 2 * inner  # held at the ends by the re-check


def test_every_row_group_of_the_biped_nlps_has_a_unit():
    from walkover.synthesis.biped import BEZIER_DEGREE, NODES, biped_nlp

    for method in ("vcg", "bezier"):  # the NLPs synth builds for the three-link biped by default
        nlp = biped_nlp("threelink", NODES, method, BEZIER_DEGREE, False)
        assert [k for k in nlp._g_groups if not nlp.ocp.unit(k)] == []
