"""Validation cases: each builds its scene through the public API at several resolutions, compares
with an analytic reference and reports error against run time (JSON + PNG).

    fracsph validate poiseuille --out DIR          # full study
    fracsph validate poiseuille --out DIR --quick  # coarsest resolution only (what CI runs)
"""
import difflib

from .. import materials
from ..errors import CaseError
from . import (
    capillary,
    channel,
    dambreak,
    decomposition,
    drops,
    hydrostatic,
    impact,
    laplace,
    pairforce_map,
    reproducibility,
    rheology,
    sessile,
    slab,
    sliding,
    structure,
    wetting,
)

CASES = {
    "poiseuille": channel.poiseuille,
    "couette": channel.couette,
    "capillary-wave": capillary.capillary_wave,
    "dam-break": dambreak.dam_break,
    "hydrostatic": hydrostatic.hydrostatic,
    "impact": impact.impact,
    "slab": slab.slab,
    "laplace": laplace.laplace,
    "pair-force-map": pairforce_map.pairforce_map,
    "static-drop": drops.static_drop,
    "stability": drops.stability,
    "contact-angle": wetting.contact_angle,
    "sessile": sessile.sessile,
    "sliding-drop": sliding.sliding_drop,
    "liquid-structure": structure.liquid_structure,
    "shear-wave": rheology.shear_wave,
    "decomposition": decomposition.decomposition,
    "reproducibility": reproducibility.reproducibility,
}
#: Cases that take a list of rank counts (--ranks).
TAKES_RANKS = {"decomposition", "reproducibility"}
#: Cases whose runs can go side by side in separate processes (--workers).
TAKES_WORKERS = {"sessile"}
#: Cases that can run a quarter of an axisymmetric scene with two mirror planes (--symmetry).
TAKES_SYMMETRY = {"sessile"}
#: Cases that judge one stored calibration, the shipped water-pmma unless --calibration names
#: another (a candidate model made by `fracsph calibrate --physics KEY=VALUE --store NAME`).
TAKES_CALIBRATION = {"capillary-wave", "impact", "liquid-structure", "sessile", "shear-wave", "sliding-drop",
                     "stability"}


def calibration_spacings(name, quick=False):
    """The spacings [m] at which case `name` (one of TAKES_CALIBRATION) runs its water."""
    spacings = {
        "capillary-wave": [r[0] for r in (capillary.QUICK_RUNS if quick else capillary.RUNS)],
        "impact": [5e-4] if quick else list(impact.RESOLUTIONS),
        "liquid-structure": [5e-4] if quick else list(structure.RESOLUTIONS),
        "sessile": [5e-4] if quick else list(sessile.RESOLUTIONS),
        "shear-wave": [5e-4] if quick else list(rheology.RESOLUTIONS),
        "sliding-drop": [r[0] for r in (sliding.QUICK_RUNS if quick else sliding.RUNS)],
        "stability": [drops.DROP_RADIUS / drops.STAB_CELLS],
    }
    return sorted(set(spacings[name]), reverse=True)


def run(name, out_dir, quick=False, plot=True, ranks=None, workers=None, symmetry=None, calibration=None):
    """Runs validation case `name`, writes out_dir/<name>.json (and .png); returns the report.
    `ranks` (a list of rank counts) only for the cases in TAKES_RANKS; `workers` (processes
    running its runs side by side) only for those in TAKES_WORKERS; `symmetry` ("quarter" or
    "none") only for those in TAKES_SYMMETRY; `calibration` (a stored calibration's name) only
    for those in TAKES_CALIBRATION."""
    if name not in CASES:
        close = difflib.get_close_matches(name, list(CASES), n=1)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        raise CaseError(f"unknown validation case '{name}'{hint} Known: {', '.join(sorted(CASES))}",
                        key="validate", value=name, allowed=", ".join(sorted(CASES)))
    extra = {}
    for option, value, takes in (("ranks", ranks, TAKES_RANKS), ("workers", workers, TAKES_WORKERS),
                                 ("symmetry", symmetry, TAKES_SYMMETRY), ("calibration", calibration, TAKES_CALIBRATION)):
        if value is None:
            continue
        if name not in takes:
            raise CaseError(f"--{option} is for {', '.join(sorted(takes))}, not '{name}'", key=option,
                            value=str(value), allowed="only with " + ", ".join(sorted(takes)))
        extra[option] = value
    if calibration is not None:
        have = materials.available()
        if calibration not in have:
            stored = ", ".join(sorted(have))
            raise CaseError(f"--calibration {calibration}: no such stored calibration; stored: {stored}. Make one: "
                            f"fracsph calibrate --store {calibration}", key="calibration", value=calibration,
                            allowed=stored)
        # Every spacing the case runs, before its first run (not after the coarse ones are done).
        missing = sorted(set(calibration_spacings(name, quick)) - set(have[calibration]), reverse=True)
        if missing:
            raise CaseError(f"--calibration {calibration}: '{name}' runs at dx = "
                            f"{', '.join(f'{dx:g}' for dx in missing)} m, where {calibration} has no entry (it has "
                            f"{', '.join(f'{dx:g}' for dx in have[calibration])}); make one: fracsph calibrate --dx "
                            f"{missing[0]:g} --store {calibration}", key="calibration", value=calibration,
                            allowed=f"a calibration stored at dx = {', '.join(f'{dx:g}' for dx in missing)}")
    return CASES[name](out_dir, quick=quick, plot=plot, **extra)
