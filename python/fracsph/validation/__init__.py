"""Validation cases: each builds its scene through the public API at several resolutions, compares
with an analytic reference and reports error against run time (JSON + PNG).

    fracsph validate poiseuille --out DIR          # full study
    fracsph validate poiseuille --out DIR --quick  # coarsest resolution only (what CI runs)
"""
import difflib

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
    "decomposition": decomposition.decomposition,
    "reproducibility": reproducibility.reproducibility,
}
#: Cases that take a list of rank counts (--ranks).
TAKES_RANKS = {"decomposition", "reproducibility"}
#: Cases whose runs can go side by side in separate processes (--workers).
TAKES_WORKERS = {"sessile"}
#: Cases that can run a quarter of an axisymmetric scene with two mirror planes (--symmetry).
TAKES_SYMMETRY = {"sessile"}


def run(name, out_dir, quick=False, plot=True, ranks=None, workers=None, symmetry=None):
    """Runs validation case `name`, writes out_dir/<name>.json (and .png); returns the report.
    `ranks` (a list of rank counts) only for the cases in TAKES_RANKS; `workers` (processes
    running its runs side by side) only for those in TAKES_WORKERS; `symmetry` ("quarter" or
    "none") only for those in TAKES_SYMMETRY."""
    if name not in CASES:
        close = difflib.get_close_matches(name, list(CASES), n=1)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        raise CaseError(f"unknown validation case '{name}'{hint} Known: {', '.join(sorted(CASES))}",
                        key="validate", value=name, allowed=", ".join(sorted(CASES)))
    extra = {}
    for option, value, takes in (("ranks", ranks, TAKES_RANKS), ("workers", workers, TAKES_WORKERS),
                                 ("symmetry", symmetry, TAKES_SYMMETRY)):
        if value is None:
            continue
        if name not in takes:
            raise CaseError(f"--{option} is for {', '.join(sorted(takes))}, not '{name}'", key=option,
                            value=str(value), allowed="only with " + ", ".join(sorted(takes)))
        extra[option] = value
    return CASES[name](out_dir, quick=quick, plot=plot, **extra)
