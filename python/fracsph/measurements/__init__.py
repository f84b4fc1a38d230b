"""Scenes and their measurements, which the calibration and the validation cases run.

Each module builds one kind of scene through the public API, brings it to the state its
measurement reads (fracsph.protocols) and measures it; the validation cases compare the numbers
with fracsph.references, the calibration fits the pair-force strengths to them.

    free_drops      a free cohesive drop at its equilibrium density (free_drop), its figures over
                    a run (observe), and the paper's low-res parameter set with s_ff ~ dx
                    (low_res_physics)
    films           the Kirkwood-Buff tension of a periodic film (measure_film), of the paper's
                    parameter sets or a stored calibration (physics_for, run_one)
    laplace_drops   the inside pressure of a free drop, P_in R / 2 (run_one)
    contact_angles  the spherical-cap angle of a small drop on a wall, from its centroid
                    (run_ratio, measure_angle)
    sessile_drops   a sessile drop under gravity, started as its Young-Laplace shape: its apex
                    height and the angle it stands at (run_drop)
    hydrostatic_columns  a water column on a wall, without cohesion (run_one) or with a stored
                    calibration (run_cohesive): its bottom pressure against its weight
"""
from . import contact_angles, films, free_drops, hydrostatic_columns, laplace_drops, sessile_drops

__all__ = ["contact_angles", "films", "free_drops", "hydrostatic_columns", "laplace_drops", "sessile_drops"]
