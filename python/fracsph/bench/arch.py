"""Which code this build runs, and whether it is the fastest on this machine.

The build chose its compiler flags on the machine that built it (cmake/FracsphArch.cmake:
FRACSPH_ARCH=auto compiles the pair-loop probe, cpp/probe/pair_loop_probe.cpp, for the portable,
x86-64-v3 and native flags, runs them and keeps the fastest). It installs beside the module what
it chose (build_info.json) and the probe compiled with the chosen flags and with the portable
ones. `side_by_side()` runs those two here, interleaved, and `fracsph bench tank` prints the
result and fails loudly when the chosen code is the slower: a wheel built elsewhere, or a CPU
where -march=native code runs slower than portable code (issue 23 measured such a machine).
"""
from __future__ import annotations

import json
import os
import re
import subprocess

from .. import _fracsph
from ..errors import SimulationError

#: The chosen code is "slower than portable" below this share of the portable probe's rate:
#: the probes' best-of-ROUNDS rates scatter by about 2 % on an idle machine.
NOT_SLOWER = 0.97
ROUNDS = 3
SECONDS_PER_PASS = 0.15


def _package_dir():
    return os.path.dirname(os.path.abspath(_fracsph.__file__))


def build_info():
    """What the build chose: arch (portable, x86-64-v3 or native), arch_flags, arch_requested
    (FRACSPH_ARCH), arch_probe (the rates the build measured, or why it did not), compiler and
    build_type; {"arch": "unknown"} for a module installed without its build_info.json."""
    path = os.path.join(_package_dir(), "build_info.json")
    if not os.path.exists(path):
        return {"arch": "unknown", "arch_flags": None, "arch_probe": f"no {path}"}
    with open(path) as f:
        return json.load(f)


def _run_probe(flavour, name):
    exe = os.path.join(_package_dir(), f"fracsph-probe-{flavour}")
    if not os.path.exists(exe):
        return None
    try:
        out = subprocess.run([exe, name, str(SECONDS_PER_PASS)], capture_output=True, text=True, timeout=120,
                             env={**os.environ, "OMP_NUM_THREADS": "1"})
    except subprocess.TimeoutExpired as err:
        raise SimulationError(f"the {flavour} pair-loop probe ({exe}) did not finish in {err.timeout:g} s") from err
    found = dict(re.findall(r"(\w+)=(\S+)", out.stdout)) if out.returncode == 0 else {}
    if "step" not in found:
        raise SimulationError(f"the {flavour} pair-loop probe ({exe}) failed: exit {out.returncode}, "
                              f"{(out.stderr or out.stdout).strip()[-300:]}")
    return found


def side_by_side(rounds=ROUNDS):
    """The installed probes of the chosen and of the portable flags, run here interleaved
    `rounds` times on one thread; each one's best rate [pair evaluations/s] per pass and for a
    step's mix. Returns {"arch", "arch_flags", "chosen": {...}, "portable": {...}, "ratio",
    "same_code", "sums_rel_difference"}, or None when the probes are not installed (a build
    tree). A portable build's two probes are the same code: it runs one round of each."""
    info = build_info()
    same_code = not info.get("arch_flags")
    best = {}
    sums = {}
    for _ in range(1 if same_code else int(rounds)):
        for flavour in ("chosen", "portable"):
            found = _run_probe(flavour, info.get("arch", "unknown") if flavour == "chosen" else "portable")
            if found is None:
                return None
            rates = {k: float(found[k]) for k in ("density", "force", "cohesion", "step")}
            kept = best.setdefault(flavour, rates)
            for k, v in rates.items():
                kept[k] = max(kept[k], v)
            sums[flavour] = [float(v) for v in found["sums"].split(",")]
    ratio = best["chosen"]["step"] / best["portable"]["step"]
    # The flags may change the arithmetic a little (GCC contracts a * b + c into an FMA where the
    # target has one: C++'s default -ffp-contract=fast), not the physics.
    difference = max(abs(a - b) / max(abs(b), 1e-300) for a, b in zip(sums["chosen"], sums["portable"]))
    return {"arch": info.get("arch"), "arch_flags": info.get("arch_flags"), "arch_probe_at_build": info.get("arch_probe"),
            "chosen": best["chosen"], "portable": best["portable"], "ratio": ratio, "same_code": same_code,
            "sums_rel_difference": difference, "rounds": 1 if same_code else int(rounds)}


def describe(result):
    """One line for the bench's output."""
    if result is None:
        return "arch: the pair-loop probes are not installed beside the module (a build tree): not compared"
    return (f"arch: built for '{result['arch']}' ({result['arch_flags'] or 'no -march'}); pair-loop probe, one "
            f"thread, best of {result['rounds']}: chosen {result['chosen']['step']:.3e} pair evaluations/s, portable "
            f"{result['portable']['step']:.3e}: {result['ratio']:.2f}x"
            + (" (the same code)" if result["same_code"] else "")
            + f"; their sums differ by {result['sums_rel_difference']:.1e} (relative)")


def check(result, not_slower=NOT_SLOWER):
    """Raises SimulationError, saying what to do, when the chosen code runs slower than the
    portable code here (ratio under `not_slower`): this build is then the wrong one for this CPU."""
    if result is None or result["same_code"] or result["ratio"] >= not_slower:
        return
    raise SimulationError(
        f"fracsph bench: this build's code ('{result['arch']}', {result['arch_flags']}) runs the pair-loop probe at "
        f"{result['ratio']:.2f} of the portable code's rate on this machine ({result['chosen']['step']:.3e} against "
        f"{result['portable']['step']:.3e} pair evaluations/s): rebuild here (pip install . chooses on the machine "
        f"it builds on) or with -C cmake.define.FRACSPH_ARCH=portable")
