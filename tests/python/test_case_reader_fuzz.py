"""A fuzzed case reader (issue 25): bad case files and particle files, each refused by both front
ends with a CaseError naming the key, exit code 2, and nothing written; no crash, no hang.

- BAD_INPUTS: the catalogue, one named entry per bad input, each a mutation of one small valid
  case (a periodic box of fluid on a wall plate, with a tube inlet, and a checkpoint of it).
  test_catalogue runs each through `fracsph-run CASE -o OUT` (a subprocess with a timeout: a
  crash or a hang fails it) and then in-process through `fracsph run`'s own call
  (_fracsph.run_case_file) and fracsph.cli.main. docs/bad-inputs.md lists the catalogue with the
  message a user sees (scripts/make_docs.py calls catalogue_rows below).
- The property tests (hypothesis, derandomized) draw bad values for every key of the schema read
  at run time, missing and unknown keys, arbitrary JSON values, non-finite particle data, and
  truncated and overwritten particle and checkpoint files, and run the Python front end in-process.

FRACSPH_RUN_EXE replaces the fracsph-run path (scripts/sanitize.sh runs the catalogue against the
sanitizer build's executable with it). An entry with `bug` set is a known defect: it runs as a
strict xfail, so that the fix flips it (then drop its `bug`).
"""
from __future__ import annotations

import contextlib
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Callable, Optional

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fracsph
from fracsph import CaseError, _fracsph, cli

EXE = os.environ.get("FRACSPH_RUN_EXE") or os.path.join(os.path.dirname(sys.executable), "fracsph-run")
EXE_TIMEOUT_S = 60
EXE_PREFIX = "fracsph-run: bad input: "
# The folder a case is in, as docs/bad-inputs.md writes it (the tests run in temporary folders).
CASE_DIR = "CASE_DIR"
DX = 5e-4
N = 12                  # the box is N x N spacings across (periodic in x and y)
STEPS = 2

# --- the base case -------------------------------------------------------------------------------


def write_base(folder) -> Path:
    """The valid case every entry mutates, in `folder`: case.json, case.h5 (432 fluid particles on
    a 3-layer plate, a tube inlet above them) and checkpoint.h5 (its state after 2 steps)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    sim = fracsph.Simulation(
        physics=fracsph.Physics(dx=DX, h_over_dx=2.4, rho0=1000.0, c0=1.5, body_force=(0.0, 0.0, -9.81)),
        domain=fracsph.Domain(lower=(0, 0, -4 * DX), upper=(N * DX, N * DX, 20 * DX), periodic=(True, True, False)),
        output=fracsph.Output(directory=str(folder / "run"), every_steps=1, quiet=True, checkpoint_every_steps=1))
    sim.add_fluid_block(lower=(0, 0, 0), upper=(N * DX, N * DX, 3 * DX))
    sim.add_wall_plate(axis="z", at=0.0, facing=+1)
    sim.add_tube_inlet(mouth=(N * DX / 2, N * DX / 2, 10 * DX), direction=(0, 0, -1), flow_rate_ml_min=1.0)
    case = sim.write_case(folder / "case.json", steps=STEPS)
    _fracsph.run_case_file(case, out_dir=str(folder / "run"), quiet=True)
    latest = sorted((folder / "run" / "checkpoints").glob("checkpoint_*.h5"))[-1]
    shutil.copy(latest, folder / "checkpoint.h5")
    shutil.rmtree(folder / "run")
    return folder


BASE_FILES = ("case.json", "case.h5", "checkpoint.h5")


class Scene:
    """A copy of the base case in its own folder, for one mutation. `restart`: what the run is
    given as --restart (None: a fresh start)."""

    def __init__(self, folder, base):
        self.dir = Path(folder)
        self.dir.mkdir(parents=True, exist_ok=True)
        for name in BASE_FILES:
            shutil.copy(Path(base) / name, self.dir / name)
        self.json = self.dir / "case.json"
        self.h5 = self.dir / "case.h5"
        self.checkpoint = self.dir / "checkpoint.h5"
        self.restart: Optional[str] = None

    def doc(self) -> dict:
        with open(self.json) as f:
            return json.load(f)

    def write(self, doc):
        self.text(json.dumps(doc))

    def text(self, text):
        self.json.write_text(text)

    def edit(self, change):
        doc = self.doc()
        change(doc)
        self.write(doc)

    @contextlib.contextmanager
    def particles(self, path=None):
        """The particle file's /particles datasets as arrays; written back as they are left."""
        path = path or self.h5
        with h5py.File(path, "r") as f:
            arrays = {k: f["particles"][k][()] for k in f["particles"]}
        yield arrays
        with h5py.File(path, "r+") as f:
            for k in list(f["particles"]):
                if k not in arrays:
                    del f["particles"][k]
            for k, v in arrays.items():
                if k in f["particles"]:
                    del f["particles"][k]
                f["particles"][k] = v

    def listing(self):
        return sorted(str(p.relative_to(self.dir)) for p in self.dir.rglob("*"))


def _steps(path):
    """'inlets.0.seed' -> ['inlets', 0, 'seed']."""
    return [int(p) if p.isdigit() else p for p in path.split(".")]


def setting(path, value):
    def mutate(c):
        def change(doc):
            *parents, last = _steps(path)
            node = doc
            for p in parents:
                node = node[p]
            node[last] = value
        c.edit(change)
    return mutate


def removing(path):
    def mutate(c):
        def change(doc):
            *parents, last = _steps(path)
            node = doc
            for p in parents:
                node = node[p]
            del node[last]
        c.edit(change)
    return mutate


def both(*mutations):
    def mutate(c):
        for m in mutations:
            m(c)
    return mutate


def raw_text(make):
    """The case file's text replaced by make(text of the valid case)."""
    return lambda c: c.text(make(c.json.read_text()))


def literal(path, token):
    """path set to a JSON token Python's json cannot write as a value (1e999)."""
    marker = 123456.789
    return both(setting(path, marker), raw_text(lambda t: t.replace(json.dumps(marker), token)))


def editing_particles(change):
    def mutate(c):
        with c.particles() as a:
            change(a)
    return mutate


def first(a, kind):
    return int(np.flatnonzero(a["kind"] == kind)[0])


def set_value(name, value, kind=1, column=None):
    """Dataset `name` at the first particle of `kind` (0 fluid, 1 wall) set to `value`."""
    def change(a):
        row = first(a, kind)
        arr = a[name].copy()
        if column is None:
            arr[row] = value
        else:
            arr[row, column] = value
        a[name] = arr
    return editing_particles(change)


def resized(name, rows=None, columns=None):
    """Dataset `name` cut or extended (repeating its rows or columns) to `rows` rows (negative:
    that many fewer) and `columns` columns."""
    def change(a):
        arr = a[name]
        if rows is not None:
            arr = arr[:rows] if rows <= len(arr) else np.concatenate([arr, arr[: rows - len(arr)]])
        if columns is not None:
            arr = arr[:, :columns] if columns <= arr.shape[1] else np.hstack([arr, arr[:, : columns - arr.shape[1]]])
        a[name] = arr
    return editing_particles(change)


def extra_particle(near_kind, offset_dx, kind=0):
    """One more particle of `kind`, offset_dx spacings (a 3-vector) from the first particle of
    `near_kind`."""
    def change(a):
        row = first(a, near_kind)
        for k in a:
            a[k] = np.concatenate([a[k], a[k][row:row + 1]])
        a["position"][-1] += np.asarray(offset_dx) * DX
        a["id"][-1] = a["id"].max() + 1
        a["kind"][-1] = kind
        a["velocity"][-1] = 0.0
        if "normal" in a:
            a["normal"][-1] = 0.0
            a["depth"][-1] = 0.0
    return editing_particles(change)


def declared_rows(rows):
    """/particles/position replaced by a chunked dataset declaring `rows` rows and storing none
    (the file stays a few kB)."""
    def mutate(c):
        with h5py.File(c.h5, "r+") as f:
            del f["particles/position"]
            f.create_dataset("particles/position", shape=(rows, 3), dtype="f8", chunks=(64, 3))
    return mutate


def h5_file(make):
    """The particle file replaced by make(its bytes)."""
    return lambda c: c.h5.write_bytes(make(c.h5.read_bytes()))


def empty_hdf5(c):
    c.h5.unlink()
    with h5py.File(c.h5, "w") as f:
        f.attrs["units"] = "SI"


def dataset_removed(name):
    def mutate(c):
        with h5py.File(c.h5, "r+") as f:
            del f[name]
    return mutate


def dataset_replaced(name, make):
    def mutate(c):
        with h5py.File(c.h5, "r+") as f:
            data = f[name][()]
            del f[name]
            f[name] = make(data)
    return mutate


def restarting(target="checkpoint.h5", change=None):
    """--restart CASE_DIR/target (or 'latest'), after change(scene)."""
    def mutate(c):
        if change:
            change(c)
        c.restart = target if target == "latest" else str(c.dir / target)
    return mutate


def checkpoint_bytes(make):
    return lambda c: c.checkpoint.write_bytes(make(c.checkpoint.read_bytes()))


def checkpoint_position_altered(c):
    with h5py.File(c.checkpoint, "r+") as f:
        name = "particles/position" if "particles/position" in f else sorted(f["particles"])[0]
        data = f[name][()]
        data.flat[0] += 1e-6
        f[name][...] = data


# --- the catalogue -------------------------------------------------------------------------------


@dataclass
class Bad:
    name: str                         # the test's id
    what: str                         # what is wrong, for docs/bad-inputs.md
    key: str                          # CaseError.key expected
    mutate: Callable[[Scene], None]
    names: Optional[str] = None       # what the message must contain (default: see `named`)
    bug: Optional[str] = None         # a known defect: a strict xfail with this reason

    @property
    def named(self):
        """What the message must contain: `names`, else the key; a particle file's messages name
        the dataset ('position' for particles.position) or the file, not the key."""
        if self.names:
            return self.names
        if self.key.startswith("particles."):
            return self.key.split(".", 1)[1]
        return self.key


BAD_INPUTS = [
    # wrong types
    Bad("string-for-number", 'physics.c0 = "1.5" (a string)', "physics.c0", setting("physics.c0", "1.5")),
    Bad("list-for-number", "physics.mu = [0.001]", "physics.mu", setting("physics.mu", [1e-3])),
    Bad("number-for-boolean", "physics.bounce_back = 1", "physics.bounce_back", setting("physics.bounce_back", 1)),
    Bad("object-for-list", 'domain.periodic = {"x": true, "y": true, "z": false}', "domain.periodic",
        setting("domain.periodic", {"x": True, "y": True, "z": False})),
    Bad("numbers-for-booleans", "domain.periodic = [1, 1, 0]", "domain.periodic",
        setting("domain.periodic", [1, 1, 0])),
    Bad("number-for-string", "physics.pair_force = 3", "physics.pair_force", setting("physics.pair_force", 3)),
    Bad("fraction-for-integer", "output.every_steps = 1.5", "output.every_steps", setting("output.every_steps", 1.5)),
    Bad("float-for-integer", "neighbors.sort_every = 1.0 (JSON 1.0 is not an integer)", "neighbors.sort_every",
        setting("neighbors.sort_every", 1.0)),
    Bad("two-component-vector", "physics.body_force = [0, -9.81]", "physics.body_force",
        setting("physics.body_force", [0.0, -9.81])),
    Bad("string-in-vector", 'inlets[0].direction = [0, 0, "down"]', "inlets[0].direction",
        setting("inlets.0.direction", [0, 0, "down"])),
    Bad("section-not-an-object", '"time": 5', "time", setting("time", 5)),
    Bad("inlets-not-a-list", '"inlets": {"kind": "tube"}', "inlets", setting("inlets", {"kind": "tube"})),
    Bad("inlet-not-an-object", '"inlets": [3]', "inlets[0]", setting("inlets", [3])),
    Bad("particles-not-a-string", '"particles": 5', "particles", setting("particles", 5)),
    # out of range, one or more per section
    Bad("zero-sound-speed", "physics.c0 = 0 (range (0, inf))", "physics.c0", setting("physics.c0", 0)),
    Bad("gamma-above-20", "physics.gamma = 25 (range [1, 20])", "physics.gamma", setting("physics.gamma", 25)),
    Bad("artificial-stress-above-1", "physics.artificial_stress = 1.5 (range [0, 1])", "physics.artificial_stress",
        setting("physics.artificial_stress", 1.5)),
    Bad("zero-domain-length", "domain.upper[0] = domain.lower[0]", "domain.upper", setting("domain.upper.0", 0.0)),
    Bad("negative-time-step", "time.dt = -1e-5", "time.dt", setting("time.dt", -1e-5)),
    Bad("viscous-factor-above-1", "time.viscous_factor = 2 (range (0, 1])", "time.viscous_factor",
        setting("time.viscous_factor", 2)),
    Bad("watch-every-0-steps", "neighbors.watch_every_steps = 0 (range [1, 1e9])", "neighbors.watch_every_steps",
        setting("neighbors.watch_every_steps", 0)),
    Bad("output-every-0-steps", "output.every_steps = 0 (range [1, 1e15])", "output.every_steps",
        setting("output.every_steps", 0)),
    Bad("keep-1001-checkpoints", "output.checkpoint_keep = 1001 (range [1, 1000])", "output.checkpoint_keep",
        setting("output.checkpoint_keep", 1001)),
    Bad("rate-noise-above-1", "inlets[0].rate_noise = 1.5 (range [0, 1])", "inlets[0].rate_noise",
        setting("inlets.0.rate_noise", 1.5)),
    Bad("tube-narrower-than-2-dx", "inlets[0].inner_diameter = 0.5 dx", "inlets[0].inner_diameter",
        setting("inlets.0.inner_diameter", 0.5 * DX)),
    Bad("inlet-without-direction", "inlets[0].direction = [0, 0, 0]", "inlets[0].direction",
        setting("inlets.0.direction", [0, 0, 0])),
    Bad("inlet-stops-before-it-starts", "inlets[0].start = 1 s, stop = 0.5 s", "inlets[0].stop",
        both(setting("inlets.0.start", 1.0), setting("inlets.0.stop", 0.5))),
    Bad("unknown-inlet-kind", 'inlets[0].kind = "hose"', "inlets[0].kind", setting("inlets.0.kind", "hose")),
    Bad("jitter-on-an-area-source", "an area source with position_jitter_over_dx = 0.1 (its positions are random "
        "draws already)", "inlets[0].position_jitter_over_dx",
        both(setting("inlets.0.kind", "area"), setting("inlets.0.edge1", [0.0, 4 * DX, 0.0]),
             setting("inlets.0.position_jitter_over_dx", 0.1))),
    Bad("inlet-outside-the-domain", "inlets[0].center 1 m above the domain", "inlets[0].center",
        setting("inlets.0.center.2", 1.0), names="inlets[0]"),
    # huge values
    Bad("steps-beyond-1e15", "time.steps = 10^16", "time.steps", setting("time.steps", 10 ** 16)),
    Bad("steps-2-to-the-64", "time.steps = 2^64 (beyond every integer type: a float to the reader)", "time.steps",
        setting("time.steps", 2 ** 64)),
    Bad("seed-2-to-the-63", "inlets[0].seed = 2^63 (beyond int64)", "inlets[0].seed",
        setting("inlets.0.seed", 2 ** 63)),
    Bad("number-overflow", "physics.c0 = 1e999 (overflows a double)", "case", literal("physics.c0", "1e999"),
        names="1e999"),
    # missing keys
    Bad("missing-dx", "physics.dx left out", "physics.dx", removing("physics.dx")),
    Bad("missing-physics", "no physics section (its required keys missing)", "physics.dx", removing("physics")),
    Bad("missing-domain-upper", "domain.upper left out", "domain.upper", removing("domain.upper")),
    Bad("missing-flow-rate", "inlets[0].flow_rate left out", "inlets[0].flow_rate", removing("inlets.0.flow_rate")),
    Bad("missing-particles-key", "no 'particles' file named", "particles", removing("particles")),
    Bad("no-duration", "neither time.t_end nor time.steps", "time.t_end", removing("time.steps")),
    # unknown and misspelled keys
    Bad("misspelled-section", '"phyiscs" for "physics"', "phyiscs",
        raw_text(lambda t: t.replace('"physics"', '"phyiscs"', 1))),
    Bad("unknown-time-key", "time.t_stop (not a key)", "time.t_stop", setting("time.t_stop", 1.0)),
    Bad("misspelled-inlet-key", "inlets[0].flowrate", "inlets[0].flowrate", setting("inlets.0.flowrate", 1e-8)),
    # keys that contradict each other
    Bad("t-end-and-steps", "time.t_end and time.steps both given", "time.steps", setting("time.t_end", 1.0)),
    Bad("outflow-on-a-periodic-axis", "domain.outflow_lower = [true, false, false] with x periodic",
        "domain.outflow_lower", setting("domain.outflow_lower", [True, False, False])),
    Bad("mirror-on-a-periodic-axis", "domain.symmetry_upper = [false, true, false] with y periodic",
        "domain.symmetry_upper", setting("domain.symmetry_upper", [False, True, False])),
    Bad("mach-warning-above-guard", "neighbors.mach_warn = 2 > mach_limit = 1", "neighbors.mach_warn",
        setting("neighbors.mach_warn", 2.0)),
    Bad("cosine-with-spline-override", 'physics.pair_force = "cosine" with pair_force_A', "physics.pair_force_A",
        both(setting("physics.pair_force", "cosine"), setting("physics.pair_force_A", 1.0)), names="pair_force_A"),
    Bad("cosine-with-short-core", 'physics.pair_force = "cosine" with pair_force_core = 200', "physics.pair_force_core",
        both(setting("physics.pair_force", "cosine"), setting("physics.pair_force_core", 200.0)),
        names="pair_force_core"),
    # the file itself
    Bad("wrong-format", 'format = "fracsph-frame"', "format", setting("format", "fracsph-frame")),
    Bad("future-version", "version = 99", "version", setting("version", 99)),
    Bad("nan-token", "physics.c0 = NaN (Python's json writes the token)", "case", setting("physics.c0", math.nan),
        names="c0"),
    Bad("infinity-token", "time.dt = Infinity", "case", setting("time.dt", math.inf), names="dt"),
    Bad("not-json", "the case file is 'dx = 1e-4' (not JSON)", "case", raw_text(lambda t: "dx = 1e-4\n")),
    Bad("empty-case-file", "the case file is empty", "case", raw_text(lambda t: "")),
    Bad("truncated-case-file", "the case file cut in half", "case", raw_text(lambda t: t[: len(t) // 2])),
    Bad("case-is-an-array", "the case file holds a JSON array", "case", raw_text(lambda t: "[" + t + "]")),
    Bad("deeply-nested-value", "physics.mu = [[[...]]] nested 100000 deep", "physics.mu",
        literal("physics.mu", "[" * 100000 + "]" * 100000)),
    Bad("missing-case-file", "the case file does not exist", "case", lambda c: c.json.unlink()),
    # the particle file
    Bad("particle-file-missing", "'particles' names a file that does not exist", "particles",
        setting("particles", "nowhere.h5"), names="nowhere.h5"),
    Bad("particle-file-is-a-folder", "'particles' names a folder", "particles", setting("particles", "."),
        names="case/."),
    Bad("empty-hdf5", "the particle file is a valid HDF5 file with no datasets", "particles.position", empty_hdf5,
        names="case.h5"),
    Bad("garbage-particle-file", "the particle file is 4 kB of random bytes", "particles",
        h5_file(lambda b: np.random.default_rng(0).integers(0, 256, 4096, dtype=np.uint8).tobytes()), names="case.h5"),
    Bad("truncated-particle-file", "the particle file cut 100 bytes short", "particles", h5_file(lambda b: b[:-100]),
        names="case.h5"),
    Bad("missing-ids", "no /particles/id dataset", "particles.id", dataset_removed("particles/id"),
        names="/particles/id"),
    Bad("normals-without-depth", "/particles/normal without /particles/depth", "particles.depth",
        dataset_removed("particles/depth"), names="/particles/depth"),
    Bad("positions-3d", "/particles/position of shape (N, 3, 1)", "particles.position",
        dataset_replaced("particles/position", lambda a: a.reshape(-1, 3, 1)), names="/particles/position"),
    Bad("positions-as-strings", "/particles/position holds strings", "particles.position",
        dataset_replaced("particles/position", lambda a: np.array([b"x"] * len(a))), names="/particles/position"),
    Bad("positions-flat", "/particles/position flattened to 3N values", "particles.position",
        dataset_replaced("particles/position", lambda a: a.reshape(-1))),
    Bad("velocity-2-columns", "/particles/velocity has 2 columns", "particles.velocity",
        resized("velocity", columns=2)),
    Bad("normal-4-columns", "/particles/normal has 4 columns", "particles.normal", resized("normal", columns=4)),
    Bad("density-row-short", "/particles/density has one row fewer", "particles.density", resized("density", rows=-1)),
    Bad("ids-row-short", "/particles/id has one row fewer", "particles.id", resized("id", rows=-1)),
    Bad("kind-row-long", "/particles/kind has ten rows more", "particles.kind",
        editing_particles(lambda a: a.update(kind=np.concatenate([a["kind"], a["kind"][:10]])))),
    Bad("mass-row-short", "/particles/mass has one row fewer", "particles.mass", resized("mass", rows=-1)),
    Bad("declares-2-to-the-59-rows", "/particles/position declares 2^59 rows (a chunked dataset storing none)",
        "particles.position", declared_rows(2 ** 59), names="position"),
    Bad("rows-times-columns-wrap", "/particles/position declares ceil(2^64/3) rows: rows x 3 wraps to 2",
        "particles.position", declared_rows(-(-(2 ** 64) // 3))),
    Bad("nan-position", "a fluid particle's z is NaN", "particles.position", set_value("position", np.nan, 0, 2)),
    Bad("infinite-velocity", "a fluid particle's velocity is inf", "particles.velocity",
        set_value("velocity", np.inf, 0, 0)),
    Bad("nan-mass", "a wall particle's mass is NaN", "particles.mass", set_value("mass", np.nan)),
    Bad("zero-mass", "a fluid particle's mass is 0", "particles.mass", set_value("mass", 0.0, 0)),
    Bad("negative-density", "a wall particle's density is -1000", "particles.density", set_value("density", -1e3)),
    Bad("nan-wall-normal", "a wall particle's normal is NaN", "particles.normal", set_value("normal", np.nan, 1, 0)),
    Bad("infinite-wall-depth", "a wall particle's depth is inf", "particles.depth", set_value("depth", np.inf)),
    Bad("negative-wall-s_sf", "a wall particle's own s_sf is -1e-5 N", "particles.s_sf",
        editing_particles(lambda a: a.__setitem__("s_sf", np.where(np.arange(len(a["kind"])) == first(a, 1), -1e-5,
                                                                   np.zeros(len(a["kind"])))))),
    Bad("short-s_sf", "the walls' own s_sf has one entry fewer than the particles", "particles.s_sf",
        editing_particles(lambda a: a.__setitem__("s_sf", np.zeros(len(a["kind"]) - 1)))),
    Bad("duplicate-id", "two particles share an id", "particles.id",
        editing_particles(lambda a: a["id"].__setitem__(7, a["id"][3]))),
    Bad("kind-2", "a particle of kind 2 (0 fluid, 1 wall)", "particles.kind", set_value("kind", 2, 0)),
    Bad("kind-257", "kind 257 stored as int64 (saturates to 255 in uint8)", "particles.kind",
        dataset_replaced("particles/kind", lambda a: np.where(np.arange(len(a)) == 5, 257, a.astype(np.int64)))),
    Bad("overlapping-fluid", "a fluid particle 0.1 dx from another", "particles.position",
        extra_particle(0, (0.1, 0.0, 0.0)), names="overlap"),
    Bad("fluid-on-a-wall-particle", "a fluid particle 0.2 dx from a wall particle", "particles.position",
        extra_particle(1, (0.2, 0.0, 0.0)), names="overlap"),
    Bad("fluid-below-the-domain", "a fluid particle 1 dx below domain.lower", "particles.position",
        set_value("position", -5 * DX, 0, 2), names="position"),
    Bad("fluid-on-the-periodic-face", "a fluid particle exactly at domain.upper on periodic x", "particles.position",
        set_value("position", N * DX, 0, 0), names="position"),
    # restarts (--restart CASE_DIR/checkpoint.h5, or latest)
    Bad("truncated-checkpoint", "the checkpoint cut to a third", "restart",
        restarting(change=checkpoint_bytes(lambda b: b[: len(b) // 3])), names="checkpoint"),
    Bad("altered-checkpoint", "a position in the checkpoint changed by 1 um (checksum)", "restart",
        restarting(change=checkpoint_position_altered), names="checksum"),
    Bad("particle-file-as-checkpoint", "--restart names the case's particle file", "restart",
        restarting("case.h5"), names="checkpoint_format"),
    Bad("missing-checkpoint", "--restart names a file that does not exist", "restart",
        restarting("nowhere.h5"), names="no such file"),
    Bad("restart-latest-without-checkpoints", "--restart latest into an output folder that has none", "restart",
        restarting("latest"), names="no usable checkpoint"),
    Bad("checkpoint-of-other-physics", "the checkpoint was written with physics.c0 = 1.5, the case says 2",
        "restart.physics", restarting(change=setting("physics.c0", 2.0)), names="'physics'"),
    Bad("checkpoint-of-other-inlets", "the checkpoint's inlet had another flow rate", "restart.inlets",
        restarting(change=setting("inlets.0.flow_rate", 1e-7)), names="'inlets'"),
]


def entry_params():
    return [pytest.param(b, id=b.name, marks=[pytest.mark.xfail(strict=True, reason=b.bug)] if b.bug else [])
            for b in BAD_INPUTS]


def test_the_catalogue_is_large_and_its_names_unique():
    names = [b.name for b in BAD_INPUTS]
    assert len(names) == len(set(names)) and len(names) >= 45


# --- running a case ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def base(tmp_path_factory):
    return write_base(tmp_path_factory.mktemp("base"))


def run_args(c, out):
    return [str(c.json), "-o", str(out), "-q"] + (["--restart", c.restart] if c.restart else [])


# fracsph-run is one MPI process here: Open MPI need not start its daemon or probe UCX, 0.4 s of
# each start (the environment's own settings win).
ONE_PROCESS_MPI = {"OMPI_MCA_ess_singleton_isolated": "1", "OMPI_MCA_pml": "ob1", "OMPI_MCA_btl": "self"}


def run_executable(c, out, cwd):
    """fracsph-run on the scene: (exit code, stderr). A hang past EXE_TIMEOUT_S fails the test."""
    env = {**ONE_PROCESS_MPI, **os.environ, "OMP_NUM_THREADS": "1"}
    try:
        r = subprocess.run([EXE] + run_args(c, out), capture_output=True, text=True, timeout=EXE_TIMEOUT_S, cwd=cwd,
                           env=env)
    except subprocess.TimeoutExpired:
        pytest.fail(f"fracsph-run hung (no exit within {EXE_TIMEOUT_S} s)")
    return r.returncode, r.stderr


def run_in_process(c, out):
    """`fracsph run`'s call (cli._run) in this process: the CaseError, or None if it ran."""
    try:
        _fracsph.run_case_file(str(c.json), out_dir=str(out), restart=c.restart or "", quiet=True,
                               program="fracsph run")
    except CaseError as e:
        return e
    return None


def test_the_base_case_runs_and_restarts(base, tmp_path):
    """Every entry is one mutation of this case: unmutated, it runs, and continues its checkpoint."""
    c = Scene(tmp_path / "case", base)
    code, err = run_executable(c, tmp_path / "out", tmp_path)
    assert code == 0, err
    c.restart = str(c.checkpoint)
    assert run_in_process(c, tmp_path / "restarted") is None
    assert (tmp_path / "restarted" / "walls.h5").exists()


@pytest.mark.parametrize("bad", entry_params())
def test_catalogue(bad, base, tmp_path, capsys):
    c = Scene(tmp_path / "case", base)
    bad.mutate(c)
    before = c.listing()
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    out = tmp_path / "out"
    # The executable first: a crash or a hang there fails the test before this process risks it.
    code, err = run_executable(c, out, cwd)
    assert code == 2, f"fracsph-run exit code {code} (2 expected); stderr:\n{err}"
    lines = [line for line in err.splitlines() if line.startswith(EXE_PREFIX)]
    assert len(lines) == 1, err
    assert bad.named in lines[0], lines[0]
    assert not out.exists(), "fracsph-run wrote the output folder"
    assert c.listing() == before and not list(cwd.iterdir()), "fracsph-run wrote files"

    e = run_in_process(c, out)
    assert e is not None, "the Python front end ran the case"
    assert e.key == bad.key, f"CaseError.key {e.key!r}, expected {bad.key!r}: {e}"
    assert bad.named in str(e), str(e)
    assert EXE_PREFIX + str(e).splitlines()[0] == lines[0], "the two front ends say different things"
    assert not out.exists(), "the Python front end wrote the output folder"

    capsys.readouterr()
    assert cli.main(["run"] + run_args(c, out)) == 2
    assert capsys.readouterr().err.startswith("fracsph: bad input: " + str(e).splitlines()[0])
    assert not out.exists() and c.listing() == before


# --- the catalogue as docs/bad-inputs.md lists it --------------------------------------------------

def _placeholders(text, folder, out):
    """The message as the page shows it: CASE_DIR for the case's folder, OUT for the output
    folder, HASH for a checkpoint's checksums (they depend on the state the base case's two steps
    reach)."""
    for place, name in ((out, "OUT"), (folder, CASE_DIR)):
        for f in sorted({str(place), os.path.realpath(place)}, key=len, reverse=True):
            text = text.replace(f, name)
    return re.sub(r"checksum \S+ does not match the stored \S+", "checksum HASH does not match the stored HASH", text)


def catalogue_rows():
    """(name, what is wrong, key, the line fracsph-run prints, bug) of each catalogue entry. The
    line comes from the Python front end in-process (test_catalogue checks that fracsph-run prints
    the same); an entry with a known bug is not run (it may crash): its line is None."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        base_dir = write_base(Path(tmp) / "base")
        for k, bad in enumerate(BAD_INPUTS):
            line = None
            if not bad.bug:
                c = Scene(Path(tmp) / f"case{k}", base_dir)
                bad.mutate(c)
                out = Path(tmp) / f"out{k}"
                e = run_in_process(c, out)
                line = EXE_PREFIX + _placeholders(str(e).splitlines()[0], c.dir, out) if e else "(accepted)"
            rows.append((bad.name, bad.what, bad.key, line, bad.bug))
    return rows


# --- properties ----------------------------------------------------------------------------------

FUZZ = settings(max_examples=60, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
SCHEMA = fracsph.schema()
SECTIONS = ["physics", "domain", "time", "neighbors", "output"]


@pytest.fixture(scope="module")
def base_doc(base):
    doc = json.loads((base / "case.json").read_text())
    doc["particles"] = str(base / "case.h5")
    return doc


def _key_name(section, key):
    return f"inlets[0].{key}" if section == "inlet" else f"{section}.{key}"


def _at(doc, section):
    return doc["inlets"][0] if section == "inlet" else doc[section]


def _bounds(spec):
    text = spec["range"]
    if "," not in text or text[0] not in "[(":
        return None
    lo, hi = (float(v) for v in text[1:-1].split(", "))
    return lo, text[0] == "(", hi, text[-1] == ")"


def _out_of_range(spec, integer):
    """Values beyond the key's published range (none if it has no bound)."""
    b = _bounds(spec)
    if b is None:
        return None
    lo, lo_open, hi, hi_open = b
    cast = int if integer else float
    options = []
    if math.isfinite(lo):
        below = (st.integers(1, 10 ** 6).map(lambda d: int(lo) - d) if integer
                 else st.floats(1e-9, 1e12).map(lambda d: lo - d * max(1.0, abs(lo))))
        options.append(below.filter(lambda v: v < lo))
        if lo_open:
            options.append(st.just(cast(lo)))
    if math.isfinite(hi):
        above = (st.integers(1, 2 ** 70).map(lambda d: int(hi) + d) if integer
                 else st.floats(1e-9, 1e12).map(lambda d: hi + d * max(1.0, abs(hi))))
        options.append(above.filter(lambda v: v > hi))
        if hi_open:
            options.append(st.just(cast(hi)))
    return st.one_of(options) if options else None


NOT_NUMBERS = st.one_of(st.text(max_size=5), st.booleans(), st.lists(st.floats(-1, 1), max_size=3),
                        st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))


def _bad_values(spec):
    """A strategy of values the key must refuse."""
    t = spec["type"]
    if t in ("a number", "an integer"):
        wrong = [NOT_NUMBERS]
        if t == "an integer":
            wrong.append(st.floats(-1e6, 1e6).filter(lambda v: v != int(v)) | st.integers(1, 10 ** 6).map(float))
        beyond = _out_of_range(spec, t == "an integer")
        return st.one_of(wrong + ([beyond] if beyond is not None else []))
    if t == "true or false":
        return st.one_of(st.integers(), st.floats(allow_nan=False, allow_infinity=False), st.text(max_size=5),
                         st.lists(st.booleans(), max_size=3))
    if t in ("a list of 3 numbers", "a list of 3 booleans"):
        item = st.floats(-1, 1) if t == "a list of 3 numbers" else st.booleans()
        other = st.text(max_size=3) if t == "a list of 3 numbers" else st.integers(0, 1)
        return st.one_of(st.lists(item, max_size=2), st.lists(item, min_size=4, max_size=6),
                         st.tuples(item, item, other).map(list), st.floats(-1, 1), st.booleans(), st.text(max_size=5))
    assert t == "a string", t
    non_strings = st.one_of(st.integers(), st.booleans(), st.lists(st.text(max_size=3), max_size=2))
    if spec["range"] != "(-inf, inf)":
        choices = spec["range"].split(",")
        return st.one_of(non_strings, st.text(max_size=12).filter(lambda s: s not in choices))
    return non_strings


SCHEMA_KEYS = sorted((section, key) for section in SECTIONS + ["inlet"] for key in SCHEMA[section])
REQUIRED_KEYS = [sk for sk in SCHEMA_KEYS if SCHEMA[sk[0]][sk[1]]["required"]]


def _refuse_in_process(doc, folder, expected_key, names=None):
    """Writes doc as a case file and runs it through `fracsph run`'s call: refused with a
    CaseError whose key is expected_key and whose message names it (or `names`), and nothing
    written."""
    path = Path(folder) / "case.json"
    path.write_text(json.dumps(doc))
    out = Path(folder) / "out"
    c = SimpleNamespace(json=path, restart=None)
    e = run_in_process(c, out)
    assert e is not None, f"accepted: {json.dumps(doc)[:300]}"
    assert e.key == expected_key, f"CaseError.key {e.key!r}, expected {expected_key!r}: {e}"
    assert (names or expected_key) in str(e), str(e)
    assert not out.exists()


@FUZZ
@given(data=st.data())
def test_a_bad_value_for_any_schema_key_is_refused_naming_it(base_doc, data):
    section, key = data.draw(st.sampled_from(SCHEMA_KEYS), label="key")
    value = data.draw(_bad_values(SCHEMA[section][key]), label="value")
    doc = json.loads(json.dumps(base_doc))
    _at(doc, section)[key] = value
    with tempfile.TemporaryDirectory() as tmp:
        _refuse_in_process(doc, tmp, _key_name(section, key))


@settings(FUZZ, max_examples=len(REQUIRED_KEYS))
@given(data=st.data())
def test_a_missing_required_key_is_refused_naming_it(base_doc, data):
    section, key = data.draw(st.sampled_from(REQUIRED_KEYS), label="key")
    doc = json.loads(json.dumps(base_doc))
    if data.draw(st.booleans(), label="as null"):
        _at(doc, section)[key] = None
    else:
        del _at(doc, section)[key]
    with tempfile.TemporaryDirectory() as tmp:
        _refuse_in_process(doc, tmp, _key_name(section, key))


KEY_TEXT = st.text(st.characters(blacklist_categories=("Cs", "Cc")), min_size=1, max_size=16)
TOP_KEYS = ["format", "version", "physics", "domain", "time", "neighbors", "output", "inlets", "particles"]


@FUZZ
@given(where=st.sampled_from(["top"] + SECTIONS + ["inlet"]), name=KEY_TEXT, value=st.integers() | st.text(max_size=3))
def test_an_unknown_key_anywhere_is_refused_naming_it(base_doc, where, name, value):
    known = TOP_KEYS if where == "top" else list(SCHEMA[where])
    if name in known:
        return
    doc = json.loads(json.dumps(base_doc))
    (doc if where == "top" else _at(doc, where))[name] = value
    with tempfile.TemporaryDirectory() as tmp:
        _refuse_in_process(doc, tmp, name if where == "top" else _key_name(where, name))


JSON_VALUES = st.recursive(st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False, allow_infinity=False)
                           | st.text(max_size=4),
                           lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=4), inner,
                                                                                        max_size=3),
                           max_leaves=8)


@FUZZ
@given(data=st.data())
def test_any_json_value_for_any_key_is_accepted_or_refused_with_a_case_error(base_doc, data):
    """Whatever JSON value a key gets, the reader accepts it or raises a CaseError whose message
    names its key: never another exception."""
    section, key = data.draw(st.sampled_from(SCHEMA_KEYS), label="key")
    value = data.draw(JSON_VALUES, label="value")
    doc = json.loads(json.dumps(base_doc))
    _at(doc, section)[key] = value
    try:
        _fracsph.normalize_case(json.dumps(doc))
    except CaseError as e:
        assert e.key and e.key in str(e), (e.key, str(e))


def _particles_copy(base, folder):
    doc = json.loads((base / "case.json").read_text())
    shutil.copy(base / "case.h5", Path(folder) / "case.h5")
    doc["particles"] = "case.h5"
    return doc


FIELDS = {"position": 3, "velocity": 3, "mass": 1, "density": 1}


@FUZZ
@given(field=st.sampled_from(sorted(FIELDS)), row=st.integers(0, 10 ** 6), column=st.integers(0, 2),
       value=st.sampled_from([math.nan, math.inf, -math.inf]))
def test_a_non_finite_particle_value_is_refused_naming_its_field(base, field, row, column, value):
    with tempfile.TemporaryDirectory() as tmp:
        doc = _particles_copy(base, tmp)
        with h5py.File(Path(tmp) / "case.h5", "r+") as f:
            data = f["particles"][field][()]
            row %= len(data)
            if FIELDS[field] == 1:
                data[row] = value
            else:
                data[row, column] = value
            f["particles"][field][...] = data
        _refuse_in_process(doc, tmp, f"particles.{field}", names=f"{field} = ")


@FUZZ
@given(cut=st.floats(0.0, 1.0, exclude_max=True))
def test_a_truncated_particle_file_is_refused(base, cut):
    with tempfile.TemporaryDirectory() as tmp:
        doc = _particles_copy(base, tmp)
        h5 = Path(tmp) / "case.h5"
        data = h5.read_bytes()
        h5.write_bytes(data[: int(cut * len(data))])
        _refuse_in_process(doc, tmp, "particles", names=str(h5))


@settings(FUZZ, max_examples=30)
@given(cut=st.floats(0.0, 1.0, exclude_max=True))
def test_a_truncated_checkpoint_is_refused(base, cut):
    with tempfile.TemporaryDirectory() as tmp:
        c = Scene(tmp, base)
        c.checkpoint.write_bytes(c.checkpoint.read_bytes()[: int(cut * c.checkpoint.stat().st_size)])
        c.restart = str(c.checkpoint)
        out = Path(tmp) / "out"
        e = run_in_process(c, out)
        assert e is not None and e.key == "restart", e
        assert "refused" in str(e) and not out.exists()


def _flip(data, flips):
    b = bytearray(data)
    for position, value in flips:
        b[position % len(b)] = value
    return bytes(b)


FLIPS = st.lists(st.tuples(st.integers(0, 2 ** 20), st.integers(0, 255)), min_size=1, max_size=4)


@settings(FUZZ, max_examples=25)
@given(flips=FLIPS)
def test_a_damaged_particle_file_is_refused_or_read(base, flips):
    """Bytes of the particle file overwritten (most land in data: no checksum can tell): the case
    is refused naming the particle file or a dataset, or it runs; never another error."""
    with tempfile.TemporaryDirectory() as tmp:
        doc = _particles_copy(base, tmp)
        h5 = Path(tmp) / "case.h5"
        h5.write_bytes(_flip(h5.read_bytes(), flips))
        (Path(tmp) / "case.json").write_text(json.dumps(doc))
        c = SimpleNamespace(json=Path(tmp) / "case.json", restart=None)
        try:
            e = run_in_process(c, Path(tmp) / "out")
        except fracsph.SimulationError:
            return      # a damaged value the reader cannot tell from a real one, stopped by a guard
        if e is not None:
            assert e.key == "particles" or e.key.startswith("particles."), e
            assert not (Path(tmp) / "out").exists()


@settings(FUZZ, max_examples=25)
@given(flips=FLIPS)
def test_a_damaged_checkpoint_is_refused(base, flips):
    """Bytes of the checkpoint overwritten: refused (its checksum covers the state) unless they
    fell where nothing is read; never another error."""
    with tempfile.TemporaryDirectory() as tmp:
        c = Scene(tmp, base)
        c.checkpoint.write_bytes(_flip(c.checkpoint.read_bytes(), flips))
        c.restart = str(c.checkpoint)
        e = run_in_process(c, Path(tmp) / "out")
        if e is not None:
            assert e.key == "restart" and "refused" in str(e), e
            assert not (Path(tmp) / "out").exists()
