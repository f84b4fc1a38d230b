"""The coarsest resolution of each validation case, through the same code as the full study."""
import json
import math
import os

import numpy as np
import pytest

import fracsph
from fracsph import geometry, validation


def test_poiseuille_coarse(tmp_path):
    rep = validation.run("poiseuille", tmp_path, quick=True, plot=False)
    run = rep["runs"][0]
    assert run["n_across"] == 10
    assert run["error_linf"] < 0.08            # measured 0.035 at 10 across (0.0059 at 40)
    assert max(run["error_linf_at"].values()) < 0.08
    saved = json.load(open(tmp_path / "poiseuille.json"))
    assert saved["runs"][0]["steps"] == run["steps"] and "pass" in saved


def test_couette_coarse(tmp_path):
    rep = validation.run("couette", tmp_path, quick=True, plot=False)
    assert rep["runs"][0]["error_linf"] < 0.05  # measured 0.0097 at 10 across (0.0028 at 40)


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
    from fracsph.validation import hydrostatic

    r = hydrostatic.run_cohesive(16, steps=2000, relax_steps=2000)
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
    assert len(blocks) == hydrostatic.BLOCKS and 0 < r["bottom_pressure_std_error_rel"] < 0.012
    assert sum(blocks) / len(blocks) == pytest.approx(r["bottom_pressure_pa"] / r["reference_pa"] - 1, abs=0.01)


def test_unknown_validation_case_suggests():
    from fracsph import CaseError

    with pytest.raises(CaseError, match="did you mean 'poiseuille'"):
        validation.run("poiseuile", "/nonexistent")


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
    assert "inside a wall" in by["drop overlapping a wall"]["message"] or "overlap" in by["drop overlapping a wall"]["message"]
    assert rep["pass"]


def test_contact_angle_of_one_ratio():
    """s_sf/s_ff = 0.3 (the paper's) at the printed low-res s_ff: a short run must be a cap between
    full wetting and non-wetting, on the wall and not inside it."""
    from fracsph.measurements import contact_angles

    r = contact_angles.run_ratio(0.3, ring_time=0.05, damp_time=0.03, free_steps=100)
    assert r["status"] == "ran"
    assert 50.0 < r["theta_deg"] < 130.0
    assert r["nn_p01_dx"] >= 0.5


def test_cap_angle_formula():
    import numpy as np

    from fracsph import references

    # A hemisphere of radius 1: height 1, volume 2 pi / 3 -> 90 deg; a cap of angle 60 deg.
    assert references.cap_angle_deg(1.0, 2 * np.pi / 3) == pytest.approx(90.0, abs=1e-9)
    R, th = 1.0, np.radians(60.0)
    H = R * (1 - np.cos(th))
    V = np.pi * H * H * (3 * R - H) / 3
    assert references.cap_angle_deg(H, V) == pytest.approx(60.0, abs=1e-9)


def test_sessile_reference_and_initial_cap():
    import numpy as np

    from fracsph import references

    table = references.reference_table()
    assert references.reference_height(table, 0.1, 65.0) == pytest.approx(2.3424e-3)
    mid = references.reference_height(table, 0.1, 55.0)
    assert mid == pytest.approx(0.5 * (1.7724e-3 + 2.3424e-3))
    with pytest.raises(fracsph.CaseError, match="outside the reference table"):
        references.reference_height(table, 0.1, 120.0)
    a = 2.5e-4
    pts, height, base = geometry.lattice_cap(0.05e-6, 65.0, a)
    assert len(pts) * a ** 3 == pytest.approx(0.05e-6, rel=0.05)   # the lattice fills the cap's volume
    assert pts[:, 2].min() > 0 and pts[:, 2].max() < height
    assert np.hypot(pts[:, 0], pts[:, 1]).max() < base


def test_the_young_laplace_root_finder_brackets_steep_and_flat_roots_and_refuses_a_bracket_without_one():
    """references._bracketed_root (Illinois regula falsi): a root of x^2 - 2, of a steep exponential
    (where plain regula falsi creeps from one end), an end that is the root, and no sign change."""
    import math

    from fracsph import references

    x, _ = references._bracketed_root(lambda x: x * x - 2.0, 0.0, 2.0, 1e-12)
    assert x == pytest.approx(math.sqrt(2.0), abs=1e-12)
    calls = []
    x, _ = references._bracketed_root(lambda x: (calls.append(x), math.exp(10 * x) - 1e4)[1], -1.0, 1.0, 1e-12)
    assert x == pytest.approx(math.log(1e4) / 10, abs=1e-12) and len(calls) < 40
    assert references._bracketed_root(lambda x: x, 0.0, 2.0, 1e-9) == (0.0, 0.0)
    with pytest.raises(ValueError, match="no sign change"):
        references._bracketed_root(lambda x: x + 5.0, 0.0, 2.0, 1e-9)


def test_young_laplace_drop_has_its_volume_down_to_a_flat_puddle_and_inverts_to_its_angle():
    """The solver's drop holds the volume asked for, also a puddle whose apex radius is far beyond
    the first bracket: 2 mL at 1 deg has b = 4e16 m, a base radius of 117 mm, and stands 1.2 %
    above the 2D limit 2 lambda_c sin(theta/2), lifted by its rim's azimuthal curvature. The
    bisection it replaced stopped at b = 10 m and returned a drop of 15 mm holding 0.024 mL; with
    an apex test scaled by b (r < 1e-12 b) every r of this puddle counted as the apex, dropped
    sin(phi)/r and gave the 2D limit itself. young_laplace_angle gives back the angle of a solved
    drop's height to its 1e-4 deg (checked on the two drops that are not puddles)."""
    import math

    import numpy as np

    from fracsph import references

    lc = math.sqrt(references.SIGMA_TABLE / (references.RHO_TABLE * references.G))
    for volume, theta in ((2e-6, 1.0), (2e-6, 65.0), (5e-9, 150.0)):
        height, base, (rs, zs) = references.young_laplace_drop(volume, theta)
        held = math.pi * np.sum((0.5 * (rs[1:] + rs[:-1])) ** 2 * np.diff(zs))
        assert held == pytest.approx(volume, rel=1e-6)
        assert rs[-1] == base and zs[-1] == height
        if theta > 10.0:      # a puddle's inversion shoots 2e4-step meridians: seconds
            assert references.young_laplace_angle(volume, height) == pytest.approx(theta, abs=2e-4)
        else:
            assert 1.005 < height / (2 * lc * math.sin(math.radians(theta / 2))) < 1.05 and base > 0.1


def test_young_laplace_drop_reproduces_the_reference_table():
    """The start shape's solver against sessile_drop_heights.csv (computed independently): apex
    heights and base radii within 1e-3 from a cap-like drop to a puddle, for the table's three
    liquids; the lattice fills it."""
    import numpy as np

    from fracsph import references
    from fracsph.measurements import sessile_drops

    rows = [r for r in references.reference_table()
            if r["volume_mL"] in (0.005, 0.1, 2.0) and r["theta_deg"] in (45.0, 65.0, 90.0)]
    assert len(rows) == 27
    for r in rows:
        height, base, _ = references.young_laplace_drop(r["volume_mL"] * 1e-6, r["theta_deg"], r["rho_kg_m3"], r["sigma_N_m"])
        assert height * 1e3 == pytest.approx(r["height_mm"], rel=1e-3)
        assert base * 1e3 == pytest.approx(r["base_radius_mm"], rel=1e-3)
    a = 2.5e-4
    pts, height, base = references.young_laplace_points(0.2e-6, 65.0, a)
    assert len(pts) * a ** 3 == pytest.approx(0.2e-6, rel=0.03)
    assert pts[:, 2].min() > 0 and pts[:, 2].max() < height
    assert np.hypot(pts[:, 0], pts[:, 1]).max() < base
    with pytest.raises(fracsph.CaseError, match="start_shape"):
        sessile_drops.run_drop(0.01, 5e-4, start_shape="sphere")


def test_a_quarter_sessile_drop_starts_as_the_quarter_of_the_whole_drop():
    """run_drop(symmetry="quarter") fills x, y > 0 half a spacing off the mirror planes; its
    three images are the rest of the whole drop's lattice, point for point."""
    import numpy as np

    from fracsph import references
    from fracsph.measurements import sessile_drops

    a = 2.5e-4
    for make in (lambda q: references.young_laplace_points(0.05e-6, 65.0, a, quarter=q),
                 lambda q: geometry.lattice_cap(0.05e-6, 65.0, a, quarter=q)):
        quarter, hq, bq = make(True)
        whole, hw, bw = make(False)
        assert (hq, bq) == (hw, bw)
        assert quarter[:, :2].min() == pytest.approx(0.5 * a)
        images = np.concatenate([quarter * s for s in ((1, 1, 1), (-1, 1, 1), (1, -1, 1), (-1, -1, 1))])
        key = lambda p: set(map(tuple, np.rint(p / (0.5 * a)).astype(int)))
        assert len(images) == len(whole) and key(images) == key(whole)
    with pytest.raises(fracsph.CaseError, match="symmetry"):
        sessile_drops.run_drop(0.01, 5e-4, symmetry="half")


def test_cap_angle_from_centroid_inverts_the_cap():
    import numpy as np

    from fracsph import references

    for th in (20.0, 65.0, 90.0, 140.0):
        c = np.cos(np.radians(th))
        R = 1.3e-3
        V = np.pi * R ** 3 / 3 * (2 + c) * (1 - c) ** 2
        zc = R * (3 * (1 + c) ** 2 / (4 * (2 + c)) - c)
        assert references.cap_angle_from_centroid(zc, V) == pytest.approx(th, abs=1e-6)
    # hemisphere: centroid at 3R/8
    assert references.cap_angle_from_centroid(3 / 8, 2 * np.pi / 3) == pytest.approx(90.0, abs=1e-6)
    # independent of the formula: a cap filled with lattice points, its centroid measured
    a = 1e-4
    for th in (45.0, 65.0, 120.0):
        pts, _, _ = geometry.lattice_cap(0.05e-6, th, a)
        got = references.cap_angle_from_centroid(pts[:, 2].mean(), len(pts) * a ** 3)
        assert got == pytest.approx(th, abs=1.5)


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



def _pairing_drop(neighbors, dump_directory=""):
    """A drop that pairs: c0 = 20 m/s with the h = 3.42 dx calibration at 0.5 mm
    (water-pmma-h3.42), not the default one: with its shorter kernel the same stiff drop boils
    instead (the agitation watch's test below)."""
    from fracsph import Physics
    from fracsph.measurements import free_drops

    physics = Physics(**{**fracsph.calibrated("water-pmma-h3.42", dx=5e-4), "c0": 20.0})
    return free_drops.free_drop(physics, 2.5e-3, dump_directory=dump_directory, neighbors=neighbors)[0]


def test_a_stiff_eos_drop_is_stopped_by_the_pairing_watch_with_a_dump(tmp_path):
    # 20 % of the drop paired from step 10 on (measured), so the watch stops it 200 steps later.
    from fracsph import Neighbors, SimulationError

    sim = _pairing_drop(Neighbors(collapse_action="stop"), dump_directory=str(tmp_path))
    with pytest.raises(SimulationError, match="FRACSPH-ERROR kind=collapse") as err:
        sim.run(steps=300)
    assert "dump" in str(err.value)
    assert list(tmp_path.glob("fracsph-guard-rank0-step*-id*.h5"))


def test_the_pairing_watch_only_warns_by_default(capfd):
    from fracsph import Neighbors

    sim = _pairing_drop(Neighbors())
    sim.engine.set_quiet(False)
    sim.run(steps=300)                            # no exception: the default action is a warning
    assert sim.engine.collapsed_fraction > 0.01
    err = capfd.readouterr().err
    # It says what it knows: where the paired fluid is, that the scene has a pair force, the EOS.
    assert "warning" in err and "in the bulk" in err and "has a pair force (literal_core" in err
    assert "c0 = 20 m/s" in err and "lower physics.c0 or s_ff" in err


def _column(pressure_floor):
    """A quasi-2-D water column (10 x 20 spacings, 4 deep and periodic) collapsing on a floor
    against a wall, with no pair force: the tensile instability's scene."""
    from fracsph import Domain, Physics, Simulation

    dx = 1e-3
    physics = Physics(dx=dx, rho0=1000.0, c0=3.0, mu=1e-3, h_over_dx=2.4, body_force=(0.0, 0.0, -9.81),
                      pressure_floor=pressure_floor)
    sim = Simulation(physics=physics, domain=Domain(lower=(-3 * dx, 0, -3 * dx), upper=(0.04, 4 * dx, 0.03),
                                                    periodic=(False, True, False)))
    sim.add_wall_plate(axis=2, at=0.0, facing=1, lower=(-3 * dx, 0, -3 * dx), upper=(0.04, 4 * dx, 0))
    sim.add_wall_plate(axis=0, at=0.0, facing=1, lower=(-3 * dx, 0, 0), upper=(0, 4 * dx, 0.03))
    sim.add_fluid_block(lower=(0, 0, 0), upper=(10 * dx, 4 * dx, 20 * dx))
    sim.engine.set_quiet(False)
    return sim


def test_the_pairing_warning_of_a_scene_without_pair_force_names_the_pressure_floor(capfd):
    # Measured: the watch warned at step 280 (9 % paired), 19 % by step 400; with the EOS
    # clamped at 0 Pa, none.
    sim = _column(None)
    sim.run(steps=400)
    err = capfd.readouterr().err
    assert "has no pair force" in err and "no pressure floor" in err and "physics.pressure_floor = 0" in err
    assert "pair force (" not in err
    clamped = _column(0.0)
    clamped.run(steps=400)
    assert clamped.engine.collapsed_fraction < sim.engine.collapsed_fraction


def test_a_boiling_drop_is_stopped_by_the_agitation_watch_and_a_calm_one_is_not(tmp_path):
    """A drop at rest with a short kernel (h = 2.4 dx, the water-pmma calibration made at it:
    s_ff 4.959e-5 N) and a stiff EOS (c0 = 20 m/s) boils: its particles move against their
    neighbours at ~0.3 of the capillary speed of one spacing for good (measured), and never pair
    for long. The agitation watch stops it; the same drop at c0 = 1.5 m/s stays near 0.05."""
    from fracsph import Neighbors, Physics
    from fracsph.measurements import free_drops

    def drop(c0, action):
        physics = Physics(dx=5e-4, h_over_dx=2.4, rho0=930.0, rho_wall=1000.0, c0=c0, mu=1e-3,
                          pair_force="literal_core", s_ff=4.959e-5)
        sim = free_drops.free_drop(physics, 2.5e-3, dump_directory=str(tmp_path),
                                   neighbors=Neighbors(agitation_action=action))[0]
        sim.relax(steps=500, every=10)             # the stability table's start (unrelaxed, it splashes apart)
        return sim

    calm = drop(1.5, "stop")
    calm.run(steps=1500)                           # no exception
    assert 0 < calm.engine.agitation < 0.15
    boiling = drop(20.0, "stop")
    with pytest.raises(fracsph.SimulationError, match="kind=agitation") as err:
        boiling.run(steps=5000)
    assert err.value.report["step"] >= 1500 and "boils" in str(err.value) and "dump" in str(err.value)
    assert list(tmp_path.glob("fracsph-guard-rank0-step*-id*.h5"))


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


def test_static_drop_resumes_from_its_partial_file(tmp_path, monkeypatch):
    """The long static-drop case keeps finished drops in static-drop.partial.json; a second run
    in the same folder runs only the drops not there, then writes the report and removes the
    partial file. (The drops are stand-ins: this is the bookkeeping, not the physics.)"""
    from fracsph.validation import drops

    calls = []

    def fake(profile, radius_cells, steps, s_factor=1.0, dump_directory=""):
        calls.append((profile, radius_cells))
        if len(calls) == 3 and not getattr(fake, "resumed", False):
            raise KeyboardInterrupt          # the session ends during the third drop
        return {"profile": profile, "s_factor": s_factor, "radius_cells": radius_cells, "steps_asked": steps,
                "particles": 10, "steps": steps, "wall_s": 1.0, "peak_speed_m_s": 1e-3, "error_rel": 0.01,
                "density_error_rel": 0.01, "nn_min_dx": 0.8, "nn_p01_dx": 0.9, "status": "stable"}

    monkeypatch.setattr(drops, "run_static", fake)
    rows = (("literal_core", 1.0), ("repulsive_core", 1.0))
    with pytest.raises(KeyboardInterrupt):
        drops.static_drop(str(tmp_path), plot=False, rows=rows)
    assert len(json.load(open(tmp_path / "static-drop.partial.json"))["runs"]) == 2
    assert not (tmp_path / "static-drop.json").exists()
    fake.resumed = True
    calls.clear()
    rep = drops.static_drop(str(tmp_path), plot=False, rows=rows)
    assert len(calls) == 2 * len(drops.RADIUS_CELLS) - 2
    assert len(rep["runs"]) == 2 * len(drops.RADIUS_CELLS) and rep["pass"]
    assert (tmp_path / "static-drop.json").exists() and not (tmp_path / "static-drop.partial.json").exists()


def test_sessile_resumes_only_drops_of_the_same_calibration(tmp_path, monkeypatch):
    """sessile keeps finished drops in sessile.partial.json; a second run in the same folder runs
    only the drops not there, and not a drop whose calibration changed since. (Stand-in drops:
    the bookkeeping, not the physics.)"""
    from fracsph.validation import sessile

    calls, dirs = [], {}

    def fake(volume_ml, dx, ring_time, damp_time, free_steps, table, work_dir, symmetry):
        calls.append(volume_ml)
        dirs.setdefault(volume_ml, set()).add(work_dir)
        if len(calls) == 2 and not getattr(fake, "resumed", False):
            raise KeyboardInterrupt              # the session ends during the second drop
        e = sessile.calibration_entry(sessile.CALIBRATION, dx=dx)
        return {"volume_ml": volume_ml, "dx": dx, "status": "ran", "theta_calibrated_deg": e["theta_measured"],
                "height_m": 1e-3, "height_reference_m": 1e-3, "error_rel": 0.0, "theta_apparent_deg": 65.0,
                "fluid_particles": 1, "particles": 1, "steps": 1, "wall_s": 0.0, "nn_p01_dx": 0.9,
                "start_theta_deg": e["theta_measured"], "start_shape": "young-laplace", "s_ff": e["s_ff"],
                "s_sf": e["s_sf"], "h_over_dx": e["physics"].get("h_over_dx", 3.42), "ring_time_s": ring_time,
                "damp_time_s": damp_time, "free_steps_asked": free_steps, "symmetry": symmetry}

    monkeypatch.setattr(sessile, "run_drop", fake)
    vols = (0.005, 0.01, 0.02)
    with pytest.raises(KeyboardInterrupt):
        sessile.sessile(str(tmp_path), plot=False, volumes=vols, resolutions=(5e-4,))
    kept = json.load(open(tmp_path / "sessile.partial.json"))["runs"]
    assert [r["volume_ml"] for r in kept] == [0.005]
    fake.resumed = True
    calls.clear()
    rep = sessile.sessile(str(tmp_path), plot=False, volumes=vols, resolutions=(5e-4,))
    assert calls == [0.01, 0.02] and [r["volume_ml"] for r in rep["runs"]] == list(vols)
    # Each drop checkpoints into its own folder, and the drop cut short continues in the same one.
    assert all(len(d) == 1 for d in dirs.values()) and len({next(iter(d)) for d in dirs.values()}) == len(vols)
    assert all(os.path.dirname(next(iter(d))) == str(tmp_path / "drops") for d in dirs.values())
    assert not (tmp_path / "sessile.partial.json").exists()
    # A drop kept from another calibration (another s_sf) is run again.
    kept[0]["s_sf"] *= 1.1
    with open(tmp_path / "sessile.partial.json", "w") as f:
        json.dump({"case": "sessile", "partial": True, "runs": kept}, f)
    calls.clear()
    sessile.sessile(str(tmp_path), plot=False, volumes=vols, resolutions=(5e-4,))
    assert calls == list(vols)


def test_laplace_judges_the_calibrated_set_and_reports_the_paper_sets(monkeypatch, tmp_path):
    """The calibrated set's physics is the stored calibration as it is (no s_sf: no wall); an
    unknown set names the allowed ones; the pass is the calibrated set's agreement, with the paper
    sets' reported beside it. (The drops and films are stand-ins: this is the bookkeeping.)"""
    from fracsph.materials import calibrated
    from fracsph.measurements import films, laplace_drops
    from fracsph.validation import laplace

    p, physics = films.physics_for("water-pmma 0.5 mm", mu=0.05)
    stored = calibrated("water-pmma", dx=5e-4)
    assert p["dx"] == 5e-4 and physics.get("s_ff") == stored["s_ff"] and not physics.get("s_sf")
    assert physics.get("mu") == 0.05
    with pytest.raises(fracsph.CaseError, match="water-pmma 0.5 mm"):
        films.physics_for("mid-res")

    film = {"low-res": 0.196, "high-res": 0.2375, "water-pmma 0.5 mm": 0.070}
    flat = {"low-res": 0.208, "high-res": 0.2345, "water-pmma 0.5 mm": 0.0715}

    def fake_drop(set_name, rc, profile, s_factor, steps, **kw):
        # P_in R / 2 = flat + 1e-5 / R: the fit's intercept is `flat`.
        r = rc * 5e-4
        return {"set": set_name, "radius_cells": rc, "radius_m": r, "particles": 1, "steps": steps, "wall_s": 0.0,
                "pressure_inside_pa": 2 * (flat[set_name] + 1e-5 / r) / r, "core_compression": 0.01,
                "sigma_of_radius_n_m": flat[set_name] + 1e-5 / r, "nn_min_dx": 0.9, "nn_p01_dx": 0.9}

    def fake_film(set_name, profile, s_factor, steps, **kw):
        return {"sigma_measured": film[set_name], "sigma_pair_estimate": 0.1}

    monkeypatch.setattr(laplace_drops, "run_one", fake_drop)
    monkeypatch.setattr(films, "run_one", fake_film)
    rep = laplace.laplace(tmp_path, plot=False)
    assert rep["judged_sets"] == ["water-pmma 0.5 mm"]
    assert rep["paper_sets_within_bar"] == {"low-res": False, "high-res": True}
    assert rep["pass"] is True                       # 2.1 % on the calibrated set
    flat["water-pmma 0.5 mm"] = 0.0750               # 7.1 %: fails
    assert laplace.laplace(tmp_path, plot=False)["pass"] is False
    assert not (tmp_path / "laplace.partial.json").exists()

    # Resumable: a case stopped in its sixth drop runs only the rest when called again.
    calls, stop_at = [], [6]

    class Stopped(Exception):
        pass

    def counted_drop(set_name, rc, *a, **kw):
        calls.append((set_name, rc))
        if len(calls) == stop_at[0]:
            raise Stopped
        return fake_drop(set_name, rc, *a, **kw)

    monkeypatch.setattr(laplace_drops, "run_one", counted_drop)
    with pytest.raises(Stopped):
        laplace.laplace(tmp_path, plot=False)
    stop_at[0] = None
    assert len(json.load(open(tmp_path / "laplace.partial.json"))["runs"]) == 2 + 5     # two films, five drops
    calls.clear()
    rep = laplace.laplace(tmp_path, plot=False)
    assert calls == [("high-res", 12), ("high-res", 16), ("high-res", 20), ("water-pmma 0.5 mm", 8),
                     ("water-pmma 0.5 mm", 12), ("water-pmma 0.5 mm", 16), ("water-pmma 0.5 mm", 20)]
    assert len(rep["runs"]) == 12 and not (tmp_path / "laplace.partial.json").exists()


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


def test_hydrostatic_calibrated_arrangements_continue_after_a_stop(tmp_path, monkeypatch):
    """hydrostatic() keeps each finished calibrated column (DIR/hydrostatic.partial.json): stopped
    during the second arrangement, it runs only that one again, then reports both, judged by
    their mean, and removes the partial file. A small column (16 layers at 0.25 mm, 6 spacings
    wide, 1000 steps): this is the bookkeeping; the calibrated column's physics is the test above."""
    import functools

    from fracsph.validation import hydrostatic

    monkeypatch.setattr(hydrostatic, "STEPS", 1000)
    monkeypatch.setattr(hydrostatic, "COHESIVE_LAYERS", 16)
    monkeypatch.setattr(hydrostatic, "COHESIVE_SEEDS", (0, 1))
    monkeypatch.setattr(hydrostatic, "COHESIVE_CALIBRATIONS", ("water-pmma",))
    real, calls = functools.partial(hydrostatic.run_cohesive, width_cells=6), []

    def stopped_in_the_second(*a, **kw):
        calls.append(kw["seed"])
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*a, **kw)

    monkeypatch.setattr(hydrostatic, "run_cohesive", stopped_in_the_second)
    with pytest.raises(KeyboardInterrupt):
        hydrostatic.hydrostatic(tmp_path, plot=False, resolutions=(20,))
    assert (tmp_path / "hydrostatic.partial.json").exists()
    calls.clear()
    monkeypatch.setattr(hydrostatic, "run_cohesive", lambda *a, **kw: (calls.append(kw["seed"]), real(*a, **kw))[1])
    rep = hydrostatic.hydrostatic(tmp_path, plot=False, resolutions=(20,))
    assert calls == [1]
    (arr,) = rep["calibrated_model_arrangements"]
    assert arr["arrangements"] == 2 and arr["seeds"] == [0, 1] and arr["judged"]
    assert [r["seed"] for r in rep["calibrated_model_runs"]] == [0, 1]
    assert rep["calibrated_model_runs"][1]["jitter"] == hydrostatic.COHESIVE_JITTER
    assert rep["calibrated_model_bars_met"] == arr["bars_met"]
    assert arr["error_rel"] == pytest.approx(abs(sum(arr["errors_signed"]) / 2))
    assert not (tmp_path / "hydrostatic.partial.json").exists()


def _short_sessile_schedule(monkeypatch):
    """The sessile sweep's schedule cut to the quick run's (0.05 s ring, 0.03 s damp, 200 free
    steps): run_drop gets it from sessile(), also in its worker processes."""
    from fracsph import protocols
    from fracsph.validation import sessile

    monkeypatch.setattr(protocols, "RING_TIME", sessile.QUICK_RING)
    monkeypatch.setattr(protocols, "DAMP_TIME", sessile.QUICK_DAMP)
    monkeypatch.setattr(sessile, "FREE_STEPS", 200)


def test_sessile_workers_run_the_drops_of_one_process(tmp_path, monkeypatch):
    """Two drops in two worker processes give the rows one process gives at their thread count
    (half of this one's: the same arithmetic, bit for bit), in the report's order."""
    from fracsph.validation import sessile

    _short_sessile_schedule(monkeypatch)
    volumes = (0.005, 0.01)
    rep = sessile.sessile(str(tmp_path / "two"), volumes=volumes, resolutions=(5e-4,), workers=2, plot=False)
    assert [r["volume_ml"] for r in rep["runs"]] == list(volumes)
    assert not (tmp_path / "two" / "sessile.partial.json").exists()
    threads = fracsph.get_threads()
    fracsph.set_threads(max(1, threads // 2))
    try:
        one = sessile.sessile(str(tmp_path / "one"), volumes=volumes, resolutions=(5e-4,), plot=False)
    finally:
        fracsph.set_threads(threads)
    for a, b in zip(rep["runs"], one["runs"]):
        assert a["status"] == b["status"] == "ran"
        assert a["steps"] == b["steps"] and a["height_m"] == b["height_m"]
    assert sessile.drop_cost(2.0, 2.5e-4, 0.6) > sessile.drop_cost(1.0, 2.5e-4, 0.6) > sessile.drop_cost(2.0, 5e-4, 0.6)


def test_a_sessile_drop_that_fails_in_its_worker_is_named():
    """A drop whose worker raises (here a bad keyword reaches run_drop) is named with its error,
    after the other drops have run; nothing is handed over for it."""
    from fracsph.validation import sessile

    rows = []
    with pytest.raises(RuntimeError) as failed:
        sessile._run_in_workers([(0.005, 5e-4, None), (0.01, 5e-4, None)], 2, {"free_steps": "many"},
                                lambda *row: rows.append(row))
    # In the order the workers failed, which the machine decides.
    assert "0.005 mL at dx = 0.5 mm: TypeError" in str(failed.value)
    assert "0.01 mL at dx = 0.5 mm: TypeError" in str(failed.value)
    assert rows == []


def test_sessile_workers_are_refused_where_they_cannot_run(tmp_path, monkeypatch):
    from fracsph.validation import sessile

    for bad in (0, -1, 1.5, True):
        with pytest.raises(fracsph.CaseError, match="workers"):
            sessile.sessile(str(tmp_path), workers=bad)
    with pytest.raises(fracsph.CaseError, match="--workers is for sessile"):
        validation.run("laplace", str(tmp_path), quick=True, workers=2)
    monkeypatch.setenv("OMPI_COMM_WORLD_SIZE", "2")
    with pytest.raises(fracsph.CaseError, match="under mpirun"):
        sessile.sessile(str(tmp_path), workers=2)
    assert not os.listdir(tmp_path)        # refused before anything is written


def test_a_sessile_drop_tells_its_own_eta(tmp_path, monkeypatch, capsys):
    """The drop's progress line counts the steps left in the whole drop (ring, damp and the
    measurement), not in the run it is in: from the ring's end on, step plus steps left is the
    drop's length, and the last line has none left. Telling does not change the steps: the
    drop is the one settle gives without its progress calls, bit for bit (a work_dir does
    change the round-off: each checkpoint rebuilds the lists)."""
    import re

    from fracsph import protocols
    from fracsph.measurements import sessile_drops
    from fracsph.validation import sessile

    _short_sessile_schedule(monkeypatch)
    monkeypatch.setattr(sessile_drops, "PROGRESS_INTERVAL_S", 1e-6)     # every call (> 0: the engine checks it)
    rep = sessile.sessile(str(tmp_path), volumes=(0.005,), resolutions=(5e-4,), plot=False)
    lines = [(float(t), int(step), int(left)) for step, t, left in re.findall(
        r"step (\d+), t = (\S+) s, about (\d+) steps left in this drop, ETA \d+ s", capsys.readouterr().out)]
    steps = rep["runs"][0]["steps"]
    assert len(lines) >= 21                 # 1 ring and 10 damp stages, 10 measurement chunks
    assert all(left == 0 for t, step, left in lines if step == steps) and lines[-1][1] == steps
    for t, step, left in lines:
        assert step + left == pytest.approx(steps, rel=0.05 if t >= protocols.RING_TIME else 0.3)
    settle = sessile_drops.settle
    monkeypatch.setattr(sessile_drops, "settle", lambda *a, **k: settle(*a, **{**k, "progress": None}))
    untold = sessile_drops.run_drop(0.005, 5e-4, ring_time=protocols.RING_TIME, damp_time=protocols.DAMP_TIME,
                                    free_steps=200, work_dir=str(tmp_path / "untold"), symmetry="quarter")
    assert untold["steps"] == steps and untold["height_m"] == rep["runs"][0]["height_m"]


def test_sliding_drop_quick_measures_a_drop_sliding_down_a_vertical_plate(tmp_path):
    """0.05 mL on the vertical periodic plate at 0.5 mm for 0.15 s: the row's figures are there
    and consistent (the drop moves down the slope, no faster than free sliding allows, and the
    fastest particle is at least as fast as the mean)."""
    rep = validation.run("sliding-drop", tmp_path, quick=True, plot=False)
    r = rep["runs"][0]
    assert r["status"] == "ran" and r["steps"] > 1000
    h = r["history"]
    assert np.all(np.diff(h["t"]) > 0) and len(h["t"]) == len(h["u"]) == len(h["length_mm"])
    assert 0 < r["late_speed_m_s"] < 9.81 * 0.15 * 1.05          # at most free sliding
    assert 0 < r["early_acceleration_over_g_sin_alpha"] < 1.05
    assert r["max_mach"] >= max(h["u"]) / fracsph.calibrated("water-pmma", dx=5e-4)["c0"]
    assert set(rep["figures"]) == {"vertical_runs", "vertical_in_lab_band", "terminal_runs", "speed_bond_correlation"}
    assert json.load(open(tmp_path / "sliding-drop.json"))["case"] == "sliding-drop"


def test_dam_break_quick_tracks_the_surge_front_against_both_references(tmp_path):
    """a/dx = 10 (1600 particles): the front starts at the column's face, runs out along the
    floor, and is compared with Martin & Moyce and with Koshizuka & Oka at their points with
    T in 1.5 .. 3 (measured in the quick run: 8-16 % ahead of both)."""
    rep = validation.run("dam-break", tmp_path, quick=True, plot=False)
    r = rep["runs"][0]
    assert r["status"] == "ran" and r["a_over_dx"] == 10
    T, Z = np.array(r["history"]["T"]), np.array(r["history"]["Z"])
    assert Z[0] == pytest.approx(1.0) and T[-1] == pytest.approx(3.2, rel=1e-6)   # the face at x = a
    assert np.all(np.diff(Z) > -0.05) and 2.5 < Z[-1] < 5.0
    assert set(r["errors"]) == {"martin_moyce", "koshizuka_oka"}
    assert len(r["errors"]["martin_moyce"]["T"]) == 2 and len(r["errors"]["koshizuka_oka"]["T"]) == 4
    assert r["error_linf"] == max(abs(e) for v in r["errors"].values() for e in v["error_rel"])
    assert 0 <= r["max_paired_fraction"] <= 1 and 0.05 < r["max_mach"] < 0.5


def test_dam_break_candidates_reach_the_engine_and_are_named_in_their_rows():
    """The full study's candidates (no floor, artificial stress) at a/dx = 10: each row names its
    model and physics, and the artificial stress changes the run (the verdict's floor-0 model
    and each candidate are different physics)."""
    from fracsph.validation import dambreak

    rows = {name: dambreak.run_one(10, (name, over), t_end=1.0) for name, over in dambreak.CANDIDATES[:2]}
    for name, over in dambreak.CANDIDATES[:2]:
        assert rows[name]["model"] == name and rows[name]["physics_overrides"] == over
        assert rows[name]["status"] == "ran"
    plain, stressed = (rows[n]["history"]["Z"] for n, _ in dambreak.CANDIDATES[:2])
    assert plain != stressed


def test_stability_candidates_apply_to_the_c0_rows_only(tmp_path):
    """A candidate's physics reaches the stiff rows' drop (a pressure floor of 0 removes the
    tension that pairs it at c0 = 4), and is refused on rows that are not a c0 row."""
    from fracsph.validation import drops

    row = drops.stability_case("c0=4", steps=200, dump_directory=str(tmp_path), overrides={"pressure_floor": 0.0})
    assert row["physics_overrides"] == {"pressure_floor": 0.0} and row["steps"] > 0
    with pytest.raises(ValueError, match="c0 rows only"):
        drops.stability_case("dt=1x", steps=10, overrides={"pressure_floor": 0.0})


def test_impact_quick_is_stopped_by_the_mach_guard_and_measured_without_it(tmp_path):
    """A 0.1 mL drop at 1 m/s onto the plate at 0.5 mm, with the shipped c0 = 1.5 m/s: the impact
    throws particles faster than c0 (measured: over Mach 1 from step 30, Mach 1.5 at step 80), so the default
    watches stop it as guard `mach`; with the guard off the drop spreads and recoils, and its
    maximum spread is compared with Laan et al. 2014 (measured: 3.10 D_0 against 3.17)."""
    rep = validation.run("impact", tmp_path, quick=True, plot=False)
    guarded, free = sorted(rep["runs"], key=lambda r: not r["guarded"])
    assert guarded["guarded"] and guarded["status"] == "stopped" and "kind=mach" in guarded["message"]
    assert list(tmp_path.glob("fracsph-guard-rank0-step*-id*.h5"))       # the dump is in the case's folder
    assert not rep["pass"]                                   # a stop is a failure report, not a pass
    assert free["status"] == "ran" and not free["reached_edge"]
    assert free["laan"] == pytest.approx(3.166, abs=0.01) and free["clanet"] == pytest.approx(2.690, abs=0.01)
    assert 1.5 < free["spread_max"] < 8 and free["spread_final"] <= free["spread_max"]
    assert free["error_rel"] == pytest.approx(free["spread_max"] / free["laan"] - 1)


def test_liquid_structure_diagnostics_tell_a_lattice_from_a_gas():
    """Q6 is 0.354 on the simple cubic lattice (Steinhardt et al. 1983) and ~1/sqrt(bonds) for
    uniform random points; the lattice memory is 1 and ~0.065 (the volume share of spheres of a
    quarter spacing); g(r) of random points is 1."""
    from fracsph.validation import structure

    box = np.array([12.0] * 3)
    lattice = geometry.lattice_block((0, 0, 0), tuple(box), 1.0)
    q, bonds = structure.q6(lattice, box, 1.3)
    assert q == pytest.approx(math.sqrt(2) / 4, abs=1e-12) and bonds == 3 * len(lattice)
    assert structure.lattice_memory(lattice + 0.1, lattice, 1.0) == 1.0
    gas = np.random.default_rng(0).uniform(0, 12, (len(lattice), 3))
    assert structure.q6(gas, box, 1.3)[0] < 0.03
    assert structure.lattice_memory(gas, lattice, 1.0) == pytest.approx(4 / 3 * math.pi / 64, abs=0.02)
    r, g = structure.rdf(gas, box, 1.0)
    assert np.all(g >= 0) and np.mean(g[10:]) == pytest.approx(1.0, abs=0.05)


def test_liquid_structure_quick_the_calibrated_water_melts_its_start_lattice(tmp_path):
    """A periodic cube of the calibrated water at 0.5 mm, 1000 steps from a jittered lattice:
    the order of the start is gone (measured: Q6 0.34 -> 0.031, lattice memory 1 -> 0.05) and
    g(r) peaks near one spacing."""
    rep = validation.run("liquid-structure", tmp_path, quick=True, plot=False)
    r = rep["runs"][0]
    assert r["status"] == "ran" and r["steps"] == 1000 and r["fluid_particles"] == 12 ** 3
    assert r["history"]["q6"][0] > 0.3 and r["history"]["lattice_memory"][0] == 1.0
    assert r["q6"] < 0.1 and r["lattice_memory"] < 0.2 and rep["pass"]
    assert 0.9 < r["rdf_peak_r_over_dx"] < 1.3 and r["rdf_peak"] > 1


def test_resumable_run_missing_runs_only_what_the_partial_file_lacks(tmp_path, capsys):
    from fracsph.validation import report

    calls = []

    def run(k):
        calls.append(k)
        return {"k": k, "status": "ran"}

    first = report.Resumable(str(tmp_path), "demo", lambda r: r["k"])
    first.run_missing([(1,), (2,)], lambda item: item[0], run, lambda k: f"k = {k}", lambda r: "done")
    again = report.Resumable(str(tmp_path), "demo", lambda r: r["k"])     # a later session, same DIR
    rows = again.run_missing([(1,), (2,), (3,)], lambda item: item[0], run, lambda k: f"k = {k}", lambda r: "done")
    assert calls == [1, 2, 3] and [r["k"] for r in rows] == [1, 2, 3]
    assert "fracsph validate demo: k = 3: done" in capsys.readouterr().out
    again.finish()
    assert not (tmp_path / "demo.partial.json").exists()


def test_capillary_wave_quick_fits_a_damped_cosine_to_the_surface_amplitude(tmp_path):
    """A standing wave of 20 spacings on a 10-spacing film at 0.5 mm for two periods of theory:
    the amplitude starts at the imposed 1 dx and falls, and the fit and the theory are in the
    row (measured in the quick run: strongly overdamped, decay 24 x 2 nu k^2)."""
    from fracsph.validation import capillary

    rep = validation.run("capillary-wave", tmp_path, quick=True, plot=False)
    r = rep["runs"][0]
    assert r["status"] == "ran" and r["wavelength_dx"] == 20
    a = r["history"]["amplitude_dx"]
    assert a[0] == pytest.approx(1.0, abs=0.15) and abs(a[-1]) < a[0]
    omega, gamma = capillary.theory(r["sigma_n_m"], 930.0, 1e-3, r["k_per_m"], 10 * 5e-4)
    assert r["omega_theory"] == pytest.approx(omega) and r["gamma_viscous"] == pytest.approx(gamma)
    assert r["fit_rms_dx"] < 0.5 and r["gamma_ratio"] > 0
