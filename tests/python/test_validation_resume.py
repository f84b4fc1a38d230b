"""A long case stopped part-way keeps its finished runs (report.Resumable) and, run again in the
same folder, runs only the rest. The runners are stand-ins passed as the cases' parameters: this
is the bookkeeping, not the physics."""
import json
import os

import pytest

import fracsph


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


def test_resumable_starts_over_when_the_partial_file_is_of_another_setup(tmp_path, capsys):
    """A partial file written by another setup of the case (an older version of its method) is
    not resumed; one of the same setup is, and the file keeps the setup."""
    from fracsph.validation import report

    calls = []

    def run(k):
        calls.append(k)
        return {"k": k, "status": "ran"}

    def session(setup):
        kept = report.Resumable(str(tmp_path), "demo", lambda r: r["k"], setup=setup)
        return kept.run_missing([(1,), (2,)], lambda item: item[0], run, lambda k: f"k = {k}", lambda r: "done")

    session({"start": "lattice", "amplitude": 2.0})
    assert json.loads((tmp_path / "demo.partial.json").read_text())["setup"] == {"start": "lattice", "amplitude": 2.0}
    session({"start": "lattice", "amplitude": 2.0})       # the same setup: nothing runs again
    assert calls == [1, 2]
    session({"start": "flat", "amplitude": 1.0})          # another setup: everything runs again
    assert calls == [1, 2, 1, 2]
    assert "made by another setup of the case: starting over" in capsys.readouterr().out


def test_static_drop_resumes_from_its_partial_file(tmp_path):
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

    rows = (("literal_core", 1.0), ("repulsive_core", 1.0))
    with pytest.raises(KeyboardInterrupt):
        drops.static_drop(str(tmp_path), plot=False, rows=rows, run=fake)
    assert len(json.load(open(tmp_path / "static-drop.partial.json"))["runs"]) == 2
    assert not (tmp_path / "static-drop.json").exists()
    fake.resumed = True
    calls.clear()
    rep = drops.static_drop(str(tmp_path), plot=False, rows=rows, run=fake)
    assert len(calls) == 2 * len(drops.RADIUS_CELLS) - 2
    assert len(rep["runs"]) == 2 * len(drops.RADIUS_CELLS) and rep["pass"]
    assert (tmp_path / "static-drop.json").exists() and not (tmp_path / "static-drop.partial.json").exists()


def test_sessile_resumes_only_drops_of_the_same_calibration(tmp_path):
    """sessile keeps finished drops in sessile.partial.json; a second run in the same folder runs
    only the drops not there, and not a drop whose calibration changed since. (Stand-in drops:
    the bookkeeping, not the physics.)"""
    from fracsph.materials import calibrated
    from fracsph.measurements.sessile_drops import drop_identity
    from fracsph.validation import sessile

    calls, dirs = [], {}

    def fake(volume_ml, dx, ring_time, damp_time, free_steps, table, work_dir, symmetry, name):
        calls.append(volume_ml)
        dirs.setdefault(volume_ml, set()).add(work_dir)
        if len(calls) == 2 and not getattr(fake, "resumed", False):
            raise KeyboardInterrupt              # the session ends during the second drop
        e = sessile.calibration_entry(name, dx=dx)
        identity = drop_identity(volume_ml, dx, calibrated(name, dx=dx), e["theta_measured"], "young-laplace",
                                 ring_time, damp_time, free_steps, symmetry)
        return {"status": "ran", "theta_calibrated_deg": e["theta_measured"],
                "height_m": 1e-3, "height_reference_m": 1e-3, "error_rel": 0.0, "theta_apparent_deg": 65.0,
                "fluid_particles": 1, "particles": 1, "steps": 1, "wall_s": 0.0, "nn_p01_dx": 0.9, **identity}

    vols = (0.005, 0.01, 0.02)
    with pytest.raises(KeyboardInterrupt):
        sessile.sessile(str(tmp_path), plot=False, volumes=vols, resolutions=(5e-4,), run=fake)
    kept = json.load(open(tmp_path / "sessile.partial.json"))["runs"]
    assert [r["volume_ml"] for r in kept] == [0.005]
    fake.resumed = True
    calls.clear()
    rep = sessile.sessile(str(tmp_path), plot=False, volumes=vols, resolutions=(5e-4,), run=fake)
    assert calls == [0.01, 0.02] and [r["volume_ml"] for r in rep["runs"]] == list(vols)
    # Each drop checkpoints into its own folder, and the drop cut short continues in the same one.
    assert all(len(d) == 1 for d in dirs.values()) and len({next(iter(d)) for d in dirs.values()}) == len(vols)
    assert all(os.path.dirname(next(iter(d))) == str(tmp_path / "drops") for d in dirs.values())
    assert not (tmp_path / "sessile.partial.json").exists()
    # A drop kept from another calibration (another s_sf) is run again.
    s_sf = kept[0]["s_sf"]
    kept[0]["s_sf"] *= 1.1
    with open(tmp_path / "sessile.partial.json", "w") as f:
        json.dump({"case": "sessile", "partial": True, "runs": kept}, f)
    calls.clear()
    sessile.sessile(str(tmp_path), plot=False, volumes=vols, resolutions=(5e-4,), run=fake)
    assert calls == list(vols)
    # So is one of a model with the same s_ff and s_sf and another key (a candidate's shifting).
    kept[0]["s_sf"] = s_sf
    kept[0]["model"] += ", particle_shifting=0.5"
    with open(tmp_path / "sessile.partial.json", "w") as f:
        json.dump({"case": "sessile", "partial": True, "runs": kept}, f)
    calls.clear()
    sessile.sessile(str(tmp_path), plot=False, volumes=vols, resolutions=(5e-4,), run=fake)
    assert calls == list(vols)


def test_laplace_judges_the_calibrated_set_and_reports_the_paper_sets(tmp_path):
    """The calibrated set's physics is the stored calibration as it is (no s_sf: no wall); an
    unknown set names the allowed ones; the pass is the calibrated set's agreement, with the paper
    sets' reported beside it. (The drops and films are stand-ins: this is the bookkeeping.)"""
    from fracsph.materials import calibrated
    from fracsph.measurements import films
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

    rep = laplace.laplace(tmp_path, plot=False, run_drop=fake_drop, run_film=fake_film)
    assert rep["judged_sets"] == ["water-pmma 0.5 mm"]
    assert rep["paper_sets_within_bar"] == {"low-res": False, "high-res": True}
    assert rep["pass"] is True                       # 2.1 % on the calibrated set
    flat["water-pmma 0.5 mm"] = 0.0750               # 7.1 %: fails
    assert laplace.laplace(tmp_path, plot=False, run_drop=fake_drop, run_film=fake_film)["pass"] is False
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

    with pytest.raises(Stopped):
        laplace.laplace(tmp_path, plot=False, run_drop=counted_drop, run_film=fake_film)
    stop_at[0] = None
    assert len(json.load(open(tmp_path / "laplace.partial.json"))["runs"]) == 2 + 5     # two films, five drops
    calls.clear()
    rep = laplace.laplace(tmp_path, plot=False, run_drop=counted_drop, run_film=fake_film)
    assert calls == [("high-res", 12), ("high-res", 16), ("high-res", 20), ("water-pmma 0.5 mm", 8),
                     ("water-pmma 0.5 mm", 12), ("water-pmma 0.5 mm", 16), ("water-pmma 0.5 mm", 20)]
    assert len(rep["runs"]) == 12 and not (tmp_path / "laplace.partial.json").exists()


def test_hydrostatic_calibrated_arrangements_continue_after_a_stop(tmp_path):
    """hydrostatic() keeps each finished calibrated column (DIR/hydrostatic.partial.json): stopped
    during the second arrangement, it runs only that one again, then reports both, judged by
    their mean, and removes the partial file. A small column (16 layers at 0.25 mm, 6 spacings
    wide, 1000 steps): this is the bookkeeping; the calibrated column's physics is the test above."""
    import functools

    from fracsph.validation import hydrostatic

    small = dict(resolutions=(20,), steps=1000, cohesive_layers=16, seeds=(0, 1), calibrations=("water-pmma",))
    real, calls = functools.partial(hydrostatic.run_cohesive, width_cells=6), []

    def stopped_in_the_second(*a, **kw):
        calls.append(kw["seed"])
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*a, **kw)

    with pytest.raises(KeyboardInterrupt):
        hydrostatic.hydrostatic(tmp_path, plot=False, run_cohesive=stopped_in_the_second, **small)
    assert (tmp_path / "hydrostatic.partial.json").exists()
    calls.clear()

    def counted(*a, **kw):
        calls.append(kw["seed"])
        return real(*a, **kw)

    rep = hydrostatic.hydrostatic(tmp_path, plot=False, run_cohesive=counted, **small)
    assert calls == [1]
    (arr,) = rep["calibrated_model_arrangements"]
    assert arr["arrangements"] == 2 and arr["seeds"] == [0, 1] and arr["judged"]
    assert [r["seed"] for r in rep["calibrated_model_runs"]] == [0, 1]
    assert rep["calibrated_model_runs"][1]["jitter"] == hydrostatic.COHESIVE_JITTER
    assert rep["calibrated_model_bars_met"] == arr["bars_met"]
    assert arr["error_rel"] == pytest.approx(abs(sum(arr["errors_signed"]) / 2))
    assert not (tmp_path / "hydrostatic.partial.json").exists()
