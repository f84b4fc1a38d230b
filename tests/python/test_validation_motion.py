"""The quick runs of the validation cases in motion (channel flows, a sliding drop, a collapsing
column, an impact, a capillary wave, the liquid's structure), through the same code as the full
study."""
import json
import math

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


def test_capillary_wave_quick_fits_a_damped_sine_to_the_imposed_mode_and_its_gravity_control(tmp_path):
    """A standing wave of 20 spacings on a 10-spacing film at 0.5 mm for two periods of theory,
    started flat with the linear mode's velocity, less an un-kicked twin of the same film: the
    twin is the same film to the bit at the kick (the wave starts at exactly 0), the wave rises to
    the order of the imposed 0.5 dx and the fit follows it; the control (no pair force, gravity)
    runs the same wave against omega^2 = g k tanh(k d) (measured in the quick run: restoring
    frequency 1.1 / 1.0 of theory, decay about 40 / 7 x 2 nu k^2)."""
    from fracsph.validation import capillary

    rep = validation.run("capillary-wave", tmp_path, quick=True, plot=False)
    assert [r["restoring"] for r in rep["runs"]] == [capillary.CAPILLARY, capillary.GRAVITY_CONTROL]
    wave, control = rep["runs"]
    for r in rep["runs"]:
        h = r["history"]
        a = np.array(h["amplitude_dx"])
        assert r["status"] == "ran" and len(a) >= capillary.MIN_FIT_SAMPLES
        assert a[0] == 0.0 and h["kicked_dx"][0] == h["twin_dx"][0] == pytest.approx(r["amplitude_start_dx"])
        assert np.allclose(a, np.array(h["kicked_dx"]) - np.array(h["twin_dx"]))
        assert 0.2 < np.max(np.abs(a)) < 1.0 and r["fit_rms_dx"] < 0.15 * np.max(np.abs(a))
        assert 0.5 < r["omega0_ratio"] < 1.5 and r["omega0_ratio"] >= r["omega_ratio"]
        assert r["omega0_ratio"] == pytest.approx(math.hypot(r["omega_fit"], r["gamma_fit"]) / r["omega_theory"])
    omega, gamma = capillary.theory(wave["sigma_n_m"], 930.0, 1e-3, wave["k_per_m"], 10 * 5e-4)
    assert wave["omega_theory"] == pytest.approx(omega) and wave["gamma_viscous"] == pytest.approx(gamma)
    assert control["sigma_n_m"] == 0.0 and control["omega_theory"] == pytest.approx(
        math.sqrt(9.81 * control["k_per_m"] * math.tanh(control["k_per_m"] * 10 * 5e-4)))


def test_capillary_wave_keeps_a_wave_and_its_control_apart_when_it_resumes(tmp_path):
    """The full case keys its finished runs by restoring too: a second call in the same folder,
    after a stop, reruns nothing that finished and runs what did not (stand-in runs)."""
    from fracsph.validation import capillary

    calls = []

    def stand_in(dx, lam, depth, amp, periods, cal, restoring):
        calls.append((dx, cal, restoring))
        if len(calls) == 3 and stop["now"]:
            raise KeyboardInterrupt
        return {"dx": dx, "wavelength_dx": lam, "calibration": cal, "restoring": restoring, "status": "ran",
                "omega_fit": 1.0, "omega_ratio": 1.0, "omega0_ratio": 1.0, "gamma_fit": 1.0, "gamma_ratio": 1.0,
                "fit_rms_dx": 0.0, "amplitude_start_dx": 0.0, "steps": 1, "wall_s": 0.0, "fluid_particles": 1}

    stop = {"now": True}
    with pytest.raises(KeyboardInterrupt):
        capillary.capillary_wave(tmp_path, plot=False, run=stand_in)
    first = list(calls)
    stop["now"] = False
    rep = capillary.capillary_wave(tmp_path, plot=False, run=stand_in)
    expected = len(capillary.RUNS) * 2 + len(capillary.CANDIDATES)
    assert len(rep["runs"]) == expected and len(calls) == expected + 1
    assert calls[len(first):] == first[2:] + calls[len(first) + 1:]  # the stopped one again, then the rest
    assert {(r["dx"], r["restoring"]) for r in rep["runs"]} >= {(capillary.RUNS[0][0], capillary.CAPILLARY),
                                                                (capillary.RUNS[0][0], capillary.GRAVITY_CONTROL)}


def test_the_capillary_waves_start_is_the_linear_mode_and_its_amplitude_the_mass_moment():
    """The imposed velocity is divergence-free with no flow through the bottom, and the mass
    moment gives back the cos(k x) amplitude of a film whose surface is d + A cos(k x)."""
    from fracsph.validation import capillary

    k, depth, amplitude, omega = 2 * math.pi / 0.01, 0.005, 2e-4, 100.0
    p = np.random.default_rng(0).uniform((0, 0, 1e-5), (0.01, 0.004, depth), (200000, 3))
    v = capillary.mode_velocity(p, amplitude, omega, k, depth)
    eps = 1e-7
    divergence = sum((capillary.mode_velocity(p + eps * e, amplitude, omega, k, depth)[:, a]
                      - capillary.mode_velocity(p - eps * e, amplitude, omega, k, depth)[:, a]) / (2 * eps)
                     for a, e in ((0, np.array([1.0, 0, 0])), (2, np.array([0, 0, 1.0]))))
    scale = amplitude * omega * k * math.cosh(k * depth) / math.sinh(k * depth)
    assert np.max(np.abs(v)) > 0.5 * amplitude * omega and np.allclose(divergence, 0.0, atol=1e-6 * scale)
    assert np.allclose(capillary.mode_velocity(p * [1, 1, 0], amplitude, omega, k, depth)[:, 2], 0.0)
    # The surface rises at amplitude * omega * cos(k x) at t = 0.
    top = np.column_stack([np.linspace(0, 0.01, 50), np.zeros(50), np.full(50, depth)])
    w_top = capillary.mode_velocity(top, amplitude, omega, k, depth)[:, 2]
    assert np.allclose(w_top, amplitude * omega * np.cos(k * top[:, 0]))
    fine = geometry.lattice_block((0, 0, 0), (0.01, 2e-5, depth + amplitude), 2e-5)
    film = fine[fine[:, 2] < depth]
    wavy = fine[fine[:, 2] < depth + amplitude * np.cos(k * fine[:, 0])]
    assert abs(capillary.surface_amplitude(film, np.ones(len(film)), k)) < 0.01 * amplitude
    assert capillary.surface_amplitude(wavy, np.ones(len(wavy)), k) == pytest.approx(amplitude, rel=0.03)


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


def test_shear_wave_fit_tells_a_newtonian_liquid_from_a_kelvin_voigt_solid():
    """A wave that only decays gives nu_eff = gamma / k^2 and no modulus; one that rings gives
    the Kelvin-Voigt nu_eff = 2 gamma / k^2 and G = rho (omega^2 + gamma^2) / k^2 (the fit
    returns the parameters it was made from); noise near zero is not a sign change."""
    from fracsph.validation import rheology

    k, rho, nu = 785.0, 930.0, 1.0e-6
    t = np.linspace(0.0, 0.75, 400)
    liquid = rheology.fit_wave(t, np.exp(-nu * k * k * t), nu, k, rho)
    assert liquid["crossings"] == 0 and liquid["fit"] == "exponential" and liquid["shear_modulus_pa"] == 0.0
    assert liquid["nu_ratio"] == pytest.approx(1.0, rel=1e-6)
    # The mode of a Kelvin-Voigt solid (rho u'' = -G k^2 u - rho nu_eff k^2 u', its velocity
    # v = u' started at 1 with u = 0), integrated numerically rather than written from the fit's
    # formula: the fit must give back G and nu_eff.
    from scipy.integrate import solve_ivp

    modulus, nu_eff = 12.0, 3.0e-5
    ode = solve_ivp(lambda _, y: [y[1], -modulus * k * k / rho * y[0] - nu_eff * k * k * y[1]], (0.0, 0.75),
                    [0.0, 1.0], t_eval=t, rtol=1e-10, atol=1e-12)
    solid = rheology.fit_wave(t, ode.y[1], nu, k, rho)
    assert solid["crossings"] > 2 and solid["fit"] == "damped cosine"
    assert solid["nu_eff"] == pytest.approx(nu_eff, rel=1e-3)
    assert solid["shear_modulus_pa"] == pytest.approx(modulus, rel=1e-3)
    assert rheology.crossings(np.array([1.0, 0.5, 0.01, -0.01, 0.02, 0.3]), 0.05) == 0
    few = rheology.fit_wave(t[:3], np.ones(3), nu, k, rho)
    assert few["fit"] == "too few samples" and math.isnan(few["nu_ratio"]) and few["shear_modulus_pa"] == 0.0


def test_shear_wave_quick_imposes_the_wave_and_measures_it(tmp_path):
    """A fresh 10^3 cube of the calibrated water at 0.5 mm, 300 steps of the wave: the mode
    starts at U, the row carries the fit and the jostling. (Measured: the fresh water rings,
    nu_eff 54 nu and G 7 Pa: the full case's finding.)"""
    rep = validation.run("shear-wave", tmp_path, quick=True, plot=False)
    r = rep["runs"][0]
    assert r["status"] == "ran" and r["fluid_particles"] == 10 ** 3 and r["steps"] == 600
    assert r["history"]["amplitude"][0] == pytest.approx(1.0, abs=0.05)
    assert abs(r["history"]["amplitude"][-1]) < r["history"]["amplitude"][0]
    assert r["fit"] in ("exponential", "damped cosine") and math.isfinite(r["nu_ratio"]) and r["nu_ratio"] > 0
    assert r["jostling_over_u"] > 0 and r["rest_vrms_m_s"] == 0.0    # fresh: the quench ends at rest


def test_shear_wave_names_a_model_of_numbers_and_words():
    from fracsph.validation import rheology

    assert rheology.model_name({}) == "calibrated"
    assert rheology.model_name({"pair_force": "literal", "c0": 5.0}) == "c0=5, pair_force=literal"
