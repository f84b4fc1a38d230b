"""The calibration registry: named, calibrated parameter sets of the pair-force water, by spacing.

    phys = fracsph.Physics(**fracsph.calibrated("water-pmma", dx=5e-4))

fracsph ships its own (fracsph/calibrations.json); a user's registry ($FRACSPH_CALIBRATIONS,
else ~/.local/share/fracsph/calibrations.json) overrides it entry by entry. Entries are made by
`fracsph calibrate ... --store NAME` (fracsph.calibration, which fits s_ff and s_sf by simulation).
This module is the bottom of the materials layer: it reads and writes the registry and imports
nothing of fracsph but its errors, so every scene, validation case and experiment may use it.
"""
from __future__ import annotations

import json
import os

from .errors import CaseError

#: The shipped calibration every scene, case and experiment uses unless told otherwise: water on
#: PMMA (sigma 0.07 N/m, theta 65 deg), fitted at dx = 0.5, 0.25 and 0.1 mm (docs/calibration.md).
DEFAULT_CALIBRATION = "water-pmma"


def _builtin_path():
    return os.path.join(os.path.dirname(__file__), "calibrations.json")


def user_registry_path():
    return os.environ.get("FRACSPH_CALIBRATIONS") or os.path.join(
        os.path.expanduser("~"), ".local", "share", "fracsph", "calibrations.json")


def _load(path):
    if not os.path.exists(path):
        return {}
    try:
        with open(path) as f:
            data = json.load(f)
    except (OSError, ValueError) as err:
        raise CaseError(f"calibration registry {path}: unreadable ({err})", key="calibrations", value=path,
                        allowed="a JSON file written by fracsph calibrate") from err
    return data.get("calibrations", {})


def _key(dx):
    return f"{dx:.6g}"


def store(name, result, path=None):
    """Adds `result` (from calibrate) under `name` at its dx to the user registry (atomically)."""
    path = path or user_registry_path()
    entries = _load(path)
    entries.setdefault(name, {})[_key(result["physics"]["dx"])] = result
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump({"calibrations": entries}, f, indent=2)
        f.write("\n")
    os.replace(tmp, path)
    return path


def available():
    """{name: [dx, ...]} of every stored calibration (built-in and the user's)."""
    out = {}
    for src in (_load(_builtin_path()), _load(user_registry_path())):
        for name, by_dx in src.items():
            out.setdefault(name, set()).update(float(k) for k in by_dx)
    return {k: sorted(v) for k, v in out.items()}


def entry(name, *, dx):
    """The whole stored calibration `name` at spacing `dx` [m] (the user's registry first, then
    the package's): physics, s_ff, s_sf, the measured sigma and theta, the evaluations. Raises
    CaseError naming what is stored when there is no such calibration."""
    for src in (_load(user_registry_path()), _load(_builtin_path())):
        found = src.get(name, {}).get(_key(dx))
        if found is not None:
            return found
    have = available()
    raise CaseError(f"no calibration '{name}' at dx = {dx:g} m; stored: "
                    + (", ".join(f"{k} at dx = {v}" for k, v in have.items()) or "none")
                    + f". Make one: fracsph calibrate --dx {dx:g} --store {name}",
                    key="calibration", value=f"{name}@{dx:g}", allowed=", ".join(have) or "none stored")


def calibrated(name, *, dx):
    """Physics keywords of calibration `name` at spacing `dx` [m]: pass them to fracsph.Physics."""
    found = entry(name, dx=dx)
    kw = dict(found["physics"])
    kw.update(s_ff=found["s_ff"], s_sf=found["s_sf"])
    return kw
