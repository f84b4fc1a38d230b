"""Calibration: the search, its registry round trip and its refusals."""
import json

import pytest

import fracsph
from fracsph import CaseError, calibration, materials


def test_calibration_round_trip(tmp_path, monkeypatch):
    """A short calibration (few steps, one evaluation each) stores its result; the registry gives
    back Physics keywords with the same s_ff and s_sf, and fracsph.Physics accepts them."""
    monkeypatch.setenv("FRACSPH_CALIBRATIONS", str(tmp_path / "reg.json"))
    lines = []
    res = calibration.calibrate(sigma=0.07, theta=65.0, dx=5e-4, film_steps=300, drop_ring_time=0.03, drop_damp_time=0.02,
                                drop_free=100, max_iterations=1, log=lines.append)
    assert len(res["evaluations"]["sigma"]) >= 1 and len(res["evaluations"]["theta"]) >= 1
    assert res["s_ff"] > 0 and res["s_sf"] > 0
    assert res["sigma_measured"] > 0 and 0 < res["theta_measured"] < 180
    # The first guess scales the reference: within a factor 2 of the target after one film.
    assert 0.035 < res["evaluations"]["sigma"][0]["sigma"] < 0.14
    assert any("sigma =" in text for text in lines) and any("theta =" in text for text in lines)
    path = materials.store("test-water", res)
    kw = fracsph.calibrated("test-water", dx=5e-4)
    assert kw["s_ff"] == res["s_ff"] and kw["s_sf"] == res["s_sf"] and kw["pair_force"] == "literal_core"
    fracsph.Physics(**kw)
    assert json.load(open(path))["calibrations"]["test-water"]
    assert "test-water" in materials.available()


def test_calibration_on_a_sessile_drop_reads_its_young_laplace_angle(tmp_path, monkeypatch):
    """theta_drop="sessile": theta is the Young-Laplace angle of a drop's apex height under
    gravity, and it is the angle the sessile case's own measure gives for that drop (same run,
    two inversions: the solver's and the reference table's). The first guesses given are the
    first values evaluated."""
    from fracsph import references

    res = calibration.calibrate(sigma=0.07, theta=65.0, dx=5e-4, film_steps=300, drop_ring_time=0.03,
                                drop_damp_time=0.02, drop_free=100, max_iterations=1, theta_drop="sessile",
                                theta_volume_ml=0.1, s_ff_guess=8.3e-6, ratio_guess=0.6, log=lambda *_: None)
    assert res["evaluations"]["sigma"][0]["s_ff"] == 8.3e-6
    (ev,) = res["evaluations"]["theta"]
    assert ev["ratio"] == 0.6
    assert ev["drop"] == "sessile" and res["theta_drop"] == "sessile 0.1 mL"
    assert 30 < ev["theta_deg"] < 150
    # The solver's inversion of a height against the table's, for a height in the table's range.
    h = references.reference_height(references.reference_table(), 0.1, 65.0)     # a row of the table
    assert references.young_laplace_angle(0.1e-6, h) == pytest.approx(65.0, abs=0.05)
    assert references.young_laplace_angle(0.1e-6, 1.0) is None           # no drop of 0.1 mL is 1 m high
    with pytest.raises(CaseError) as e:
        calibration.calibrate(theta_drop="pendant")
    assert e.value.key == "theta_drop"


def test_unknown_calibration_names_what_is_stored(tmp_path, monkeypatch):
    monkeypatch.setenv("FRACSPH_CALIBRATIONS", str(tmp_path / "none.json"))
    with pytest.raises(CaseError, match="no calibration 'nope' at dx = 0.0005"):
        fracsph.calibrated("nope", dx=5e-4)


@pytest.mark.parametrize("kw,key", [({"theta": 190.0}, "theta"), ({"sigma": -1.0}, "sigma"), ({"dx": 0.0}, "dx"),
                                    ({"ratio_guess": -0.1}, "ratio_guess"), ({"s_ff_guess": float("nan")}, "s_ff_guess"),
                                    ({"sigma_tol": 0.0}, "sigma_tol"), ({"film_steps": 10}, "film_steps"),
                                    ({"film_repeats": 0}, "film_repeats"), ({"film_repeats": 1.5}, "film_repeats"),
                                    ({"film_repeats": True}, "film_repeats")])
def test_calibrate_refuses_bad_targets(kw, key):
    with pytest.raises(CaseError) as e:
        calibration.calibrate(**kw)
    assert e.value.key == key


def test_cli_calibrate_rejects_a_bad_angle():
    from fracsph.cli import main

    assert main(["calibrate", "--theta", "200"]) == 2


def test_shipped_calibrations_are_complete_and_within_their_tolerances(tmp_path, monkeypatch):
    """The package's own water-pmma calibrations (made by fracsph calibrate; h = 2.4 dx, and the
    longer kernel's as water-pmma-h3.42) load as Physics and record measured values within the
    calibration's tolerances."""
    monkeypatch.setenv("FRACSPH_CALIBRATIONS", str(tmp_path / "empty.json"))
    have = materials.available()
    stored = json.load(open(materials._builtin_path()))["calibrations"]
    for name, h_over_dx in (("water-pmma", 2.4), ("water-pmma-h3.42", 3.42)):
        assert have[name] == [1e-4, 2.5e-4, 5e-4]
        for dx in have[name]:
            kw = fracsph.calibrated(name, dx=dx)
            phys = fracsph.Physics(**kw)
            assert phys.get("pair_force") == "literal_core" and kw["s_ff"] > kw["s_sf"] > 0
            assert kw["h_over_dx"] == h_over_dx
        for e in stored[name].values():
            assert abs(e["sigma_measured"] - 0.07) <= 0.03 * 0.07
            assert abs(e["theta_measured"] - 65.0) <= 2.0


def test_calibrate_with_physics_extra_runs_every_evaluation_with_it_and_stores_it(monkeypatch):
    """physics_extra (fracsph calibrate --physics KEY=VALUE): the film and the sessile theta drop
    both run with the candidate's keys, and the result's physics carries them (so that
    fracsph.calibrated gives them back); keys calibrate sets itself and the zero-gravity drop,
    which runs the paper's low-res set, are refused."""
    seen = []

    def film(physics, steps, jitter_seed=None):
        seen.append(("film", physics.get("particle_shifting")))
        return {"sigma_measured": 0.07, "sigma_std": 0.0, "nn_p01_dx": 0.9, "wall_s": 0.0}

    def drop(kind, q, s_ff, dx, theta, volume_ml, ring, damp, free, physics):
        seen.append(("drop", physics.get("particle_shifting")))
        return {"status": "ran", "theta_deg": 65.0, "theta_std_deg": 0.0, "nn_p01_dx": 0.9, "wall_s": 0.0}

    monkeypatch.setattr(calibration, "measure_film", film)
    monkeypatch.setattr(calibration, "_theta_drop", drop)
    res = calibration.calibrate(theta_drop="sessile", physics_extra={"particle_shifting": 0.5}, log=lambda *_: None)
    assert seen == [("film", 0.5), ("drop", 0.5)]
    assert res["physics"]["particle_shifting"] == 0.5
    for bad, key in (({"c0": 3.0}, "physics.c0"), ({"s_sf": 1e-5}, "physics.s_sf")):
        with pytest.raises(CaseError) as e:
            calibration.calibrate(theta_drop="sessile", physics_extra=bad)
        assert e.value.key == key
    with pytest.raises(CaseError) as e:
        calibration.calibrate(physics_extra={"particle_shifting": 0.5})
    assert e.value.key == "theta_drop"
    from fracsph.cli import main

    assert main(["calibrate", "--theta-drop", "sessile", "--physics", "c0=3"]) == 2
    assert main(["calibrate", "--coating-of", "water-pmma", "--physics", "particle_shifting=0.5"]) == 2


def test_a_seeded_film_starts_from_a_jittered_lattice_and_each_seed_is_its_own():
    """The members of calibrate's film ensemble (film_repeats > 1): seeded jittered starts, the
    same seed the same start, another seed another; no seed is the plain lattice."""
    import numpy as np

    from fracsph.measurements import films

    physics = fracsph.Physics(**fracsph.calibrated("water-pmma", dx=5e-4))

    def start(seed):
        return films.film(physics, jitter_seed=seed)[0].fluid.position

    lattice, one, two = start(None), start(1), start(2)
    assert lattice.shape == one.shape == two.shape
    assert np.array_equal(one, start(1))
    assert not np.allclose(one, two)
    offset = np.abs(one - lattice) / films.analysis.equilibrium_density(physics)["spacing"]
    assert 0.02 < offset.max() <= films.JITTER_SPACINGS + 1e-9


def test_calibrate_with_film_repeats_fits_the_mean_of_seeded_films(monkeypatch):
    """film_repeats = 3: each s_ff is measured on films seeded 1, 2, 3; the fit takes their mean,
    the evaluation keeps each member and the standard error, and the result the smallest p01 and
    the film's settings (stand-in films and drop)."""
    import math

    seeds = []

    def film(physics, steps, jitter_seed=None):
        seeds.append(jitter_seed)
        return {"sigma_measured": {1: 0.068, 2: 0.070, 3: 0.072}[jitter_seed], "sigma_std": 0.01,
                "nn_p01_dx": 0.8 if jitter_seed == 2 else 0.9, "wall_s": 1.0}

    def drop(kind, q, s_ff, dx, theta, volume_ml, ring, damp, free, physics):
        return {"status": "ran", "theta_deg": 65.0, "theta_std_deg": 0.0, "nn_p01_dx": 0.9, "wall_s": 0.0}

    monkeypatch.setattr(calibration, "measure_film", film)
    monkeypatch.setattr(calibration, "_theta_drop", drop)
    res = calibration.calibrate(theta_drop="sessile", film_repeats=3, log=lambda *_: None)
    assert seeds == [1, 2, 3]
    (ev,) = res["evaluations"]["sigma"]
    assert ev["sigma"] == pytest.approx(0.070) and ev["sigma_members"] == [0.068, 0.070, 0.072]
    assert ev["sigma_sem"] == pytest.approx(0.002 / math.sqrt(3.0))
    assert res["sigma_measured"] == pytest.approx(0.070) and res["film_p01_dx"] == 0.8
    assert res["film"] == {"steps": 1500, "repeats": 3, "seeds": [1, 2, 3]}
    assert ev["sigma_std"] == pytest.approx(0.002) and ev["sigma_member_std"] == [0.01, 0.01, 0.01]
