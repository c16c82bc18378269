"""The energy envelope (theory.envelope): no VHC's potential lies below it, and it closes (34) at wide apertures."""
import math

import numpy as np
import pytest

from walkover.theory.envelope import energy_envelope
from walkover.theory.params import Params
from walkover.theory.reduced import virtual_potential

GRID = {"n_theta": 201, "n_q2": 2001}  # coarse: the bound grows by about 0.02 in epsilon from here to 4x finer


@pytest.mark.parametrize("name", ["gait_j1", "gait_j2", "gait_lc"])
def test_no_synthesized_gait_has_a_potential_below_the_envelope(name, request):
    """Each gait's V(theta), integrated along its own curve, stays above V* of its robot and aperture, and the
    energy margin it meets, -(max V + kappa V(theta_b)), stays below the envelope's largest epsilon."""
    g = request.getfixturevalue(name)
    env = energy_envelope(g.params, math.radians(g.beta_deg), g.margins["clearance"], g.relabel, **GRID)
    V = virtual_potential(g.params, g.theta, g.q, g.f_sign)
    assert np.all(V >= np.interp(g.theta, env.theta, env.V) - 1e-3 * np.abs(env.V).max())
    kappa = g.delta**2 / (env.M_b - g.delta**2)
    margin = -(V.max() + kappa * V[-1])
    assert 0.99 * g.margins["epsilon"] <= margin <= env.max_epsilon  # the smoothed curve holds (34) to ~1e-3


def test_wider_apertures_leave_less_energy_margin_and_70_deg_almost_none():
    """The paper's hard case: from 45 to 70 deg the largest epsilon any VHC of Table I can meet falls. At 70 deg
    it is below the command line's eased 0.3 (where `synth` finds no gait), and for lc = 0.4 below the default 1
    but above 0.3."""
    eps = [energy_envelope(Params(), math.radians(b), **GRID).max_epsilon for b in (45, 60, 65, 70)]
    assert all(a > b for a, b in zip(eps, eps[1:])) and eps[2] > 1 and 0 < eps[3] < 0.3
    assert 0.3 < energy_envelope(Params(lc=0.4), math.radians(70), **GRID).max_epsilon < 1


def test_at_70_deg_table_i_has_margin_only_where_the_hip_nears_the_ground_and_lc_04_keeps_it():
    """W's edge q1 = 0 lays the stance leg on the ground. Kept 5 cm above the ground, the hip leaves Table I no
    energy margin at 70 deg (the bound turns negative), while for lc = 0.4 it costs none; a floor the hip clears
    by far anyway changes nothing, and a higher floor never raises the bound (it only removes configurations)."""
    beta = math.radians(70)
    free, floored = (energy_envelope(Params(), beta, hip_floor=h, **GRID).max_epsilon for h in (0.0, 0.05))
    assert free > 0 > floored
    lc = [energy_envelope(Params(lc=0.4), beta, hip_floor=h, **GRID).max_epsilon for h in (0.0, 0.05)]
    assert lc[0] == pytest.approx(lc[1], abs=1e-12) and lc[1] > 0.3
    assert energy_envelope(Params(), beta, hip_floor=0.02, **GRID).max_epsilon <= free
