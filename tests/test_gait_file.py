"""The gait file: exact round trip, and clear refusals of malformed or dishonest files."""
import json
import math

import numpy as np
import pytest

from walkover.gait.gait import Gait, GaitFileError


def test_round_trip_is_exact(gait_j1, tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    gait_j1.save(a)
    g = Gait.load(a)
    g.save(b)
    assert a.read_text() == b.read_text()
    assert np.array_equal(g.q, gait_j1.q) and np.array_equal(g.u, gait_j1.u) and np.array_equal(g.theta, gait_j1.theta)
    assert g.params == gait_j1.params and g.relabel == gait_j1.relabel


def test_schema_fields(gait_j1, tmp_path):
    gait_j1.save(tmp_path / "g.json")
    d = json.loads((tmp_path / "g.json").read_text())
    assert d["schema"] == "walkover.gait/1"
    for key in ("params", "beta_deg", "cost", "tangent_deg", "relabel", "theta", "q", "u", "delta", "eigenvalue",
                "theta_dot_b", "period", "theta_b", "solver", "margins"):
        assert key in d
    assert set(d["params"]) == {"m", "l", "lc", "Iz", "g", "slope_deg"}
    assert len(d["theta"]) >= 200 and d["theta"][0] == 0.0


def test_implicit_form_vanishes_on_curve_with_consistent_derivatives(gait_j1):
    c = gait_j1.curve
    th = np.linspace(0, c.theta_b, 37)
    q, dq, _ = c.derivatives(th)
    for qi, dqi in zip(q, dq):
        h, dh, d2h = c.h(qi)
        assert abs(h) < 1e-10
        assert abs(dh @ dqi) < 1e-8  # tangent to the curve: dh sigma' = 0
        eps = 1e-5
        num = np.array([(c.h(qi + eps * e)[1] - c.h(qi - eps * e)[1]) / (2 * eps) for e in np.eye(2)])
        # S is a C2 cubic spline: its second derivative has kinks at knots, so a central difference across
        # one errs by about eps times the jump of the third derivative
        assert np.allclose(num, d2h, atol=5e-4 * max(1, np.abs(d2h).max()))


def _tamper(gait, tmp_path, change):
    gait.save(tmp_path / "g.json")
    d = json.loads((tmp_path / "g.json").read_text())
    change(d)
    (tmp_path / "bad.json").write_text(json.dumps(d))
    return tmp_path / "bad.json"


@pytest.mark.parametrize("change,match", [
    (lambda d: d.update(schema="walkover.gait/0"), "unknown schema"),
    (lambda d: d["params"].update(m=-1.0), "invalid params"),
    (lambda d: d["params"].update(mass=1.0), "unknown parameter"),
    (lambda d: d.update(theta=d["theta"][:100], q=d["q"][:100], u=d["u"][:100]), "200 to 20000"),
    (lambda d: d.update(u=d["u"][:-1]), "shapes"),
    (lambda d: d["q"][5].__setitem__(0, math.nan), "'NaN' is not JSON"),
    (lambda d: d.update(eigenvalue=0.05), "claimed eigenvalue"),
    (lambda d: d.update(relabel="mirror"), "relabel"),
    (lambda d: d.update(beta_deg=50.0), "endpoint"),
    (lambda d: d.pop("delta"), "missing field 'delta'"),
    (lambda d: d.update(theta=list(reversed(d["theta"]))), "increase"),
    (lambda d: d.update(curve_degree=4), "curve_degree"),
    (lambda d: d.update(curve_degree=True), "curve_degree"),
])
def test_malformed_files_are_refused(gait_j1, tmp_path, change, match):
    with pytest.raises(GaitFileError, match=match):
        Gait.load(_tamper(gait_j1, tmp_path, change))


def test_not_json_and_missing_file(tmp_path):
    (tmp_path / "x.json").write_text("{not json")
    with pytest.raises(GaitFileError, match="not JSON"):
        Gait.load(tmp_path / "x.json")
    with pytest.raises(GaitFileError, match="no such file"):
        Gait.load(tmp_path / "nope.json")
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(GaitFileError, match="one JSON object"):
        Gait.load(tmp_path / "list.json")


def test_a_file_without_curve_degree_is_read_with_the_cubic_it_was_written_with(gait_j1, tmp_path):
    """Files written before the quintic curve name no degree; their claimed budgets were computed on the clamped
    cubic, so they are read with it and their claims hold. The controller evaluates that cubic exactly (its Horner
    forms with c5 = c4 = 0 reduce to the cubic's own)."""
    import dataclasses

    from scipy.interpolate import CubicSpline

    from walkover.physics.controller import _Curve
    from walkover.theory.cycle import demands

    legacy = dataclasses.replace(gait_j1, curve_degree=3)
    legacy.budgets = demands(legacy)
    d = legacy.to_dict()
    d.pop("curve_degree")
    (tmp_path / "old.json").write_text(json.dumps(d))
    g = Gait.load(tmp_path / "old.json")
    assert g.curve_degree == 3 and isinstance(g.curve.S, CubicSpline)
    assert gait_j1.curve_degree == 5 and gait_j1.curve.S.c.shape[0] == 6
    c, S = _Curve(g.curve.S), g.curve.S
    for t in np.random.default_rng(3).uniform(0.0, g.theta_b, 200):
        i = min(int(np.searchsorted(S.x, t, side="right")) - 1, len(S.x) - 2)
        c3, c2, c1, c0 = S.c[:, i]
        dx = t - S.x[i]
        assert c(t) == ((((c3 * dx + c2) * dx + c1) * dx + c0), (3 * c3 * dx + 2 * c2) * dx + c1, 6 * c3 * dx + 2 * c2)
