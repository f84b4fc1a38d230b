"""The registry of validation cases and what their reports say: the verdict of a sessile sweep
or merge, the size dependence it fits, the core builds that made it."""
import json

import pytest

from fracsph import validation


def test_unknown_validation_case_suggests():
    from fracsph import CaseError

    with pytest.raises(CaseError, match="did you mean 'poiseuille'"):
        validation.run("poiseuile", "/nonexistent")


def test_sessile_size_dependence_fit_recovers_a_line_tension():
    """angle_against_size fits the modified Young equation cos theta = cos theta_inf - tau/(sigma r)
    over the drops of one spacing. Stand-in rows whose angles obey it exactly (solved with the
    Young-Laplace base radius at each angle) give back theta_inf and tau; a drop lower than
    three spacings is left out of the fit."""
    import numpy as np

    from fracsph import references
    from fracsph.validation import sessile

    dx, theta_inf, tau = 2.5e-4, 65.0, -1.4e-5
    rows = []
    for v in (0.005, 0.01, 0.05, 0.2, 0.5):
        th = theta_inf
        for _ in range(6):      # theta depends on the base radius, which depends on theta
            base = references.young_laplace_drop(v * 1e-6, th)[1]
            th = float(np.degrees(np.arccos(np.cos(np.radians(theta_inf)) - tau / (references.SIGMA_TABLE * base))))
        height = references.young_laplace_drop(v * 1e-6, th)[0]
        rows.append({"dx": dx, "volume_ml": v, "status": "ran", "theta_apparent_deg": th, "height_m": height})
    rows.append({"dx": dx, "volume_ml": 0.001, "status": "ran", "theta_apparent_deg": 20.0, "height_m": 2 * dx})
    rows.append({"dx": 5e-4, "volume_ml": 0.1, "status": "ran", "theta_apparent_deg": 40.0, "height_m": 2e-3})
    fit = sessile.angle_against_size(rows, dx)
    assert [d["volume_ml"] for d in fit["drops"]] == [0.005, 0.01, 0.05, 0.2, 0.5]
    assert fit["theta_inf_deg"] == pytest.approx(theta_inf, abs=0.05)
    assert fit["line_tension_n"] == pytest.approx(tau, rel=0.02)
    assert sessile.angle_against_size(rows[:2], dx)["line_tension_n"] is None


def test_sessile_report_fails_while_a_drop_is_missing_at_the_finest_spacing(tmp_path):
    """A merge of an unfinished sweep: every drop within the bar, but one volume that ran at
    0.5 mm has no 0.25 mm row. The report names it and does not pass until it is there."""
    from fracsph.validation import sessile

    def row(dx, v):
        return {"dx": dx, "volume_ml": v, "status": "ran", "error_rel": 0.01, "height_m": 2e-3,
                "theta_apparent_deg": 65.0}

    rows = [row(5e-4, 0.1), row(5e-4, 0.2), row(2.5e-4, 0.1)]
    rep = sessile.write_report(str(tmp_path), rows, plot=False)
    assert rep["missing_at_finest_ml"] == [0.2] and rep["pass"] is False
    rep = sessile.write_report(str(tmp_path), rows + [row(2.5e-4, 0.2)], plot=False)
    assert rep["missing_at_finest_ml"] == [] and rep["pass"] is True
    assert rep["core_builds"] == ["unrecorded"]


def test_reports_and_sessile_rows_name_the_core_build_that_made_them(tmp_path):
    """report.write records provenance.core_build(), the SHA-256 (16 hex digits) of the loaded
    _fracsph module; a sessile report lists the builds of its rows, so a merge of jobs from
    different builds shows it."""
    import hashlib

    from fracsph import _fracsph, provenance
    from fracsph.validation import sessile

    with open(_fracsph.__file__, "rb") as f:
        mine = hashlib.sha256(f.read()).hexdigest()[:16]
    assert provenance.core_build() == mine
    rows = [{"dx": 5e-4, "volume_ml": v, "status": "ran", "error_rel": 0.01, "height_m": 2e-3,
             "theta_apparent_deg": 65.0, "core_build": b} for v, b in ((0.1, mine), (0.2, "0123456789abcdef"))]
    rep = sessile.write_report(str(tmp_path), rows, plot=False)
    assert rep["core_builds"] == sorted([mine, "0123456789abcdef"])
    saved = json.load(open(tmp_path / "sessile.json"))
    assert saved["core_build"] == mine and saved["core_builds"] == rep["core_builds"]
