"""fracsph experiment fracture-intersection --quick: the report a script can read, and its pictures."""
import json

import pytest

import fracsph
from fracsph import cli


def test_quick_fracture_intersection_writes_its_report_and_pictures(tmp_path):
    rc = cli.main(["experiment", "fracture-intersection", "--out", str(tmp_path), "--quick", "--seed", "3"])
    assert rc == 0
    rep = json.load(open(tmp_path / "fracture-intersection.json"))
    assert rep["pass"] and rep["core_build"]
    (run,) = rep["runs"]
    for key in ("flow_rate_ml_min", "dx", "seed", "ranks", "simulated_s", "wall_s", "particle_mass_kg",
                "injected_mass_kg", "outflow_mass_kg", "fracture_mass_kg", "mass_balance_error_kg", "first_arrival_s",
                "bypass_ratio", "mode", "trails", "outflow", "max_mach"):
        assert key in run, key
    assert run["seed"] == 3 and run["ranks"] == 1
    assert 0 < run["max_mach"] < 1.0           # the Mach watch ran; the guard (1.0) did not stop it
    assert run["simulated_s"] == pytest.approx(0.3)
    assert run["injected_mass_kg"] > 0 and abs(run["mass_balance_error_kg"]) < run["particle_mass_kg"]
    assert run["mode"] in ("droplet", "mixed", "rivulet")
    assert run["outflow"][0][0] == 0.0 and len(run["outflow"]) > 3
    assert (tmp_path / "fracture-intersection.png").exists()
    assert (tmp_path / "fracture-intersection-end.png").exists()
    # The bodies followed over the frames and the run's summary; the movie of the front view.
    summary = run["flow_summary"]
    assert summary["frames"] == len(run["mode_history"]) > 3
    assert sum(summary["mode_time_s"].values()) == pytest.approx(run["simulated_s"], rel=1e-6)
    assert isinstance(run["droplets"], list) and len(run["droplets"]) <= summary["tracks"] >= 1
    everything = json.load(open(tmp_path / summary["all_tracks_file"]))
    assert len(everything["tracks"]) == summary["tracks"]
    assert all(d["volume_ml"] is None or d["volume_ml"] > 0 for d in run["droplets"])
    from PIL import Image

    with Image.open(tmp_path / "fracture-intersection.gif") as gif:
        assert gif.n_frames == len(run["mode_history"])


def test_the_grill_reaches_the_scene_and_names_the_run(tmp_path):
    rc = cli.main(["experiment", "fracture-intersection", "--out", str(tmp_path), "--quick", "--no-plot", "--grill",
                   "--t-end", "0.05"])
    assert rc == 0
    (run,) = json.load(open(tmp_path / "fracture-intersection.json"))["runs"]
    assert run["grill"]["coating"] == "water-grill" and run["grill"]["wall_particles"] > 0
    assert 0 < run["grill"]["s_sf_N"] < 0.5 * fracsph.calibrated("water-pmma", dx=run["dx"])["s_sf"]
    assert list(tmp_path.glob("run-*-grill/frames"))


def test_a_candidate_model_reaches_the_engine_and_is_named_in_the_row(tmp_path):
    import glob

    import h5py

    rc = cli.main(["experiment", "fracture-intersection", "--out", str(tmp_path), "--quick", "--no-plot",
                   "--physics", "wall_viscosity=0.1", "--physics", "contact_line_friction=0.5"])
    assert rc == 0
    (run,) = json.load(open(tmp_path / "fracture-intersection.json"))["runs"]
    assert run["physics_overrides"] == {"wall_viscosity": 0.1, "contact_line_friction": 0.5}
    (frames,) = glob.glob(str(tmp_path / "run-*-contact_line_friction0.5-wall_viscosity0.1" / "frames"))
    with h5py.File(sorted(glob.glob(frames + "/frame_*.h5"))[-1], "r") as f:
        case = json.loads(f.attrs["case"])["physics"]
        assert case["wall_viscosity"] == 0.1 and case["contact_line_friction"] == 0.5


@pytest.mark.parametrize("bad, named", [("wall_viscosity", "physics"), ("colour=1", "physics"), ("dx=1e-3", "--dx"),
                                        ("contact_line_friction=lots", "physics.contact_line_friction"),
                                        ("contact_line_friction=-1", "physics.contact_line_friction")])
def test_a_bad_candidate_model_is_refused_before_anything_runs(tmp_path, capsys, bad, named):
    assert cli.main(["experiment", "fracture-intersection", "--out", str(tmp_path), "--quick", "--physics", bad]) == 2
    assert named in capsys.readouterr().err
    assert not list(tmp_path.glob("run-*/frames/*.h5"))


def test_the_fracture_depth_reaches_the_scene_and_names_the_run(tmp_path, capsys):
    """--fracture-depth sets how far the horizontal fracture reaches (the row and the folder say
    so); a depth that is not a whole number of spacings is refused, naming it, before a frame."""
    rc = cli.main(["experiment", "fracture-intersection", "--out", str(tmp_path / "ok"), "--quick", "--no-plot",
                   "--fracture-depth", "0.004", "--t-end", "0.05"])
    assert rc == 0
    (run,) = json.load(open(tmp_path / "ok" / "fracture-intersection.json"))["runs"]
    assert run["fracture_depth_m"] == pytest.approx(0.004)
    assert list((tmp_path / "ok").glob("run-*-depth0.004/frames"))
    assert cli.main(["experiment", "fracture-intersection", "--out", str(tmp_path / "bad"), "--quick",
                     "--fracture-depth", "0.00123"]) == 2
    assert "fracture_depth" in capsys.readouterr().err
    assert not list((tmp_path / "bad").glob("run-*/frames/*.h5"))


def test_a_quick_ensemble_gives_each_flow_rate_its_members_and_their_spread(tmp_path):
    """--flow-rate Q1,Q2 --ensemble 2: two seeded members per rate, each with the inlet's noise
    (so they differ), the bypass ratio and the first arrival per rate as mean, std and n at the
    report's top level, the laboratory comparison and the Fig. 8 events; a single run's report
    holds the same figures with n = 1."""
    rc = cli.main(["experiment", "fracture-intersection", "--out", str(tmp_path / "e"), "--quick", "--no-plot",
                   "--flow-rate", "2,4.5", "--ensemble", "2", "--t-end", "0.1"])
    rep = json.load(open(tmp_path / "e" / "fracture-intersection.json"))
    assert rc == (0 if rep["pass"] else 4) and rep["quick"]
    assert [(r["flow_rate_ml_min"], r["seed"]) for r in rep["runs"]] == [(2.0, 0), (2.0, 1), (4.5, 0), (4.5, 1)]
    assert all(r["rate_noise"] == 0.05 and r["position_jitter_dx"] == 0.1 for r in rep["runs"])
    a, b = rep["runs"][:2]
    assert a["injected_mass_kg"] != b["injected_mass_kg"] or a["steps"] != b["steps"]     # the seeds differ
    assert set(rep["bypass_ratio"]) == set(rep["first_arrival_s"]) == {"2", "4.5"}
    for q in ("2", "4.5"):
        ratios = [r["bypass_ratio"] for r in rep["runs"] if f"{r['flow_rate_ml_min']:g}" == q]
        assert rep["bypass_ratio"][q]["n"] == 2
        assert rep["bypass_ratio"][q]["mean"] == pytest.approx(sum(ratios) / 2)
        assert rep["first_arrival_s"][q]["runs"] == 2
    assert set(rep["comparison"]) == {"bypass_falls_with_flow_rate", "bypass_zero_from_3_ml_min",
                                      "first_arrival_at_2_ml_min"}
    assert rep["comparison"]["first_arrival_at_2_ml_min"]["met"] is None      # a 1 cm block is not the lab's 20 cm
    assert isinstance(rep["fig8_events"], list)
    assert all("returned_fluid" in r for r in rep["runs"])
    one = cli.main(["experiment", "fracture-intersection", "--out", str(tmp_path / "one"), "--quick", "--no-plot",
                    "--t-end", "0.05"])
    assert one == 0
    single = json.load(open(tmp_path / "one" / "fracture-intersection.json"))
    assert single["bypass_ratio"]["3"]["n"] == 1 and single["bypass_ratio"]["3"]["std"] is None
    assert single["runs"][0]["rate_noise"] == 0.0          # the main job's inlet is steady


@pytest.mark.parametrize("args, named", [(["--ensemble", "1"], "ensemble"), (["--ensemble", "3", "--seed", "2"], "seed"),
                                         (["--flow-rate", "fast"], "--flow-rate"), (["--flow-rate", "2,-1"], "--flow-rate"),
                                         (["--flow-rate", "0"], "--flow-rate")])
def test_a_bad_ensemble_is_refused_before_anything_runs(tmp_path, capsys, args, named):
    assert cli.main(["experiment", "fracture-intersection", "--out", str(tmp_path), "--quick", *args]) == 2
    assert named in capsys.readouterr().err
    assert not list(tmp_path.glob("run-*/frames/*.h5"))


def test_flow_modes_takes_no_ensemble(tmp_path, capsys):
    assert cli.main(["experiment", "flow-modes", "--out", str(tmp_path), "--quick", "--ensemble", "2"]) == 2
    assert "--ensemble" in capsys.readouterr().err


def test_quick_fifteen_inlets_runs_both_inlet_kinds_and_judges_the_laboratory_s_ordering(tmp_path):
    """fifteen-inlets --quick: the point-wise strip of tubes and the sponge at the same total rate,
    the fracture closed; per kind the first arrival, the fracture's fill time, the time to steady
    state and the trails at the report's top level, and the four orderings of the laboratory."""
    rc = cli.main(["experiment", "fifteen-inlets", "--out", str(tmp_path), "--quick", "--no-plot", "--t-end", "0.1"])
    rep = json.load(open(tmp_path / "fifteen-inlets.json"))
    assert rc == (0 if rep["pass"] else 4)
    kinds = [r["inlet_kind"] for r in rep["runs"]]
    assert kinds == ["point-wise", "diffuse"]
    point, diffuse = rep["runs"]
    assert point["tubes"] == 2 and point["inlet"] == "tubes" and diffuse["inlet"] == "diffuse"
    assert point["injected_mass_kg"] == pytest.approx(diffuse["injected_mass_kg"], rel=0.05)   # the same total rate
    # Face to the back wall's surface, 3 wall layers before the 5 mm cut.
    assert point["fracture_capacity_kg"] == pytest.approx((0.005 - 3 * 5e-4) * 0.027 * 2.5e-3 * 930.0, rel=1e-6)
    for key in ("first_arrival_s", "fracture_fill_s", "steady_state_s", "trails"):
        assert set(rep[key]) == {"point-wise", "diffuse"}, key
    assert set(rep["comparison"]) == {"point_wise_arrives_first", "diffuse_fills_the_fracture_faster",
                                      "diffuse_reaches_steady_state_sooner", "point_wise_forms_more_trails"}
    assert len(point["fracture_mass_history"]) == len(point["mode_history"])
    assert cli.main(["experiment", "fifteen-inlets", "--out", str(tmp_path), "--quick", "--flow-rate", "2,3"]) == 2
    assert cli.main(["experiment", "fifteen-inlets", "--out", str(tmp_path), "--quick", "--ensemble", "2",
                     "--seed", "1"]) == 2


def test_the_fill_and_steady_state_times_read_the_series():
    from fracsph import flowmodes as fi

    assert fi.fill_time([[0.0, 0.0], [1.0, 0.5], [2.0, 0.95]], 1.0) == 2.0
    assert fi.fill_time([[0.0, 0.0], [1.0, 0.5]], 1.0) is None and fi.fill_time([[1.0, 9.0]], None) is None
    t = [0.1 * k for k in range(60)]
    fed = [1.0 * x for x in t]                                # 1 kg/s in
    out = [0.0 if x < 2.0 else 1.0 * (x - 2.0) for x in t]    # nothing out until 2 s, then all of it
    scale = {"time_s": t, "outflow_kg": out, "injected_kg": fed}
    # All of the inflow from 2 s: steady from 2 s, to the definition's resolution (0.1 of the window).
    assert fi.steady_state_time(scale) == pytest.approx(2.0, abs=0.1 + 1e-9)
    assert fi.steady_state_time({**scale, "outflow_kg": [0.5 * x for x in out]}) is None
    # A burst of 1 kg at 1 s, then nothing until 3 s: the burst's window does not make it steady.
    burst = [0.0 if x < 1.0 else (1.0 if x < 3.0 else 1.0 + (x - 3.0)) for x in t]
    assert fi.steady_state_time({**scale, "outflow_kg": burst}) == pytest.approx(3.0, abs=0.1 + 1e-9)


def test_unknown_experiment_is_refused(tmp_path, capsys):
    assert cli.main(["experiment", "fifteen-tubes", "--out", str(tmp_path)]) == 2
    assert "fracture-intersection" in capsys.readouterr().err


def test_the_fracture_benchmark_reports_every_phase(tmp_path):
    """A smoke run of fracsph bench fracture: its phases, inlets and analysis included, add up to
    the wall time (timings are never asserted)."""
    out = tmp_path / "bench.json"
    assert cli.main(["bench", "fracture", "--steps", "40", "--threads", "1", "--json", str(out)]) == 0
    row = json.load(open(out))
    assert {"inlets", "ledger", "flow-mode analysis", "neighbors", "cohesion"} <= set(row["phase_fraction"])
    assert sum(row["phase_fraction"].values()) == pytest.approx(1.0, abs=0.05)
    assert row["fluid_particle_steps_per_s"] >= 0 and row["steps"] == 40


def test_quick_flow_modes_finds_droplets_at_low_and_a_rivulet_at_high_flow_rates(tmp_path):
    """fracsph experiment flow-modes --quick: a 1 cm plate, 1.5 and 4.5 mL/min for 0.3 s. The low
    rate drips (a drop still at the tube), the high one runs down as a thread, so the transition
    is the high rate; the regimes' picture and the mode plot are written; a second call in the
    same folder resumes nothing (the quick run keeps no partial file) and the full case's
    bad options are refused."""
    rc = cli.main(["experiment", "flow-modes", "--out", str(tmp_path), "--quick"])
    assert rc == 0
    rep = json.load(open(tmp_path / "flow-modes.json"))
    assert rep["pass"] and rep["core_build"] and rep["laboratory"]["transition_ml_min"] == 3.0
    low, high = sorted(rep["runs"], key=lambda r: r["flow_rate_ml_min"])
    assert (low["flow_rate_ml_min"], high["flow_rate_ml_min"]) == (1.5, 4.5)
    assert low["mode"] == "droplet" and not low["rivulet_at_end"]
    assert high["mode"] == "rivulet" and high["rivulet_at_end"]
    assert 1.5e-3 <= high["rivulet_width_m"] <= 6e-3           # about the tube's 1.5 mm bore, wetted wider
    assert rep["transition_ml_min"] == {"0.0005": 4.5}
    for r in rep["runs"]:
        assert sum(r["mode_time_s"].values()) == pytest.approx(r["simulated_s"], rel=1e-6)
        assert r["mode_history"][-1][1] == r["mode"]
    assert (tmp_path / "flow-modes-regimes.png").exists() and (tmp_path / "flow-modes.png").exists()
    assert not (tmp_path / "flow-modes.partial.json").exists()
    assert cli.main(["experiment", "flow-modes", "--out", str(tmp_path / "bad"), "--quick", "--grill"]) == 2
