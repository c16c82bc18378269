"""Robustness runs: sensing (noise, delay), model mismatch, the servo hip of Section X, and the command."""
import dataclasses
import json

import numpy as np
import pytest
from command_line import walkover

from walkover.common.values import BadValue
from walkover.physics.controller import BLEND, VHCController, _Curve
from walkover.physics.runner import SampledController, Sensing, run
from walkover.physics.scene import Walker
from walkover.physics.servo import ServoHip, ServoSetpoint, graph_pieces
from walkover.workflows.robustness import parse_vary


def test_a_delayed_controller_applies_the_command_computed_that_much_earlier(gait_j1):
    g = gait_j1
    w = Walker.create(g.params)
    ctrl = VHCController(g)
    _, dq, _ = g.curve.derivatives([0.0])
    w.place(g.q[0], dq[0] * g.delta * g.theta_dot_b)
    sampled = SampledController(w, ctrl, Sensing(delay=2 * w.model.opt.timestep))
    computed, applied = [], []
    for k in range(5):
        w.place(g.q[0] + [0.0, 0.01 * k], dq[0] * g.delta * g.theta_dot_b)
        computed.append(sampled().tau)
        applied.append(float(w.ctrl["hip"]))
    assert applied[:2] == [0.0, 0.0] and applied[2:] == computed[:3] and len(set(computed)) == 5


def test_sensor_noise_is_seeded(gait_j1):
    a, b, c = (run(gait_j1, 2, sensing=Sensing(noise_q=1e-4, seed=s)) for s in (1, 1, 2))
    wa, wb, wc = ([i.theta_dot_minus for i in r.impacts] for r in (a, b, c))
    assert wa == wb and wa != wc
    assert max(abs(x / gait_j1.theta_dot_b - 1) for x in wa) < 2e-2  # small noise: still the same walk


@pytest.mark.parametrize("contact, sensing", [("pin", Sensing(noise_q=1e-4, noise_qd=1e-3, delay=5e-4, seed=3)),
                                               ("hinge", Sensing(delay=1e-3))])
def test_the_c_loop_samples_the_controller_as_the_python_loop_does(gait_j2, contact, sensing):
    """Noise and delay in the C step loop: the same reading errors, the same delayed torques, the same physics steps
    as runner.SampledController in the Python loop, through a push and across batches of reading errors."""
    from walkover.physics.native import library
    from walkover.physics.runner import Push
    from walkover.physics.values import READING_BATCH

    if library() is None or not library().stepping:
        pytest.skip("no C compiler or no libmujoco to link: the Python loop is the only one")
    kw = {"sensing": sensing, "contact": contact, "pushes": [Push((-0.9, 0.3), 1.1 * gait_j2.period, 0.4)]}
    a, b = run(gait_j2, 3, native=True, **kw), run(gait_j2, 3, native=False, **kw)
    assert a.physics_steps == b.physics_steps > READING_BATCH * sensing.noisy and not a.fell
    assert [i.theta_dot_minus for i in a.impacts] == [i.theta_dot_minus for i in b.impacts]
    for f in ("q", "qd", "tau", "h", "hdot", "grf", "theta", "theta_dot", "swing_foot"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
    assert not np.array_equal(a.tau, run(gait_j2, 3, contact=contact, pushes=kw["pushes"]).tau)  # sensing acts


def test_the_constraint_runs_on_beyond_both_ends_c2_then_straight(gait_j1):
    c = _Curve(gait_j1.curve.S)
    for end, out in ((c.x[-1], 1.0), (c.x[0], -1.0)):  # past theta_b, and rolled back before 0
        assert np.allclose(c(end - out * 1e-12), c(end + out * 1e-12), rtol=0, atol=1e-8)  # value, slope, curvature
        a, b = c(end + out * 2 * BLEND), c(end + out * 3 * BLEND)
        assert a[2] == b[2] == 0.0 and a[1] == b[1] and b[0] == pytest.approx(a[0] + out * a[1] * BLEND, abs=1e-12)


def test_the_curve_is_a_quintic_through_the_samples_clamped_to_u_at_both_ends(gait_j1):
    """S is C4 (so the closed loop has no kink at the samples), passes through every sample and has S' = u at the
    ends (footnote 8); inside, S' follows the samples' u to 0.1 %."""
    g, S = gait_j1, gait_j1.curve.S
    assert S.c.shape[0] == 6
    s = g.curve.coords.s(g.q)
    assert np.allclose(S(g.theta), s, rtol=0, atol=1e-12)
    assert S(g.theta[[0, -1]], 1) == pytest.approx(g.u[[0, -1]], abs=1e-10)
    inner = g.theta[1:-1]
    for k in range(1, 5):  # derivatives up to the fourth agree from both sides of every inner sample
        assert np.allclose(S(inner - 1e-13, k), S(inner + 1e-13, k), rtol=1e-5, atol=1e-5 * np.abs(S(inner, k)).max())
    assert np.abs(S(g.theta, 1) - g.u).max() < 1e-3 * np.abs(g.u).max()


def test_a_lighter_robot_than_the_controller_thinks_still_lands_and_walks(gait_j1):
    """15 % lighter legs: the step ends a millimetre off the curve; the constraint's continuation past theta_b
    keeps the swing foot going down, so it lands (a cubic's extrapolation turned it up: it missed the ground)."""
    g = gait_j1
    res = run(g, 8, robot=dataclasses.replace(g.params, m=0.85 * g.params.m),
              initial_theta_dot=1.15 * g.delta * g.theta_dot_b)
    assert not res.fell and res.steps_completed == 8
    phase = VHCController(g).phase
    assert max(abs(phase(i.q_minus) - g.theta_b) for i in res.impacts) < 0.01  # it lands where the gait lands


def test_the_curve_is_two_or_three_graphs_q2_of_q1(gait_j1):
    """Section X: the walkover is not a graph q2 = phi(q1), but it is one on each of a few regions."""
    g = gait_j1
    pieces = graph_pieces(g)
    assert 2 <= len(pieces) <= 3 and pieces[0].theta_lo == 0.0 and pieces[-1].theta_hi == pytest.approx(g.theta_b)
    setpoint = ServoSetpoint(g, VHCController(g).phase)
    for k, p in enumerate(pieces):
        th = np.linspace(p.theta_lo, p.theta_hi, 9)[1:-1]
        q = g.curve.sigma(th)
        assert np.all(np.diff(q[:, 0]) > 0) or np.all(np.diff(q[:, 0]) < 0)
        assert all(setpoint.region(x) == k for x in q)
        assert np.allclose([setpoint(x) for x in q], q[:, 1], atol=1e-5)


def test_the_servo_holds_its_graph_until_the_stance_leg_turns(gait_j1):
    """A stiff servo tracks q2 = phi^0(q1) early in the step; the walk leaves the curve where q1(theta) turns
    (phi's slope is unbounded there), which the README reports."""
    g = gait_j1
    res = run(g, 1, hip=ServoHip.critically_damped(1e4, g.params), sample_every=1)
    early = (res.theta > 0.05) & (res.theta < 0.6 * graph_pieces(g)[0].theta_hi)
    assert early.sum() > 100 and np.abs(res.h[early]).max() < 5e-3
    assert np.abs(res.h).max() > 10 * np.abs(res.h[early]).max()


def test_vary_parses_ranges_and_refuses_nonsense():
    assert parse_vary("m=0.8:1.2:5") == ("m", [0.8, 0.9, 1.0, 1.1, 1.2])
    assert parse_vary("delay=0,1.5") == ("delay", [0.0, 1.5])
    for bad, match in (("mass=1:2:3", "NAME one of"), ("m=1.2:0.8:3", "A <= B"), ("m=0:1:3", "> 0"),
                       ("delay=-1,0", ">= 0"), ("slope=0:40:3", "30 deg"), ("m=1:2:1", "2 <= N")):
        with pytest.raises(BadValue, match=match):
            parse_vary(bad)


@pytest.mark.long
def test_robustness_command_sweeps_maps_and_reports(gait_j1, tmp_path):
    gait = tmp_path / "j1.json"
    gait_j1.save(gait)
    out = tmp_path / "rob"
    r = walkover("robustness", str(gait), "--vary", "m=0.95,1.05", "--vary", "delay=0,0.5", "--map", "m,delay",
                 "--steps", "8", "--workers", "1", "-o", str(out), "--json", timeout=600)
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout.strip().splitlines()[-1])
    assert len([p for p in res["points"] if "m,delay" in p["groups"]]) == 4
    assert {a["name"] for a in res["axes"]} == {"m", "delay"} and (out / "robustness_map.png").exists()
    nominal = [p for p in res["points"] if p["setting"] == {"delay": 0.0}][0]
    assert nominal["walks"] and abs(nominal["fixed_point_error"]) < 2e-3
    assert abs(nominal["eigenvalue"] - gait_j1.eigenvalue) < 0.02
    heavy = [p for p in res["points"] if p["setting"] == {"m": 1.05}][0]
    assert heavy["walks"] and abs(heavy["fixed_point_error"]) > 1e-3  # the mismatch moves the cycle
    r = walkover("robustness", str(gait), "-o", str(tmp_path / "x"), timeout=120)
    assert r.returncode == 2 and "--vary" in r.stderr and not (tmp_path / "x").exists()
