"""Analyses of a running or finished simulation, in SI units.

pressure(sim)               mechanical pressure of a periodic bulk: mean EOS pressure plus the pair
                            virial / 3V (physics.md s3: "pressure = EOS pressure + pair virial")
local_stress(sim)           per fluid particle, the diagonal of the mechanical stress of the SPH
                            pressure and pair forces (its mean: the local pressure)
kirkwood_buff(sim, area)    surface tension of a film normal to z from the virial of all pair
                            forces (SPH pressure force and pair force), and its normal stress
equilibrium_density(phys)   density at which a cohesive bulk has zero pressure, by bisection on
                            the lattice spacing: start fluid there or it contracts at t = 0
nearest_neighbour_distances(p)  each point's distance to its nearest other one (k-d tree)
nearest_neighbour_stats(p)  their minimum and 1st percentile
read_frame(path)            one output frame as a dict of numpy arrays plus its attributes
outflow_series(out_dir)     the fluid that has left through the outflow faces by each frame of a
                            run's output folder: the digital scale against time
"""
from __future__ import annotations

import glob
import json
import os

import numpy as np
from scipy.spatial import cKDTree

from ._fracsph import get_threads
from .config import Domain, Output
from .errors import CaseError
from .simulation import Simulation


def _virial(sim):
    v = sim.engine.virial()
    return np.array(v["pressure"]), np.array(v["pair"])


def local_stress(sim):
    """Per fluid particle (the order of sim.fluid), the diagonal (xx, yy, zz) of the mechanical
    stress [Pa] of the SPH pressure and pair forces between fluid particles: (rho_i / m_i) times
    the particle's virial shares. The mean over axis 1 is its mechanical pressure (the Laplace
    drop's core); the zz column alone is the normal stress on horizontal planes (the column)."""
    e = sim.engine
    shares = e.pressure_virial_per_particle() + e.pair_virial_per_particle()
    return (sim.fluid.density / sim.fluid.mass)[:, None] * shares


def pressure(sim, volume=None):
    """Mechanical pressure [Pa] of a periodic bulk: EOS part and pair-virial part, and their sum."""
    if volume is None:
        lo = np.asarray(sim.domain.get("lower"), float)
        hi = np.asarray(sim.domain.get("upper"), float)
        volume = float(np.prod(hi - lo))
    w_press, w_pair = _virial(sim)
    p_eos = float(w_press.sum() / (3 * volume))
    p_pair = float(w_pair.sum() / (3 * volume))
    return {"eos_pa": p_eos, "pair_pa": p_pair, "total_pa": p_eos + p_pair,
            "mean_particle_pressure_pa": float(np.mean(sim.fluid.pressure))}


def kirkwood_buff(sim, area):
    """Surface tension [N/m] of a film normal to z with two free surfaces, periodic in x and y:
    sigma = (1/2A) sum over pairs (F_ij/r)(z^2 - (x^2 + y^2)/2). Also the normal stress sum
    W_zz / A [N/m] (zero in mechanical equilibrium) and the split into the two force kinds."""
    w_press, w_pair = _virial(sim)

    def tension(w):
        return float((w[2] - 0.5 * (w[0] + w[1])) / (2.0 * area))

    return {"sigma_n_m": tension(w_press + w_pair), "sigma_pressure_part": tension(w_press),
            "sigma_pair_part": tension(w_pair), "normal_stress_n_m": float((w_press[2] + w_pair[2]) / area)}


def _bulk(physics, spacing, cells):
    length = cells * spacing
    sim = Simulation(physics=physics, domain=Domain(lower=(0, 0, 0), upper=(length,) * 3, periodic=(True,) * 3),
                     output=Output(quiet=True))
    sim.add_fluid_block(lower=(0, 0, 0), upper=(length,) * 3, spacing=spacing)
    return sim


# equilibrium_density's answers in this process, by everything they depend on (see there).
_EQUILIBRIA = {}


def equilibrium_density(physics, *, cells=10, tol=1e-4, pressure_pa=0.0):
    """Density [kg/m^3] at which a periodic bulk lattice of this physics has the total pressure
    (EOS + pair virial) `pressure_pa` (0: the free liquid; 2 sigma / R: the inside of a drop of
    radius R), found by bisection on the lattice spacing (mass stays rho0 dx^3). Returns
    {"density", "spacing", "pressure_at_nominal_pa"}. Without a pair force the answer is the
    density at which the EOS pressure is `pressure_pa`.

    The bisection builds and evaluates about 17 periodic bulks (1.8 s for the calibrated
    water-pmma at 0.5 and 0.25 mm, one thread), and a sweep asks the same question for each of
    its drops, a test suite for each of its scenes: the answer is
    kept for the rest of the process, keyed by every physics key given, the arguments and the
    thread count (a thread count is a summation order, so a kept answer is the one a new
    bisection would give, to the bit)."""
    key = (json.dumps(physics.to_dict(), sort_keys=True), int(cells), float(tol), float(pressure_pa), get_threads())
    if key not in _EQUILIBRIA:
        _EQUILIBRIA[key] = _bisect_equilibrium(physics, cells, tol, pressure_pa)
    return dict(_EQUILIBRIA[key])


def _bisect_equilibrium(physics, cells, tol, pressure_pa):
    dx = float(physics.get("dx"))
    rho0 = float(physics.get("rho0"))
    mass = rho0 * dx ** 3

    def total(a):
        return pressure(_bulk(physics, a, cells))["total_pa"] - pressure_pa

    p_nominal = total(dx) + pressure_pa
    lo, hi = dx * 0.6, dx * 1.4       # spacings: compressed (P > target) and stretched (P < target)
    if total(lo) < 0 or total(hi) > 0:
        raise CaseError(f"equilibrium_density: the bulk pressure does not pass {pressure_pa:g} Pa between 0.6 dx "
                        "and 1.4 dx; the pair force may be too strong for this EOS (raise c0 or lower s_ff)",
                        key="physics.s_ff", value=repr(physics.get("s_ff")), allowed="weaker cohesion")
    while (hi - lo) / dx > tol:
        mid = 0.5 * (lo + hi)
        if total(mid) > 0:
            lo = mid
        else:
            hi = mid
    a = 0.5 * (lo + hi)
    return {"density": mass / a ** 3, "spacing": a, "pressure_at_nominal_pa": p_nominal}


def nearest_neighbour_distances(positions, periodic_lengths=None):
    """Each point's distance [m] to its nearest other point, (N,) float64 (inf for a lone point).
    `periodic_lengths` (3,): the box length of each periodic axis, the nearest image counting
    (inf or 0: not periodic).

    A k-d tree (scipy's cKDTree, periodic through its boxsize) finds each point's nearest
    distance and then every point within it (plus 1e-9 relative, for ties): on a lattice several
    neighbours are equally near up to round-off. Their distances are then computed from the
    positions as given, d = x_i - x_j wrapped by L rint(d / L) per periodic axis,
    sqrt(min(dx^2 + dy^2 + dz^2)): the brute-force pair loop's arithmetic, so the numbers are that
    loop's, bit for bit, whatever the tree's own round-off (the O(N^2) loop took 17 minutes on
    126 804 points)."""
    pos = np.asarray(positions, float).reshape(-1, 3)
    n = len(pos)
    if n < 2:
        return np.full(n, np.inf)
    L = np.zeros(3) if periodic_lengths is None else np.asarray(periodic_lengths, float)
    periodic = np.isfinite(L) & (L > 0)
    search, boxsize = pos, None
    if periodic.any():
        # The tree wants every periodic coordinate in [0, L); positions may stray past a periodic
        # face between list rebuilds, and np.mod can round up to L itself.
        search = pos.copy()
        wrapped = np.mod(search[:, periodic], L[periodic])
        search[:, periodic] = np.where(wrapped >= L[periodic], 0.0, wrapped)
        boxsize = np.where(periodic, L, 0.0)
    tree = cKDTree(search, boxsize=boxsize)
    nearest, _ = tree.query(search, k=2)
    candidates = tree.query_ball_point(search, nearest[:, 1] * (1 + 1e-9), return_sorted=False)
    counts = np.fromiter((len(c) for c in candidates), dtype=np.intp, count=n)
    i = np.repeat(np.arange(n), counts)
    j = np.concatenate(candidates).astype(np.intp)
    d = pos[i] - pos[j]
    d[:, periodic] -= L[periodic] * np.rint(d[:, periodic] / L[periodic])
    r2 = np.sum(d * d, axis=1)
    r2[i == j] = np.inf
    # Each point's candidates are contiguous and hold at least the point itself.
    return np.sqrt(np.minimum.reduceat(r2, np.cumsum(counts) - counts))


def nearest_neighbour_stats(positions, periodic_lengths=None):
    """Minimum and 1st percentile of nearest-neighbour distances [m] (nearest_neighbour_distances)."""
    best = nearest_neighbour_distances(positions, periodic_lengths)
    return {"min": float(best.min()), "p01": float(np.percentile(best, 1))}


def read_frame(path):
    """One frame file: {"position": (N,3), ..., "attrs": {...}, "case": dict}."""
    import h5py

    out = {}
    with h5py.File(path, "r") as f:
        for k, v in f["particles"].items():
            out[k] = v[:]
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
    out["attrs"] = attrs
    out["case"] = json.loads(attrs["case"]) if "case" in attrs else None
    return out


def outflow_series(out_dir):
    """The digital scale of a finished or running run: for each frame in OUT/frames (in order),
    its time [s] and the fluid that had left through the outflow faces by then. Returns
    {"time": (F,), "step": (F,), "particles": (F,), "mass_kg": (F,), "faces": {"z-": (F,) mass_kg,
    ...}} with one entry in "faces" per outflow face of the case. Reads attributes only."""
    import h5py

    paths = sorted(glob.glob(os.path.join(str(out_dir), "frames", "frame_*.h5")))
    if not paths:
        raise CaseError(f"no frames in {os.path.join(str(out_dir), 'frames')}", key="out_dir",
                        value=str(out_dir), allowed="an output folder with frames")
    rows = []
    for path in paths:
        with h5py.File(path, "r") as f:
            a = dict(f.attrs)
        if "outflow_mass_kg" not in a:
            raise CaseError(f"{path} has no outflow attributes: its case has no outflow faces "
                            "(domain.outflow_lower / outflow_upper)", key="domain.outflow_lower",
                            value="[false, false, false]", allowed="an outflow face")
        rows.append(a)
    faces = sorted(k[len("outflow_mass_kg_"):] for k in rows[0] if k.startswith("outflow_mass_kg_"))
    return {"time": np.array([float(r["time"]) for r in rows]),
            "step": np.array([int(r["step"]) for r in rows]),
            "particles": np.array([int(r["outflow_particles"]) for r in rows]),
            "mass_kg": np.array([float(r["outflow_mass_kg"]) for r in rows]),
            "faces": {face: np.array([float(r["outflow_mass_kg_" + face]) for r in rows]) for face in faces}}
