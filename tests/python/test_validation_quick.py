"""The coarsest resolution of each validation case, through the same code as the full study."""
import json

import pytest

from fracsph import validation


def test_poiseuille_coarse(tmp_path):
    rep = validation.run("poiseuille", tmp_path, quick=True, plot=False)
    run = rep["runs"][0]
    assert run["n_across"] == 10
    assert run["error_linf"] < 0.08            # measured 0.046 at 10 across (0.011 at 40)
    assert max(run["error_linf_at"].values()) < 0.08
    saved = json.load(open(tmp_path / "poiseuille.json"))
    assert saved["runs"][0]["steps"] == run["steps"] and "pass" in saved


def test_couette_coarse(tmp_path):
    rep = validation.run("couette", tmp_path, quick=True, plot=False)
    assert rep["runs"][0]["error_linf"] < 0.15  # measured 0.094 at 10 across (0.0065 at 40)


def test_hydrostatic_coarse(tmp_path):
    rep = validation.run("hydrostatic", tmp_path, quick=True, plot=False)
    run = rep["runs"][0]
    assert run["steps"] == 10000
    assert run["error_rel"] < 0.08              # measured 0.028 at 10 layers
    assert run["slope_over_rho_g"] == pytest.approx(1.0, abs=0.2)  # measured 1.01 at 10 layers
    assert run["particles_inside_wall"] == 0    # held by the bounce-back
    assert run["max_depth_below_surface_dx"] < 0.1


def test_unknown_validation_case_suggests():
    from fracsph import CaseError

    with pytest.raises(CaseError, match="did you mean 'poiseuille'"):
        validation.run("poiseuile", "/nonexistent")
