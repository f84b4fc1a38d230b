"""Validation cases: each builds its scene through the public API at several resolutions, compares
with an analytic reference and reports error against run time (JSON + PNG).

    fracsph validate poiseuille --out DIR          # full study
    fracsph validate poiseuille --out DIR --quick  # coarsest resolution only (what CI runs)
"""
from . import channel, drops, hydrostatic, laplace, pairforce_map, sessile, slab, wetting

CASES = {
    "poiseuille": channel.poiseuille,
    "couette": channel.couette,
    "hydrostatic": hydrostatic.hydrostatic,
    "slab": slab.slab,
    "laplace": laplace.laplace,
    "pair-force-map": pairforce_map.pairforce_map,
    "static-drop": drops.static_drop,
    "stability": drops.stability,
    "contact-angle": wetting.contact_angle,
    "sessile": sessile.sessile,
}


def run(name, out_dir, quick=False, plot=True):
    """Runs validation case `name`, writes out_dir/<name>.json (and .png); returns the report."""
    if name not in CASES:
        import difflib

        from ..errors import CaseError

        close = difflib.get_close_matches(name, list(CASES), n=1)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        raise CaseError(f"unknown validation case '{name}'{hint} Known: {', '.join(sorted(CASES))}",
                        key="validate", value=name, allowed=", ".join(sorted(CASES)))
    return CASES[name](out_dir, quick=quick, plot=plot)
