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


def test_validate_judges_the_calibration_it_is_given(tmp_path, monkeypatch):
    """fracsph validate NAME --calibration CAL: the case builds its water from CAL (a candidate's
    stored model keys included), its rows and report name CAL, and a partial file of another
    calibration is not resumed; an unknown name, or a case that judges no calibration, is
    refused before anything runs."""
    from fracsph import materials, validation
    from fracsph.validation import structure

    monkeypatch.setenv("FRACSPH_CALIBRATIONS", str(tmp_path / "reg.json"))
    cand = dict(materials.entry("water-pmma", dx=5e-4))
    cand["physics"] = {**cand["physics"], "particle_shifting": 0.5}
    materials.store("candidate-water", cand)
    built = []
    real_physics = structure.Physics

    def physics(**kw):
        built.append(kw)
        return real_physics(**kw)

    monkeypatch.setattr(structure, "Physics", physics)
    row = structure.run_one(5e-4, 20, calibration="candidate-water")
    assert built[-1]["particle_shifting"] == 0.5 and row["calibration"] == "candidate-water"
    # The Resumable's key holds the calibration: the shipped model's finished rows are not reused.
    todo = [(dx, structure.STEPS) for dx in structure.RESOLUTIONS] + [(5e-4, structure.LONG_STEPS)]
    out = tmp_path / "s"
    out.mkdir()
    shipped = [{**row, "calibration": "water-pmma", "dx": dx, "steps": steps} for dx, steps in todo]
    (out / "liquid-structure.partial.json").write_text(json.dumps({"case": "liquid-structure", "runs": shipped}))
    ran = []

    def fake(dx, steps, calibration):
        ran.append((dx, steps, calibration))
        return {**row, "dx": dx, "steps": steps, "calibration": calibration}

    rep = structure.liquid_structure(str(out), plot=False, calibration="candidate-water", run=fake)
    assert ran == [(dx, steps, "candidate-water") for dx, steps in todo]
    assert rep["setup"]["calibration"] == "candidate-water"
    assert {r["calibration"] for r in rep["runs"]} == {"candidate-water"}
    from fracsph import CaseError

    with pytest.raises(CaseError) as e:
        validation.run("liquid-structure", str(tmp_path / "x"), quick=True, calibration="no-such-water")
    assert e.value.key == "calibration" and "candidate-water" in str(e.value)
    with pytest.raises(CaseError) as e:
        validation.run("poiseuille", str(tmp_path / "y"), quick=True, calibration="candidate-water")
    assert e.value.key == "calibration"
    # The full case also runs at 0.25 mm, where the candidate has no entry: refused up front.
    with pytest.raises(CaseError, match="0.00025") as e:
        validation.run("liquid-structure", str(tmp_path / "z"), calibration="candidate-water")
    assert e.value.key == "calibration"
    assert not any((tmp_path / d).exists() for d in ("x", "y", "z"))
