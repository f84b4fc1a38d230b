"""The paper's Fig. 2: apex heights of sessile drops from 0.005 to 2 mL on a horizontal wall.

Each drop is fracsph.measurements.sessile_drops.run_drop (its docstring has the scene, the
Young-Laplace start and the apex height), with the calibrated parameters at its resolution
(fracsph.calibrated(CALIBRATION, dx=), made by `fracsph calibrate --sigma 0.07 --theta 65 --dx DX
--store water-pmma`), gravity 9.81 m/s^2, on SCHEDULE: fracsph.protocols.settle's 0.4 s at
water's viscosity, then 0.2 s while it rises to 0.05 Pa s (a drop damped from the start froze
wherever its contact line first pinned; ringing first, starts 30 deg apart end within 0.6 %), the
apex height averaged over the last FREE_STEPS.

The sweep runs each drop as a quarter (run_drop's symmetry="quarter"): the fluid and plate in
x, y > 0 with mirror planes at x = 0 and y = 0 (domain.symmetry_lower), whose images are the
other three quarters. The drop is axisymmetric, so nothing is lost but the modes that break the
symmetry, and the cost falls fourfold (the 2 mL drop at 0.25 mm: 31 701 fluid particles instead
of 126 837). symmetry="none" runs whole drops; both start from the same particles (the lattice
is half a spacing off the axis).

The reference is sessile_drop_heights.csv (fracsph.references.reference_table, shipped with the
package: the project's axisymmetric Young-Laplace reference heights at rho 930 kg/m^3, sigma 0.07
N/m), interpolated linearly in theta to the angle the calibration measured.
error_rel = |H - H_ref| / H_ref; the bar is 5 % for every drop at the finer resolution. The plot is
Fig. 2: height against volume with the puddle limit 2 lambda_c sin(theta / 2),
lambda_c = sqrt(sigma / (rho g)).
"""
from __future__ import annotations

import ctypes
import hashlib
import json
import multiprocessing
import os
import queue
import shutil
import signal
import threading

import numpy as np

from .. import get_threads, parallel, protocols, set_threads
from ..config import DEFAULT_H_OVER_DX
from ..errors import CaseError
from ..materials import calibrated
from ..materials import entry as calibration_entry
from ..measurements.sessile_drops import CALIBRATION, FREE_STEPS, drop_identity, drop_label, run_drop
from ..references import RHO_TABLE, SIGMA_TABLE, G, reference_height, reference_table, young_laplace_drop
from . import report

VOLUMES_ML = (0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0)
RESOLUTIONS = (5e-4, 2.5e-4)
BAR = 0.05
#: (ring_time [s], damp_time [s], free_steps) of the sweep's drops, and of the CI run (the
#: schedule's shape, not a settled drop).
SCHEDULE = (protocols.RING_TIME, protocols.DAMP_TIME, FREE_STEPS)
QUICK_SCHEDULE = (protocols.QUICK_RING_TIME, protocols.QUICK_DAMP_TIME, 200)

#: The key of a finished drop's row (report.Resumable): its drop_identity fields.
_resume_key = report.fields(*drop_identity(0, 0, {"s_ff": 0, "s_sf": 0}, 0, "", 0, 0, 0, ""))


def drop_dir(out_dir, key):
    """DIR/drops/<volume>ml-<dx>mm-<hash of the resume key>: one drop's frames and checkpoints.
    The hash keeps a drop of another calibration or schedule from continuing this one's. A
    folder named by the key without its last field, the model (the keys before it had none),
    is the same drop's: an unfinished drop of an earlier version continues there."""
    volume_ml, dx = key[0], key[1]

    def folder(k):
        return os.path.join(out_dir, "drops", f"{volume_ml:g}ml-{dx * 1e3:g}mm-"
                            + hashlib.sha1(repr(k).encode()).hexdigest()[:10])

    current, earlier = folder(key), folder(key[:-1])
    return earlier if not os.path.exists(current) and os.path.exists(earlier) else current


def _row_key(row):
    """A finished row's resume key; a row kept before drops recorded their model gets its
    calibration's (the rest of the key still tells a changed calibration: s_ff, s_sf)."""
    if "model" not in row and "s_ff" in row:
        kw = calibrated(row.get("calibration") or CALIBRATION, dx=row["dx"])
        row = {**row, "model": drop_identity(row["volume_ml"], row["dx"], kw, 0, "", 0, 0, 0, "")["model"]}
    return _resume_key(row)


def sessile(out_dir, quick=False, plot=True, volumes=VOLUMES_ML, resolutions=RESOLUTIONS, workers=1,
            symmetry="quarter", schedule=None, run=run_drop, calibration=CALIBRATION):
    """Every drop of `volumes` [mL] at every spacing of `resolutions` [m] of the stored
    calibration `calibration` (the shipped water-pmma by default), each settled on
    `schedule` (ring_time [s], damp_time [s], free_steps; default SCHEDULE, QUICK_SCHEDULE in the
    quick run) by `run` (sessile_drops.run_drop). The finished drops are kept in
    DIR/sessile.partial.json (report.Resumable): the 0.25 mm puddles take hours, and a later run
    in the same DIR runs only the drops not done with the same calibration and schedule. A drop
    in progress writes a checkpoint every sessile_drops.CHECKPOINT_EVERY steps into
    drop_dir(DIR, key) and continues from it (the frames stay there, for ParaView).

    `workers` > 1 runs the drops in that many processes, each with 1/workers of this process's
    threads, the costliest first (drop_cost) so that the 2 mL drop at 0.25 mm, half of the
    sweep, starts at once and the others fill the remaining workers (on two cores the sweep
    takes about as long as that drop). This process keeps the rows and writes the report. Not
    under mpirun: there each drop already runs on every rank.

    `symmetry` (run_drop): "quarter", the default, runs each drop as a quarter with two mirror
    planes, at a quarter of the cost; "none" runs whole drops."""
    if quick:
        volumes, resolutions = (0.05,), (5e-4,)
    if not (isinstance(workers, int) and not isinstance(workers, bool) and workers >= 1):
        raise CaseError(f"sessile: workers = {workers!r}", key="workers", value=repr(workers), allowed="an integer >= 1")
    if workers > 1 and parallel.launched_ranks() > 1:
        raise CaseError(f"sessile: workers = {workers} under mpirun with {parallel.launched_ranks()} ranks",
                        key="workers", value=str(workers), allowed="1 under mpirun (each drop runs on every rank)")
    table = reference_table()
    ring, damp, free = schedule or (QUICK_SCHEDULE if quick else SCHEDULE)
    kept = report.Resumable(out_dir, "sessile", _row_key, enabled=not quick)
    todo = []
    for dx in resolutions:
        kw, theta = calibrated(calibration, dx=dx), calibration_entry(calibration, dx=dx)["theta_measured"]
        for v in volumes:
            key = _resume_key(drop_identity(v, dx, kw, theta, "young-laplace", ring, damp, free, symmetry))
            if kept.get(key) is None:
                todo.append((v, dx, None if quick else drop_dir(out_dir, key)))

    def finished(v, dx, work, r):
        kept.add(r)
        if work is not None and r["status"] == "ran":      # its row is kept: the restart files are not needed
            shutil.rmtree(os.path.join(work, "checkpoints"), ignore_errors=True)
        report.progress("sessile", drop_label(v, dx), r, lambda r: (
            f"height {r['height_m'] * 1e3:.3f} mm (reference {r['height_reference_m'] * 1e3:.3f} mm at "
            f"{r['theta_calibrated_deg']:.1f} deg), error {r['error_rel']:.3f}, stands at "
            f"{r['theta_apparent_deg'] or float('nan'):.1f} deg, {r['fluid_particles']} fluid "
            f"particles{' (a quarter drop)' if r.get('symmetry') == 'quarter' else ''}, {r['steps']} steps, "
            f"{r['wall_s']:.0f} s"))

    drop_kw = {"ring_time": ring, "damp_time": damp, "free_steps": free, "symmetry": symmetry, "name": calibration}
    if workers == 1 or len(todo) <= 1:
        for v, dx, work in todo:
            finished(v, dx, work, run(v, dx, table=table, work_dir=work, **drop_kw))
    else:
        _run_in_workers(sorted(todo, key=lambda t: -drop_cost(t[0], t[1], ring + damp, symmetry, calibration)),
                        workers, drop_kw, finished, run)
    runs = sorted(kept.runs, key=lambda r: (-r["dx"], r["volume_ml"]))
    rep = write_report(out_dir, runs, quick=quick, plot=plot, table=table, calibration=calibration)
    kept.finish()
    return rep


def drop_cost(volume_ml, dx, schedule_time, symmetry="none", calibration=CALIBRATION):
    """A number proportional to a drop's cost in fluid particle-steps, to order the work
    (sessile's workers): particles V / dx^3 (a quarter of them for a quarter drop) times steps
    schedule_time c0 / h (the acoustic dt limit is a fixed fraction of h / c0). The 2 mL drop
    at 0.25 mm is about half of the sweep: every other drop together costs 1.02 times as much."""
    kw = calibrated(calibration, dx=dx)
    h = float(kw.get("h_over_dx", DEFAULT_H_OVER_DX)) * dx
    share = 0.25 if symmetry == "quarter" else 1.0
    return share * volume_ml * 1e-6 / dx ** 3 * schedule_time * float(kw.get("c0", 1.5)) / h


def _drop_in_worker(run, v, dx, work, drop_kw, threads, results):
    """One drop in a spawned process: its row, or the error it raised, goes to `results`. The
    process dies with its parent (Linux PR_SET_PDEATHSIG): a sweep killed by a batch system
    leaves no drop writing into DIR/drops behind it."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM))     # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):      # not Linux: the parent's terminate() still stops it
        pass
    set_threads(threads)
    try:
        results.put((v, dx, run(v, dx, work_dir=work, **drop_kw), None))
    except BaseException as err:            # a bug: run_drop turns guards and CaseErrors into rows
        results.put((v, dx, None, f"{type(err).__name__}: {err}"))


def _run_in_workers(todo, workers, drop_kw, finished, run=run_drop):
    """Runs the drops `todo` [(volume, dx, work_dir)] by `run` (picklable: a module's function, or
    a functools.partial of one) in `workers` spawned processes, in that order, with 1/workers of
    this process's threads each, and hands each row to finished(v, dx, work, row) here as it
    comes. One process per drop, spawned, not forked (a forked OpenMP runtime can hang in the
    child): a drop that raises or whose process dies (killed, out of memory) is named and the
    others go on; the error is raised at the end.
    Ctrl-C or SIGTERM here terminates every running drop at once (a SIGTERM sent to this
    process alone does not reach them); each continues from its last checkpoint when the sweep
    is run again.

    Why not concurrent.futures.ProcessPoolExecutor: a worker that dies abruptly breaks the whole
    pool, so the others would not go on (BrokenProcessPool fails every running and pending drop,
    and the pool ends their processes: measured, a killed worker took a running neighbour down
    with it), and before Python 3.14 it has no way to terminate running workers on SIGTERM."""
    workers = min(workers, len(todo))
    threads = max(1, get_threads() // workers)
    ctx = multiprocessing.get_context("spawn")
    results = ctx.Queue()
    waiting, running, failures = list(todo), {}, []

    def terminate(signum, frame):
        raise SystemExit(f"fracsph validate sessile: signal {signum}: the running drops are stopped")

    main_thread = threading.current_thread() is threading.main_thread()    # signal() works there only
    previous = signal.signal(signal.SIGTERM, terminate) if main_thread else None
    try:
        while waiting or running:
            while waiting and len(running) < workers:
                v, dx, work = waiting.pop(0)
                proc = ctx.Process(target=_drop_in_worker, args=(run, v, dx, work, drop_kw, threads, results), daemon=True)
                proc.start()
                running[(v, dx)] = (proc, work)
            try:
                v, dx, row, error = results.get(timeout=5.0)
            except queue.Empty:
                for key, (proc, work) in list(running.items()):
                    # Died without a word: killed, or out of memory (exit code 0: its row is queued).
                    if not proc.is_alive() and proc.exitcode != 0:
                        del running[key]
                        failures.append(f"{drop_label(*key)}: its process ended with "
                                        f"exit code {proc.exitcode} and no result")
                continue
            proc, work = running.pop((v, dx))
            proc.join()
            if error is not None:
                failures.append(f"{drop_label(v, dx)}: {error}")
            else:
                finished(v, dx, work, row)
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)
        for proc, _ in running.values():
            proc.terminate()
        for proc, _ in running.values():
            proc.join()
    if failures:
        raise RuntimeError("fracsph validate sessile: " + "; ".join(failures))


def write_report(out_dir, runs, quick=False, plot=True, table=None, calibration=CALIBRATION):
    """Writes DIR/sessile.json and .png for `runs` (rows of run_drop, any volumes and
    resolutions); the bar applies to the finest resolution among them. Returns the report."""
    table = table or reference_table()
    resolutions = sorted({r["dx"] for r in runs}, reverse=True)
    volumes = sorted({r["volume_ml"] for r in runs})
    finest = min(resolutions)
    fine = [r for r in runs if r["dx"] == finest]
    # A drop that ran at a coarser spacing but not at the finest is missing there (a merge of an
    # unfinished sweep): the bar is for every drop at the finest resolution.
    missing = sorted(set(volumes) - {r["volume_ml"] for r in fine})
    passed = bool(fine) and not missing and all(r["status"] == "ran" and r["error_rel"] <= BAR for r in fine)
    rep = {"case": "sessile", "calibration": calibration, "bars": {"height_rel_at_finest": BAR},
           "setup": {"volumes_ml": volumes, "resolutions_m": resolutions, "ring_time_s": protocols.RING_TIME,
                     "damp_time_s": protocols.DAMP_TIME, "mu_ring_pa_s": protocols.MU_RING, "mu_pa_s": protocols.MU_STATICS,
                     "free_steps": FREE_STEPS, "gravity_m_s2": G,
                     "symmetry": sorted({r.get("symmetry") or "none" for r in runs})},
           "runs": runs, "size_dependence": {f"{dx:g}": angle_against_size(runs, dx) for dx in resolutions},
           "missing_at_finest_ml": missing, "quick": quick, "pass": passed,
           # The cores that ran the rows (provenance.core_build; rows from before it was recorded say
           # so): a merged report of one build lists one.
           "core_builds": sorted({r.get("core_build") or "unrecorded" for r in runs})}

    def figure(path):
        fig, (a, b) = report.panels(2, (11, 4))
        vv = np.array(sorted({row["volume_mL"] for row in table}))
        lam = np.sqrt(SIGMA_TABLE / (RHO_TABLE * G))
        for dx in resolutions:
            rs = [r for r in runs if r["dx"] == dx and r["status"] == "ran"]
            theta = next((r["theta_calibrated_deg"] for r in rs), 65.0)
            line, = a.semilogx([r["volume_ml"] for r in rs], [r["height_m"] * 1e3 for r in rs], "o",
                               label=f"fracsph dx = {dx * 1e3:g} mm")
            a.semilogx(vv, [reference_height(table, v, theta) * 1e3 for v in vv], "-", color=line.get_color(), lw=0.8,
                       label=f"Young-Laplace at {theta:.1f} deg (calibrated at {dx * 1e3:g} mm)")
            a.axhline(2 * lam * np.sin(np.radians(theta) / 2) * 1e3, color=line.get_color(), ls=":", lw=0.8,
                      label="puddle limit 2 lambda_c sin(theta/2)")
            b.loglog([r.get("wall_s_total_estimate", r["wall_s"]) for r in rs], [max(r["error_rel"], 1e-4) for r in rs],
                     "o", label=f"dx = {dx * 1e3:g} mm")
        report.label(a, "drop volume [mL]", "apex height [mm]", "sessile drops (paper Fig. 2)")
        b.axhline(BAR, color="k", lw=0.8)
        report.label(b, "wall time [s]", "|H - H_ref| / H_ref")
        report.save_figure(fig, path)

    return report.conclude(out_dir, rep, figure, plot)


def angle_against_size(runs, dx, min_height_dx=3.0):
    """How the angle a drop stands at depends on its size at spacing `dx` [m]: for each drop of
    `runs` at that dx that ran and is at least `min_height_dx` spacings high (lower drops are
    films a few particles thick, with no angle to speak of), the base radius of the Young-Laplace
    drop at its apparent angle; and the least-squares fit of the modified Young equation
    cos theta(r) = cos theta_inf - tau / (sigma r) (a line tension tau [N]) over them.

    This model's contact line acts as a negative line tension: at 0.25 mm with the h = 2.4 dx
    calibration at c0 = 1.5 m/s the Fig. 2 drops of 0.005-0.5 mL fit theta_inf = 64.9 deg and
    tau = -1.4e-5 N, so the 0.005 mL drop (1.8 mm base radius, 7 spacings; 3.7 spacings high)
    stood 7 deg below a wide one, and its apex 7 % below the reference. With the shipped one (c0 =
    2.5 m/s, theta read on the 0.02 mL drop) they fit 66.1 deg and -5.1e-6 N, and the 0.005 mL
    drop stands 3.8 deg below theta_inf, its apex 3.2 % low (issue 3's notes). Returns {theta_inf_deg, line_tension_n, drops:
    [{volume_ml, base_radius_m, base_radius_dx, height_dx, theta_apparent_deg}]}; the fit needs
    three drops (else theta_inf_deg and line_tension_n are None)."""
    drops = []
    for r in runs:
        if r["dx"] != dx or r.get("status") != "ran" or r.get("theta_apparent_deg") is None:
            continue
        if r["height_m"] < min_height_dx * dx:
            continue
        base = young_laplace_drop(r["volume_ml"] * 1e-6, r["theta_apparent_deg"])[1]
        drops.append({"volume_ml": r["volume_ml"], "base_radius_m": base, "base_radius_dx": base / dx,
                      "height_dx": r["height_m"] / dx, "theta_apparent_deg": r["theta_apparent_deg"]})
    fit = {"theta_inf_deg": None, "line_tension_n": None}
    if len(drops) >= 3:
        inv_r = np.array([1.0 / d["base_radius_m"] for d in drops])
        cos_t = np.cos(np.radians([d["theta_apparent_deg"] for d in drops]))
        slope, cos_inf = np.polyfit(inv_r, cos_t, 1)
        fit = {"theta_inf_deg": float(np.degrees(np.arccos(np.clip(cos_inf, -1, 1)))),
               "line_tension_n": float(-slope * SIGMA_TABLE)}
    return {**fit, "min_height_dx": min_height_dx, "sigma_n_m": SIGMA_TABLE, "drops": drops}


def merge(out_dir, paths, plot=True):
    """One report from the runs of several sessile.json files (drops run in separate jobs, the
    large ones under mpirun, say) of one calibration; a drop in several files keeps its last
    row. Files of different calibrations are refused: their drops are not one study."""
    rows = {}
    for path in paths:
        with open(path) as f:
            for r in json.load(f)["runs"]:
                rows[(r["dx"], r["volume_ml"])] = r
    names = sorted({r.get("calibration") or CALIBRATION for r in rows.values()})
    if len(names) > 1:
        raise CaseError(f"sessile merge: the files hold drops of {', '.join(names)}; merge one calibration's",
                        key="calibration", value=", ".join(names), allowed="one calibration")
    return write_report(out_dir, [rows[k] for k in sorted(rows, key=lambda k: (-k[0], k[1]))], plot=plot,
                        calibration=names[0] if names else CALIBRATION)

