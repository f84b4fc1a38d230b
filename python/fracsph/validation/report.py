"""What every validation case and experiment shares: one shape, and its repeated parts here.

A case is a function `case(out_dir, quick=False, plot=True, ...)` that
1. lists its runs (argument tuples; the quick list is CI's) and runs each through a runner it
   takes as a parameter (a scene and its measurement, returning one row; tests pass stand-ins),
   the long ones through `Resumable.run_missing`, so a session that ends mid-way loses one run;
2. compares the rows with its reference against its bars and builds its report, the dict
   {"case", "setup", "bars", "runs", "quick", "pass", ...};
3. draws its figure (`panels`, `label`, `save_figure`), error against wall time among them;
4. ends with `conclude`: DIR/<case>.json (with core_build, the build of the core that ran it), the
   PNG, the runs' table and the verdict.
A run a guard stops is a result, not a crash: `run_guarded` and `stopped` give its row status
"stopped" and the message naming why, and `progress` prints it so.
"""
from __future__ import annotations

import collections
import json
import os
import platform
import sys
import time

import numpy as np

from .. import __version__, _fracsph, get_threads, parallel
from ..errors import CaseError, SimulationError
from ..provenance import core_build


def observed_order(runs, key="error_linf"):
    """Least-squares slope of log(error) against log(dx) over the runs (None if < 2 runs)."""
    pts = [(r["dx"], r[key]) for r in runs if r.get(key, 0) > 0]
    if len(pts) < 2:
        return None
    x = np.log([p[0] for p in pts])
    y = np.log([p[1] for p in pts])
    return float(np.polyfit(x, y, 1)[0])


def progress(case, label, row, describe, program="fracsph validate"):
    """Prints one line for a finished run of a validation case (or of `program`'s, e.g. "fracsph
    experiment"): `describe(row)` (its figures), or, for a run whose status is "stopped", the
    message that stopped it."""
    text = f"stopped: {row['message']}" if row.get("status") == "stopped" else describe(row)
    print(f"{program} {case}: {label}: {text}", flush=True)


def stopped(row, err):
    """`row` of a run that an input check or a guard stopped (CaseError, SimulationError): status
    "stopped" and the message that names why."""
    return {**row, "status": "stopped", "message": str(err)}


#: How a simulation's steps ended (run_guarded): status "ran" or "stopped", the guard's message
#: ("" when it ran) and kind (None when it ran), and the wall time [s].
Outcome = collections.namedtuple("Outcome", "status message guard wall_s")


def run_guarded(advance):
    """Calls advance() (a simulation's steps) and times it. A guard that stops it
    (SimulationError) ends the run, not the case: its row records what the run reached."""
    t0 = time.perf_counter()
    try:
        advance()
    except SimulationError as err:
        return Outcome("stopped", str(err), err.report.get("kind"), time.perf_counter() - t0)
    return Outcome("ran", "", None, time.perf_counter() - t0)


def write(out_dir, name, report, figure=None):
    """Writes the JSON report atomically; `figure(path)` draws the PNG when matplotlib exists.
    Under MPI only rank 0 writes (every rank holds the same report)."""
    path = os.path.join(out_dir, f"{name}.json")
    if parallel.rank(parallel.world()) != 0:
        return path
    os.makedirs(out_dir, exist_ok=True)
    report = dict(report)
    report.setdefault("fracsph_version", __version__)
    report.setdefault("core_build", core_build())
    report.setdefault("machine", {"python": sys.version.split()[0], "platform": platform.platform(),
                                  "threads": get_threads()})
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(report, f, indent=2, default=_json_default)
        f.write("\n")
    os.replace(tmp, path)
    if figure is not None:
        try:
            import matplotlib

            matplotlib.use("Agg")
        except ImportError:
            print(f"fracsph: matplotlib not installed; {name}.png not drawn (pip install matplotlib)",
                  file=sys.stderr)
            return path
        png = os.path.join(out_dir, f"{name}.png")
        figure(png + ".tmp.png")
        os.replace(png + ".tmp.png", png)
    return path


def rank_counts(case, ranks, quick):
    """The rank counts of a case that takes --ranks: `ranks` (default 1,2 quick, else 1-4), one
    rank always among them (the reference), sorted. Refuses a build without MPI and counts < 1."""
    if not _fracsph.built_with_mpi:
        raise CaseError("this fracsph was built without MPI (FRACSPH_WITH_MPI=OFF)", key="validate", value=case,
                        allowed="a build with MPI")
    counts = sorted(set(ranks or ([1, 2] if quick else [1, 2, 3, 4])) | {1})
    if counts[0] < 1:
        raise CaseError(f"--ranks {ranks}: rank counts must be >= 1", key="ranks", value=str(ranks), allowed=">= 1")
    return counts


def model_name(overrides, unchanged="shipped"):
    """A candidate model's name in a report: its physics overrides as KEY=VALUE, sorted (numbers
    in %g, words as they are), or `unchanged` when there are none."""
    return ", ".join(f"{k}={v:g}" if isinstance(v, (int, float)) else f"{k}={v}"
                     for k, v in sorted(overrides.items())) or unchanged


def fields(*names):
    """The resume key of a row (Resumable): its values of `names` (None where it has none)."""
    return lambda row: tuple(row.get(n) for n in names)


class Resumable:
    """The finished runs of a long case, kept in DIR/<case>.partial.json after each run so that a
    session that ends mid-way loses one run, not the case. A later call in the same DIR takes the
    runs done there whose key(row) matches and runs only the rest; `finish()` removes the file
    once the final report is written. Disabled (`enabled=False`, the quick runs), it keeps
    nothing. `program` names the command in its progress lines ("fracsph experiment").
    `setup` (JSON-able), when given, is the method the runs were made by: it is kept in the file,
    and a file of another setup (an older version of the case) is not resumed but started over."""

    def __init__(self, out_dir, case, key, enabled=True, program="fracsph validate", setup=None):
        self.out_dir, self.case, self.key, self.enabled, self.program = out_dir, case, key, enabled, program
        self.setup = json.loads(json.dumps(setup)) if setup is not None else None  # as the file holds it
        self.path = os.path.join(out_dir, f"{case}.partial.json")
        self.done, self.runs = {}, []
        if enabled and os.path.exists(self.path):
            with open(self.path) as f:
                saved = json.load(f)
            if setup is not None and saved.get("setup") != self.setup:
                print(f"{program} {case}: {self.path} was made by another setup of the case: starting over",
                      flush=True)
                return
            for r in saved["runs"]:
                self.done[key(r)] = r
            print(f"{program} {case}: resuming from {self.path}: {len(self.done)} runs already done", flush=True)

    def get(self, key):
        """The finished row with this key, or None; a row taken is kept in `runs`."""
        row = self.done.get(key)
        if row is not None:
            self.runs.append(row)
        return row

    def add(self, row):
        """Keeps a newly finished row and rewrites the partial file."""
        self.runs.append(row)
        if self.enabled:
            kept = {"case": self.case, "partial": True, "runs": self.runs}
            if self.setup is not None:
                kept["setup"] = self.setup
            write(self.out_dir, f"{self.case}.partial", kept)

    def run_missing(self, items, item_key, run, label, describe):
        """Runs run(*item) for each item (a tuple of arguments) whose item_key(item) has no
        finished row, keeps each row as it finishes and prints its progress line (label(*item),
        describe(row)); returns every row, reused and new, in order."""
        for item in items:
            if self.get(item_key(item)) is not None:
                continue
            row = run(*item)
            self.add(row)
            progress(self.case, label(*item), row, describe, self.program)
        return self.runs

    def finish(self):
        if self.enabled and parallel.rank(parallel.world()) == 0 and os.path.exists(self.path):
            os.remove(self.path)


def conclude(out_dir, rep, figure=None, plot=True, saved=None, columns=None, runs=None):
    """The end of every validation case: writes DIR/<case>.json (and, when `plot`, the PNG that
    `figure(path)` draws), removes the partial file of `saved` (a Resumable), prints the table of
    `runs` (default: the report's) over `columns` and the verdict, and returns the report."""
    write(out_dir, rep["case"], rep, figure if plot else None)
    if saved is not None:
        saved.finish()
    if columns:
        print(table(rep["runs"] if runs is None else runs, columns))
    print(f"pass = {rep['pass']}")
    return rep


def panels(n=2, size=(11, 4.2)):
    """A report's figure and its `n` panels side by side."""
    import matplotlib.pyplot as plt

    return plt.subplots(1, n, figsize=size)


def label(ax, xlabel, ylabel, title="", legend=True):
    """An axis's labels and title, and its legend in the reports' small type."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    if legend:
        ax.legend(fontsize=7)


def save_figure(fig, path):
    """Lays out, writes (PNG, 120 dpi) and closes a matplotlib figure."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=120, format="png")
    plt.close(fig)


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))


def table(runs, columns):
    """A plain-text table of the runs for the terminal."""
    head = "  ".join(f"{c:>14s}" for c in columns)
    lines = [head]
    for r in runs:
        cells = []
        for c in columns:
            v = r.get(c)
            cells.append(f"{v:14.4g}" if isinstance(v, (float, int)) and not isinstance(v, bool)
                         else f"{str(v):>14s}")
        lines.append("  ".join(cells))
    return "\n".join(lines)
