"""The quick runs of the validation cases at rest (columns, films, free and sessile drops), through
the same code as the full study, and their measurements at CI size."""
import json

import pytest

from fracsph import validation


def test_hydrostatic_coarse(tmp_path):
    rep = validation.run("hydrostatic", tmp_path, quick=True, plot=False)
    run = rep["runs"][0]
    assert run["n_layers"] == 20 and run["steps"] == 10000
    assert run["error_rel"] < 0.08              # measured 0.030 at 20 layers (0.006 at 40)
    assert run["slope_over_rho_g"] == pytest.approx(1.0, abs=0.2)  # measured 1.06 at 20 layers
    assert set(rep["bars_met"]) == {"bottom_pressure", "no_particle_inside_wall", "min_pair_distance"}
    assert run["particles_inside_wall"] == 0    # held by the bounce-back
    assert run["max_depth_below_surface_dx"] < 0.1


def test_hydrostatic_column_with_the_calibrated_model_is_a_liquid_at_rest():
    """The full model (the shipped calibration at dx = 0.25 mm, c0 = 2.5 m/s, 16 layers, 16
    spacings wide): pairs stay apart, and the column is a liquid at rest: its pressure (the
    virial's trace) and its normal stress on horizontal planes (the zz part, which the weight
    balances in any material at rest) both rise with depth at rho g. Measured over 2000 steps
    after 2000 of kinetic damping: 1.05 and 1.04 rho g, bottom pressure 3.5 % high on 1 thread;
    1.02 and 1.02, 2.9 % high on 2 (another summation order, another arrangement: the offset is
    the arrangement's). 8 spacings wide the same column (at c0 = 1.5 m/s) held a deviatoric
    stress: 0.65 and 1.11 over 6000 steps (at 0.1 mm, 1.61 and 0.82)."""
    from fracsph.measurements import hydrostatic_columns

    r = hydrostatic_columns.run_cohesive(16, steps=2000, relax_steps=2000)
    assert r["particles_inside_wall"] == 0
    assert r["min_pair_distance_dx"] >= 0.5
    assert r["slope_over_rho_g"] == pytest.approx(1.0, abs=0.15)
    assert r["normal_stress_slope_over_rho_g"] == pytest.approx(1.0, abs=0.15)
    assert r["error_rel"] < 0.06
    # The measured half is fitted in blocks too; their mean is the whole half's fit. Let settle
    # first (2000 steps of kinetic damping), the blocks' standard error was 0.92 % (1 thread) and
    # 0.98 % (2 threads). After 1000 steps of damping, which at c0 = 2.5 m/s is 0.6 times the
    # simulated time that sufficed at 1.5, the acoustic mode still rang through them: 1.8 % and
    # 1.5 % (with the 0.1 mL theta drop's s_sf; with it and 2000 steps, 0.58 and 0.32 %).
    blocks = r["bottom_pressure_block_errors_rel"]
    assert len(blocks) == hydrostatic_columns.BLOCKS and 0 < r["bottom_pressure_std_error_rel"] < 0.012
    assert sum(blocks) / len(blocks) == pytest.approx(r["bottom_pressure_pa"] / r["reference_pa"] - 1, abs=0.01)


def test_hydrostatic_arrangements_are_judged_by_their_mean():
    """The calibrated column's bar applies to the mean bottom pressure over its arrangements
    (hydrostatic.COHESIVE_SEEDS); spread and standard error come from the sample deviation."""
    from fracsph.validation import hydrostatic

    rows = [{"error_signed": (p - 40.0) / 40.0, "seed": k} for k, p in enumerate((38.8, 39.9, 40.1))]
    s = hydrostatic.arrangement_summary(rows)
    errs = [-0.03, -0.0025, 0.0025]
    assert s["errors_signed"] == pytest.approx(errs)
    assert s["mean_error_signed"] == pytest.approx(sum(errs) / 3)
    assert s["error_rel"] == pytest.approx(0.01)
    assert s["spread"] == pytest.approx(0.0175)
    assert s["standard_error"] == pytest.approx(0.0175 / 3 ** 0.5)
    assert s["max_error_rel"] == pytest.approx(0.03) and s["seeds"] == [0, 1, 2]
    assert hydrostatic.arrangement_summary(rows[:1])["spread"] is None


def test_slab_tension_of_the_literal_reading():
    """physics.md's prototype: +0.36 N/m (pair +0.55, pressure -0.20) for the literal reading at
    the printed low-res s_ff. fracsph measured 0.352 (+0.556, -0.203) over 1000 steps."""
    from fracsph.measurements import films

    r = films.run_one("low-res", "literal", 1.0, steps=600)
    assert 0.25 < r["sigma_measured"] < 0.45
    assert r["sigma_pair_part"] > 0 > r["sigma_pressure_part"]
    assert 1100 < r["equilibrium_density"] < 1300          # physics.md: about 1190


def test_static_drop_default_profile_holds_its_arrangement(tmp_path):
    rep = validation.run("static-drop", tmp_path, quick=True, plot=False)
    run = rep["runs"][0]
    assert run["profile"] == "literal_core" and run["status"] == "stable"
    assert run["nn_p01_dx"] >= 0.5                 # measured 0.86 dx after 1000 + 500 steps
    assert run["error_rel"] < 1.0                  # peak speed below the capillary speed
    assert run["density_error_rel"] < 0.1          # measured 0.025


def test_stability_table_stops_an_overlapping_drop_with_its_reason(tmp_path):
    rep = validation.run("stability", tmp_path, quick=True, plot=False)
    by = {r["case"]: r for r in rep["runs"]}
    assert by["c0=1.5"]["status"] == "stable"
    assert by["drop overlapping a wall"]["status"] == "stopped"
    assert by["sessile c0=1.5"]["status"] == "stable"
    assert rep["stiff_pass"] is None                 # the quick run has no stiff rows
    assert "inside a wall" in by["drop overlapping a wall"]["message"] or "overlap" in by["drop overlapping a wall"]["message"]
    assert rep["pass"]


def test_stability_film_and_sessile_rows_hold_the_calibrated_water(tmp_path):
    """The table's wall-free film and sessile drop rows (issue 22's first target names films,
    free drops and sessile drops): each is the body it names, at the c0 it names, and the shipped
    water at its own c0 holds them (stable: no guard, p01 >= 0.5 dx, no tenfold energy growth: the
    film's from the run's middle, the sessile drop's from its first check) with a density
    variation within 3 %."""
    from fracsph.validation import drops

    film = drops.stability_case("film c0=1.5", steps=1000, dump_directory=str(tmp_path))
    assert (film["body"], film["c0"], film["particles"]) == ("film", 1.5, 10 * 10 * 16)
    assert film["status"] == "stable", film
    assert film["nn_p01_dx"] >= 0.5 and film["density_error_rel"] <= 0.03      # measured 0.88 dx, 1.9 %
    sessile = drops.stability_case("sessile c0=1.5", steps=300, dump_directory=str(tmp_path))
    assert (sessile["body"], sessile["c0"], sessile["density_reference"]) == ("sessile", 1.5, "start")
    assert sessile["particles"] > 500              # 0.1 mL at 0.5 mm: ~800 fluid particles
    assert sessile["status"] == "stable" and sessile["density_error_rel"] <= 0.03          # measured 0.85 dx, 0.16 %
    assert drops._body_and_c0("sessile c0=20") == ("sessile", 20.0)
    assert drops._body_and_c0("film c0=10") == ("film", 10.0)
    assert drops._body_and_c0("c0=4") == (None, 4.0)
    assert drops._body_and_c0("dt=1.5x") == (None, None)
    assert drops._body_and_c0("0.1 mL drop thrown at a wall at 1 m/s") == (None, None)


def test_stability_verdicts_judge_the_c0_rows(tmp_path):
    """stiff_pass needs every c0 = 10 and 20 m/s row stable with density variation <= 3 %;
    stable_at_every_c0 every c0 row; `pass` only that nothing ended silently wrong (stand-in rows)."""
    from fracsph.validation import drops

    def stand_in(bad):
        def run(name, steps, strength, dump_directory="", overrides=None, calibration=None):
            status, density = bad.get(name, ("stable", 0.01))
            return {"case": name, "c0": drops._body_and_c0(name)[1], "status": status, "steps": steps,
                    "wall_s": 0.0, "density_error_rel": density,
                    "kinetic_energy_j": {"first": 1.0, "middle": 1.0, "max": 1.0, "last": 1.0},
                    "peak_speed_m_s": 0.0, "nn_p01_dx": 0.9}
        return run

    good = drops.stability(tmp_path / "good", plot=False, run=stand_in({}))
    assert good["pass"] and good["stiff_pass"] and good["stable_at_every_c0"]
    dense = drops.stability(tmp_path / "dense", plot=False, run=stand_in({"sessile c0=20": ("stable", 0.04)}))
    assert dense["pass"] and dense["stiff_pass"] is False and dense["stable_at_every_c0"] is False
    soft = drops.stability(tmp_path / "soft", plot=False, run=stand_in({"c0=1.5": ("unstable", 0.01)}))
    assert soft["stiff_pass"] and soft["stable_at_every_c0"] is False and not soft["pass"]


def test_stability_candidates_apply_to_the_c0_rows_only(tmp_path):
    """A candidate's physics reaches the stiff rows' drop (a pressure floor of 0 removes the
    tension that pairs it at c0 = 4), and is refused on rows that are not a c0 row."""
    from fracsph.validation import drops

    row = drops.stability_case("c0=4", steps=200, dump_directory=str(tmp_path), overrides={"pressure_floor": 0.0})
    assert row["physics_overrides"] == {"pressure_floor": 0.0} and row["steps"] > 0
    with pytest.raises(ValueError, match="c0 rows only"):
        drops.stability_case("dt=1x", steps=10, overrides={"pressure_floor": 0.0})


def test_contact_angle_of_one_ratio():
    """s_sf/s_ff = 0.3 (the paper's) at the printed low-res s_ff: a short run must be a cap between
    full wetting and non-wetting, on the wall and not inside it."""
    from fracsph.measurements import contact_angles

    r = contact_angles.run_ratio(0.3, ring_time=0.05, damp_time=0.03, free_steps=100)
    assert r["status"] == "ran"
    assert 50.0 < r["theta_deg"] < 130.0
    assert r["nn_p01_dx"] >= 0.5


def test_sessile_quick_drop_sits_near_its_young_laplace_height(tmp_path):
    """0.05 mL at dx = 0.5 mm with the shipped calibration (h = 2.4 dx), a quarter drop (the
    sweep's default) on the quick 0.08 s schedule: 1.757 mm against 1.996 mm, 12 %; the whole
    drop from the same particles, 1.915 mm, 4 %. Unsettled, 99 or 396 particles still ring;
    settled (0.6 s), quarter and whole stood at 1.902 and 1.925 mm (issue 3's notes)."""
    rep = validation.run("sessile", tmp_path, quick=True, plot=False)
    r = rep["runs"][0]
    assert r["status"] == "ran"
    assert r["error_rel"] < 0.2
    assert r["nn_p01_dx"] >= 0.5
    est = r["density_variation_estimate"]       # 2 sigma / (rho0 R c0^2) of the settled drop, about 1 %
    assert 0.002 < est["capillary"] < 0.03 and est["worst"] >= est["hydrostatic"] > 0
    assert json.load(open(tmp_path / "sessile.json"))["runs"][0]["volume_ml"] == 0.05
    from fracsph import provenance

    assert r["core_build"] == provenance.core_build() and rep["core_builds"] == [provenance.core_build()]


def test_laplace_quick_drops_read_the_film_tension_within_a_fifth(tmp_path):
    """Two drops (R = 8, 12 spacings, settled over 1.5 capillary times, 200 steps) and a film of
    the low-res set, started at their Laplace density and sampled every 10 steps: each drop's
    P_in R / 2 is within 20 % of the film's Kirkwood-Buff sigma (measured in the quick run: 0.2069
    and 0.2193 against 0.1949 N/m), the flat limit is the intercept of P_in R / 2 against 1/R
    (0.2445 from these two, so short a run: no measurement), and the report has one summary per
    set."""
    rep = validation.run("laplace", tmp_path, quick=True, plot=False)
    (summary,) = rep["sets"]
    film = summary["sigma_kirkwood_buff_n_m"]
    assert 0.15 < film < 0.25
    assert all(abs(r["sigma_of_radius_n_m"] / film - 1) < 0.2 for r in rep["runs"])
    (r8, r12) = rep["runs"]
    intercept = (r12["sigma_of_radius_n_m"] * r12["radius_m"] - r8["sigma_of_radius_n_m"] * r8["radius_m"]) / (
        r12["radius_m"] - r8["radius_m"])
    assert summary["sigma_laplace_n_m"] == pytest.approx(intercept, rel=1e-9)
    assert all(0 < r["core_compression"] < 0.1 for r in rep["runs"])
    assert all(r["settle_steps"] > 0 and len(r["pressure_inside_series_pa"]) == 10 for r in rep["runs"])
    assert json.load(open(tmp_path / "laplace.json"))["sets"][0]["set"] == "low-res"
