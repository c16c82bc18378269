"""Synthesis wherever Proposition 2 admits a tangent: eased margins, and the nearest gait to budgets."""
import json
import subprocess
import sys

import pytest

from walkover.gait.checks import check_gait
from walkover.gait.gait import Gait
from walkover.gait.specs import Margins
from walkover.synthesis.synthesize import SynthesisError, synthesize_robust
from walkover.theory.params import Params


def test_the_default_epsilon_is_eased_where_it_cannot_be_met():
    """beta = 65 deg (Table I) admits tangents, but (34) with epsilon = 1 has no solution there: the
    retry at a smaller epsilon finds a gait that passes every check, and says which epsilon it used."""
    gait, _ = synthesize_robust(Params(), 65.0)
    assert check_gait(gait).passed
    assert gait.margins["epsilon"] < 1.0 and "could not be met" in gait.solver["eased"]
    assert 0 < gait.eigenvalue < 1 - Margins().epsilon2


@pytest.mark.slow
def test_an_epsilon_given_is_kept():
    with pytest.raises(SynthesisError) as e:
        synthesize_robust(Params(), 65.0, ease=False)
    assert e.value.code == 4


@pytest.mark.slow
def test_default_budgets_that_cannot_be_met_give_the_nearest_gait_and_explicit_ones_stay_hard(tmp_path):
    out = tmp_path / "g.json"
    r = subprocess.run([sys.executable, "-m", "walkover", "synth", "--beta", "55", "-o", str(out), "--json"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    s = json.loads(r.stdout.strip().splitlines()[-1])
    assert s["budgets_met"] is False and "nearest" in s["file_name"]
    unmet = s["unmet_budgets"]["max_torque"]
    assert unmet["asked"] == 20.0 and unmet["achieved"] == s["tau_peak"] > 20.0 and unmet["unit"] == "N m"
    assert s["tau_peak"] <= s["unbudgeted_tau_peak"] + 1e-9
    assert "budget not met: max_torque asked 20 N m" in r.stdout
    assert check_gait(Gait.load(str(out))).passed
    hard = tmp_path / "h.json"
    r = subprocess.run([sys.executable, "-m", "walkover", "synth", "--beta", "55", "--max-torque", "20", "--min-normal",
                        "-3", "-o", str(hard)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 4 and "binding constraint" in r.stderr and not hard.exists()
