"""Simulation: compose a scene in SI units, run it with the C++ core, read the fields.

    import fracsph
    sim = fracsph.Simulation(
        physics=fracsph.Physics(dx=5e-5, rho0=1000.0, c0=0.01, mu=1e-3, body_force=(1e-4, 0, 0)),
        domain=fracsph.Domain(lower=(0, -2e-4, 0), upper=(3e-4, 1.2e-3, 3e-4),
                              periodic=(True, False, True)))
    sim.add_fluid_block(lower=(0, 0, 0), upper=(3e-4, 1e-3, 3e-4))
    sim.add_wall_plate(axis="y", at=0.0, facing=+1)
    sim.add_wall_plate(axis="y", at=1e-3, facing=-1)
    sim.run(t_end=0.1, callback=lambda s: print(s.time), every=1000)
    v = sim.fluid.velocity            # numpy (N, 3), float64, SI

The same scene runs unchanged from the command line: ``sim.write_case("case.json")`` then
``fracsph-run case.json -o OUT`` (or ``fracsph run case.json``).
"""
from __future__ import annotations

import json
import math
import numbers
from typing import Callable, Optional

import numpy as np

from . import _fracsph, geometry, parallel
from .config import Domain, Neighbors, Output, Physics, Time
from .errors import CaseError

FLUID, WALL = 0, 1
#: One mL/min in m^3/s (the lab's unit of flow rate, used at the inlets' edge of the API).
ML_MIN = 1e-6 / 60.0


class ParticleView:
    """Read-only access to one kind of particle: ``view.position``, ``view.velocity``, ...

    Each attribute is a fresh float64 (uint64 for ``id``) numpy copy of the particles this rank
    owns (all of them on one rank; see ``Simulation.gathered`` under MPI).
    """

    FIELDS = ("position", "velocity", "velocity_extrapolated", "acceleration", "density",
              "pressure", "mass", "id", "kind")

    def __init__(self, sim, kind):
        self._sim, self._kind = sim, kind

    def __getattr__(self, name):
        if name.startswith("_") or name not in self.FIELDS:
            raise AttributeError(name)
        return self._sim._field(self._kind, name)

    def __len__(self):
        return len(self._sim._field(self._kind, "id"))


class Simulation:
    """A scene and its run. Keyword-only, SI units throughout.

    physics : Physics   domain : Domain   time : Time (optional)   neighbors : Neighbors
    output  : Output (optional; no files are written without it)
    comm    : an mpi4py communicator; default: COMM_WORLD under an MPI launcher, else one rank
              (fracsph.parallel). Every rank composes the same scene.
    """

    def __init__(self, *, physics: Physics, domain: Domain, time: Optional[Time] = None,
                 neighbors: Optional[Neighbors] = None, output: Optional[Output] = None, comm=None):
        for name, obj, cls in (("physics", physics, Physics), ("domain", domain, Domain),
                               ("time", time, Time), ("neighbors", neighbors, Neighbors),
                               ("output", output, Output)):
            if obj is not None and not isinstance(obj, cls):
                raise CaseError(f"{name} must be a fracsph.{cls.__name__}, got {type(obj).__name__}",
                                key=name, value=repr(obj), allowed=f"fracsph.{cls.__name__}")
        self.physics, self.domain = physics, domain
        self.time_control = time or Time()
        self.neighbors = neighbors or Neighbors()
        self.output = output
        self.case()  # cross-section checks (upper > lower, ...) now, not at the first run
        self.dx = float(physics.get("dx"))
        lower = np.asarray(domain.get("lower"), float)
        upper = np.asarray(domain.get("upper"), float)
        self._periodic = list(domain.get("periodic"))
        self._lower, self._upper = lower, upper
        self._pos, self._vel, self._kind, self._normal, self._depth = [], [], [], [], []
        self._s_sf = []   # per batch of walls: its own s_sf [N], or None (physics.s_sf)
        self._inlets = []
        self._engine = None
        self.comm = comm if comm is not None else parallel.world()
        self.fluid = ParticleView(self, FLUID)
        self.walls = ParticleView(self, WALL)

    # ---- composition -------------------------------------------------------------------
    def _add(self, points, kind, velocity, normals=None, depth=None, s_sf=None):
        if self._engine is not None:
            raise CaseError("particles can only be added before the first run", key="particles",
                            value="", allowed="before run()")
        if s_sf is not None and not (isinstance(s_sf, numbers.Real) and not isinstance(s_sf, bool)
                                     and math.isfinite(s_sf) and s_sf >= 0):
            raise CaseError(f"s_sf = {s_sf!r}: a wall's own solid-fluid pair-force strength must be a finite "
                            f"number >= 0 (N)", key="s_sf", value=repr(s_sf), allowed="[0, inf) N")
        v = geometry._vec3("velocity", velocity)
        pts = np.asarray(points, float).reshape(-1, 3)
        if not np.all(np.isfinite(pts)):
            raise CaseError("particle positions contain NaN or Inf", key="particles.position",
                            value="nan", allowed="finite numbers")
        self._pos.append(pts)
        self._vel.append(np.tile(v, (len(pts), 1)))
        self._kind.append(np.full(len(pts), kind, np.uint8))
        self._normal.append(np.zeros((len(pts), 3)) if normals is None else np.asarray(normals, float))
        self._depth.append(np.zeros(len(pts)) if depth is None else np.asarray(depth, float))
        self._s_sf.append(None if s_sf is None else float(s_sf))
        return len(pts)

    def _spacing(self, spacing):
        if spacing is None:
            return self.dx
        if not (isinstance(spacing, (int, float)) and spacing > 0):
            raise CaseError(f"spacing = {spacing!r}: must be > 0 (m)", key="spacing", value=repr(spacing),
                            allowed="(0, inf)")
        return float(spacing)

    def _check_periodic_fit(self, lower, upper, a):
        # A block that spans a periodic axis must tile it: its length a whole number of spacings.
        for ax in range(3):
            if not self._periodic[ax]:
                continue
            if lower[ax] <= self._lower[ax] and upper[ax] >= self._upper[ax]:
                n = (self._upper[ax] - self._lower[ax]) / a
                if abs(n - round(n)) > 1e-6:
                    raise CaseError(
                        f"domain.upper - domain.lower = {self._upper[ax] - self._lower[ax]:.6g} m along periodic "
                        f"axis {'xyz'[ax]} is {n:.6f} lattice spacings: a fluid block spanning a periodic "
                        f"axis must fit a whole number of spacings", key="domain.upper",
                        value=repr(self._upper.tolist()), allowed="lower + k spacing")

    def add_fluid_block(self, *, lower, upper, velocity=(0.0, 0.0, 0.0), spacing=None) -> int:
        """Fluid on the lattice in the box [lower, upper) [m]; returns the particle count.
        `spacing` [m] (default dx) sets the lattice; the particle mass stays rho0 dx^3, so a
        spacing of dx (rho0/rho)^(1/3) starts the fluid at density rho (see
        fracsph.analysis.equilibrium_density for cohesive fluid)."""
        a = self._spacing(spacing)
        lo, hi = geometry._vec3("lower", lower), geometry._vec3("upper", upper)
        self._check_periodic_fit(lo, hi, a)
        return self._add(geometry.lattice_block(lo, hi, a), FLUID, velocity)

    def add_fluid_sphere(self, *, center, radius, velocity=(0.0, 0.0, 0.0), spacing=None) -> int:
        """Fluid lattice sites within `radius` [m] of `center` [m] (lattice `spacing`, default dx)."""
        return self._add(geometry.lattice_sphere(center, radius, self._spacing(spacing)), FLUID, velocity)

    def add_fluid_points(self, points, *, velocity=(0.0, 0.0, 0.0)) -> int:
        """Fluid particles at explicit positions (an (N, 3) array in m)."""
        pts = np.asarray(points, float)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise CaseError(f"points must be an (N, 3) array, got shape {pts.shape}", key="points",
                            value=str(pts.shape), allowed="(N, 3)")
        return self._add(pts, FLUID, velocity)

    def add_wall_block(self, *, lower, upper, velocity=(0.0, 0.0, 0.0)) -> int:
        """Wall particles filling [lower, upper). `velocity` [m/s] moves the wall tangentially
        (it enters the viscous term; wall positions stay frozen)."""
        return self._add(geometry.lattice_block(lower, upper, self.dx), WALL, velocity)

    def add_wall_plate(self, *, axis, at, facing, layers=3, lower=None, upper=None,
                       velocity=(0.0, 0.0, 0.0), s_sf=None) -> int:
        """A flat wall whose surface is the plane `axis` = `at` [m], fluid on the `facing` side
        (+1 or -1), `layers` thick; spans the domain in the other axes unless lower/upper say.
        `s_sf` [N]: this wall's own adhesion (a coating), in place of physics.s_sf."""
        if facing not in (1, -1):
            raise CaseError(f"facing = {facing!r}: must be +1 or -1", key="facing", value=repr(facing),
                            allowed="+1, -1")
        lo = self._lower if lower is None else lower
        hi = self._upper if upper is None else upper
        pts, normals, depth = geometry.wall_plate(axis, float(at), facing, lo, hi, self.dx, layers)
        return self._add(pts, WALL, velocity, normals, depth, s_sf)

    def add_wall_points(self, points, *, normals, depth, s_sf=None) -> int:
        """Wall particles at `points` (N x 3) [m] with their surface normals into the fluid (unit)
        and their depths behind the surface [m] (the no-slip extrapolation's): for shapes built
        elsewhere (fracsph.scenes). `s_sf` [N]: their own adhesion (a coating, e.g. a hydrophobic
        grill), in place of physics.s_sf. Returns the count."""
        pts = np.asarray(points, float).reshape(-1, 3)
        n = np.asarray(normals, float).reshape(-1, 3)
        d = np.asarray(depth, float).reshape(-1)
        if len(n) != len(pts) or len(d) != len(pts):
            raise CaseError(f"add_wall_points: {len(pts)} points, {len(n)} normals, {len(d)} depths", key="normals",
                            value=f"{len(n)} rows", allowed=f"{len(pts)} rows")
        if len(pts) and not np.allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-9):
            raise CaseError("add_wall_points: normals must be unit vectors", key="normals", value="not unit",
                            allowed="|n| = 1")
        if np.any(~np.isfinite(d)) or np.any(d < 0):
            raise CaseError("add_wall_points: depths must be finite and >= 0 (m)", key="depth", value="negative",
                            allowed="[0, inf) m")
        return self._add(pts, WALL, (0.0, 0.0, 0.0), n, d, s_sf)

    def add_wall_box(self, *, lower, upper, layers=3, open_sides=("+z",)) -> int:
        """A container of `layers` wall layers around the inner box [lower, upper) [m]."""
        pts, normals, depth = geometry.wall_box(lower, upper, self.dx, layers, open_sides)
        return self._add(pts, WALL, (0, 0, 0), normals, depth)

    # ---- the case ----------------------------------------------------------------------
    # ---- inlets ------------------------------------------------------------------------
    def _add_inlet(self, entry, flow_rate_ml_min):
        if self._engine is not None:
            raise CaseError("inlets can only be added before the first run", key="inlets", value="",
                            allowed="before run()")
        if not (isinstance(flow_rate_ml_min, (int, float)) and math.isfinite(flow_rate_ml_min)
                and flow_rate_ml_min > 0):
            raise CaseError(f"flow_rate_ml_min = {flow_rate_ml_min!r}: must be a finite number > 0 (mL/min)",
                            key="flow_rate_ml_min", value=repr(flow_rate_ml_min), allowed="(0, inf) mL/min")
        entry["flow_rate"] = float(flow_rate_ml_min) * ML_MIN
        entry = {k: v for k, v in entry.items() if v is not None}
        self._inlets.append(entry)
        try:
            self.case()   # the inlet's keys checked now, named inlets[k].key
        except CaseError:
            self._inlets.pop()
            raise
        return len(self._inlets) - 1

    def add_tube_inlet(self, *, mouth, direction, flow_rate_ml_min, inner_diameter=1.5e-3, length=None,
                       wall_layers=3, start=0.0, stop=None, seed=0, rate_noise=0.0, rate_noise_time=0.1,
                       position_jitter=0.0, min_spacing=0.8) -> dict:
        """A tube that delivers `flow_rate_ml_min` [mL/min, the lab's unit] of fluid out of its
        `mouth` [m] along `direction`: its wall (`wall_layers` layers around a bore of
        `inner_diameter` [m], `length` [m] long, default 4 dx, closed at the back; wettable like
        every wall, through s_sf) and its source, a disc of emission sites one spacing in front of
        the cap. Particles enter from `start` to `stop` [s] at Q over the sites' cross-section
        (n dx^2) and move at that speed up to the mouth (plug flow, as a syringe pump drives it),
        only where no fluid is closer than `min_spacing` dx; mass that cannot enter
        waits (``Simulation.inlets``: backlog). `rate_noise` (relative std, correlated over
        `rate_noise_time` [s]) and `position_jitter` [dx] are seeded by `seed`.
        Returns {"inlet": its index, "center": the emission disc's centre, "wall_particles": n}."""
        dx = self.dx
        length = 4 * dx if length is None else float(length)
        if not (length >= dx):
            raise CaseError(f"length = {length!r}: a tube must be at least one spacing long (m)", key="length",
                            value=repr(length), allowed=f">= dx = {dx:g} m")
        pts, normals, depth, center = geometry.tube_wall(mouth, direction, inner_diameter, length, dx, wall_layers)
        d, _, _ = geometry.inlet_basis(direction)
        k = self._add_inlet({"kind": "tube", "center": center.tolist(), "direction": d.tolist(),
                             "inner_diameter": float(inner_diameter),
                             "drive_length": float(np.dot(geometry._vec3("mouth", mouth) - center, d)),
                             "start": float(start),
                             "stop": None if stop is None else float(stop), "seed": int(seed),
                             "rate_noise": float(rate_noise), "rate_noise_time": float(rate_noise_time),
                             "position_jitter_over_dx": float(position_jitter),
                             "min_spacing_over_dx": float(min_spacing)}, flow_rate_ml_min)
        self._add(pts, WALL, (0.0, 0.0, 0.0), normals, depth)
        return {"inlet": k, "center": center, "wall_particles": len(pts)}

    def add_area_inlet(self, *, center, edge1, edge2=(0.0, 0.0, 0.0), direction, flow_rate_ml_min, speed=None,
                       start=0.0, stop=None, seed=0, rate_noise=0.0, rate_noise_time=0.1, min_spacing=0.8) -> int:
        """A diffuse source (the lab's sponge): `flow_rate_ml_min` [mL/min] spread over the
        parallelogram center + (u - 1/2) edge1 + (v - 1/2) edge2 [m] (edge2 zero: a line), at
        positions drawn from `seed`, moving along `direction` at `speed` [m/s] (default Q over the
        area; a line counts one spacing wide). A draw closer than `min_spacing` dx to fluid or
        wall is spent and another is tried next step. Returns the inlet's index."""
        d, _, _ = geometry.inlet_basis(direction)
        return self._add_inlet({"kind": "area", "center": geometry._vec3("center", center).tolist(),
                                "edge1": geometry._vec3("edge1", edge1).tolist(),
                                "edge2": geometry._vec3("edge2", edge2).tolist(), "direction": d.tolist(),
                                "speed": None if speed is None else float(speed), "start": float(start),
                                "stop": None if stop is None else float(stop), "seed": int(seed),
                                "rate_noise": float(rate_noise), "rate_noise_time": float(rate_noise_time),
                                "min_spacing_over_dx": float(min_spacing)}, flow_rate_ml_min)

    @property
    def inlets(self) -> list:
        """Per inlet (in the order added), the same on every rank: kind, flow_rate_m3_s,
        flow_rate_ml_min, speed_m_s, sites, particle_mass_kg, due_mass_kg (rho0 Q (t - start),
        times the rate noise), emitted, injected_mass_kg, backlog_kg, blocked_steps."""
        out = self.engine.inlets()
        for row in out:
            row["flow_rate_ml_min"] = row["flow_rate_m3_s"] / ML_MIN
        return out

    @property
    def scale(self) -> dict:
        """The digital scale (``Output(scale_every=...)`` [s]): {column: numpy array} with time_s,
        outflow_kg (exact), outflow_read_ml (as a balance of ``scale_resolution_ml`` reads it;
        volume = mass / rho0), injected_kg, fluid_in_scene_kg and mass_balance_error_kg
        (M(0) + injected - in the scene - out). Also written to OUT/scale.csv."""
        return self.engine.scale()

    @property
    def mass_balance_error(self) -> float:
        """M(0) + injected - in the scene - out through the outflow faces [kg] now (collective)."""
        return self.engine.mass_balance_error()

    def particles(self) -> dict:
        """The initial particles as arrays (position, velocity, mass, density, id, kind, normal,
        depth, and s_sf [N] per particle where some wall has its own)."""
        cat = lambda parts, empty: np.concatenate(parts) if parts else empty
        pos = cat(self._pos, np.zeros((0, 3)))
        vel = cat(self._vel, np.zeros((0, 3)))
        kind = cat(self._kind, np.zeros(0, np.uint8))
        normal = cat(self._normal, np.zeros((0, 3)))
        depth = cat(self._depth, np.zeros(0))
        rho0 = float(self.physics.get("rho0"))
        rho_w = float(self.physics.get("rho_wall")) or rho0
        rho = np.where(kind == WALL, rho_w, rho0).astype(float)
        mass = rho * self.dx ** 3
        ids = np.arange(len(kind), dtype=np.uint64)
        out = {"position": pos, "velocity": vel, "mass": mass, "density": rho, "id": ids, "kind": kind,
               "normal": normal, "depth": depth}
        if any(s is not None for s in self._s_sf):
            default = float(self.physics.get("s_sf"))
            out["s_sf"] = np.concatenate([np.full(len(k), default if s is None else s) * (k == WALL)
                                          for k, s in zip(self._kind, self._s_sf)])
        return out

    def case(self, *, t_end=None, steps=None) -> dict:
        """The case document (the JSON of write_case), validated and with defaults filled in."""
        time = self.time_control.to_dict()
        if t_end is not None or steps is not None:
            time.pop("t_end", None)
            time.pop("steps", None)
            time.update(Time(t_end=t_end, steps=steps).to_dict())
        doc = {"format": "fracsph-case", "version": 1, "physics": self.physics.to_dict(),
               "domain": self.domain.to_dict(), "time": time, "neighbors": self.neighbors.to_dict(),
               "output": self.output.to_dict() if self.output else {},
               "inlets": list(getattr(self, "_inlets", []))}
        return json.loads(_fracsph.normalize_case(json.dumps(doc)))

    def _make_engine(self, doc, comm=None):
        return _fracsph.Engine(json.dumps(doc), **self.particles(), comm=comm)

    def write_case(self, path, *, t_end=None, steps=None) -> str:
        """Writes PATH (JSON) and the initial particles beside it (same name, .h5), after the whole
        case has been checked (including overlaps at t = 0). Returns the JSON path."""
        doc = self.case(t_end=t_end, steps=steps)
        check = json.loads(json.dumps(doc))
        check["output"] = {"quiet": True}
        self._make_engine(check)  # full validation (on this rank alone); writes nothing
        if parallel.rank(self.comm) == 0:
            _fracsph.save_case(str(path), json.dumps(doc), **self.particles())
        parallel.barrier(self.comm)
        return str(path)

    # ---- running -----------------------------------------------------------------------
    @property
    def engine(self):
        """The C++ engine (made, and the case fully validated, on first use)."""
        if self._engine is None:
            self._engine = self._make_engine(self.case(), self.comm)
        return self._engine

    def run(self, *, t_end: Optional[float] = None, steps: Optional[int] = None,
            callback: Optional[Callable[["Simulation"], None]] = None, every: int = 100):
        """Advances to simulated time `t_end` [s] or by `steps` steps; calls callback(sim) every
        `every` steps. Without either, uses the time control of the case."""
        if t_end is None and steps is None:
            t_end, steps = self.time_control.get("t_end"), self.time_control.get("steps")
            if t_end is None and steps is None:
                raise CaseError("run() needs t_end or steps (or Time(t_end=...) in the Simulation)",
                                key="time.t_end", value="", allowed="t_end > 0 or steps >= 0")
        if t_end is not None and steps is not None:
            raise CaseError("give either t_end or steps, not both", key="time.steps", value=repr(steps),
                            allowed="one of t_end, steps")
        if steps is not None and (int(steps) != steps or steps < 0):
            raise CaseError(f"steps = {steps!r}: must be a whole number >= 0", key="time.steps",
                            value=repr(steps), allowed="[0, inf)")
        if t_end is not None:
            Time(t_end=t_end)  # validates the value
        if callback is not None and (int(every) != every or every < 1):
            raise CaseError(f"every = {every!r}: the callback's interval must be a whole number of steps >= 1",
                            key="every", value=repr(every), allowed="[1, inf)")
        e = self.engine
        if callback is None:
            e.run_steps(int(steps)) if steps is not None else e.run_until(float(t_end))
        elif steps is not None:
            done = 0
            while done < steps:
                n = min(every, int(steps) - done)
                e.run_steps(n)
                done += n
                callback(self)
        else:
            while e.time < t_end * (1 - 1e-14):
                e.run_until(float(t_end), int(every))
                callback(self)
        e.finish_output()
        return self

    def set_fluid_velocity(self, velocity):
        """Replaces every fluid velocity [m/s], an (n, 3) array in the order `fluid.velocity`
        returns (also the half-step estimate). The simulation must have started (run once)."""
        if self._engine is None:
            raise CaseError("set_fluid_velocity: the simulation has not started; give velocities to add_fluid_*",
                            key="velocity", value="before the first run", allowed="after run()")
        self._engine.set_fluid_velocity(np.asarray(velocity, float))

    def set_viscosity(self, mu):
        """Changes the dynamic viscosity to `mu` [Pa s] from the next step on (before the first
        run it is the same as Physics(mu=...)). The case description and checkpoints record the
        new value, so `write_case` after it writes the case as it now runs."""
        self.physics = Physics(**{**self.physics.to_dict(), "mu": mu})   # validates mu
        if self._engine is not None:
            self._engine.set_viscosity(float(mu))
        return self

    def checkpoint(self) -> str:
        """Writes a restart checkpoint into OUT/checkpoints (needs an Output directory); returns
        its path. `fracsph run CASE.json -o OUT --restart latest` (or fracsph-run) continues from
        it bitwise at the same thread count."""
        if self._engine is None:
            raise CaseError("checkpoint: the simulation has not started", key="checkpoint", value="before run()",
                            allowed="after run()")
        return self._engine.write_checkpoint()

    def resume(self, checkpoint="latest"):
        """Continues from a restart checkpoint instead of from the composed particles: "latest"
        (the newest usable one in OUT/checkpoints; needs an Output directory) or a checkpoint
        file. Call it before the first run, on a simulation composed with the same domain and
        neighbours (CaseError otherwise); its particles, time, step and physics (with the
        viscosity set_viscosity left, so a schedule of viscosities continues where it was) are
        the checkpoint's. Returns the restart notes (which file; newer ones refused and why), or
        None when "latest" finds no checkpoint, so that a long scene written as

            if sim.resume() is None: <compose from scratch>

        picks up wherever it was killed. Checkpoints are written by sim.checkpoint() or every
        Output(checkpoint_every_steps=N) steps. Under MPI every rank calls it."""
        if self._engine is not None:
            raise CaseError("resume: the simulation has already started", key="resume", value=repr(checkpoint),
                            allowed="before the first run()")
        directory = self.output.get("directory") if self.output else None
        if checkpoint == "latest" and not directory:
            raise CaseError("resume('latest') needs an Output directory to look for checkpoints in",
                            key="output.directory", value="", allowed="a folder")
        path, saved, notes = _fracsph.checkpoint_case(str(checkpoint), directory or "")
        if not path:
            return None
        # The run continues only if it is this run: every physics key but the viscosity (which a
        # schedule changes with set_viscosity) must be the composed one.
        then, now = json.loads(saved)["physics"], self.case()["physics"]
        for key in sorted(set(then) | set(now)):
            if key != "mu" and then.get(key) != now.get(key):
                raise CaseError(f"resume: checkpoint {path} was written with physics.{key} = {then.get(key)!r}, "
                                f"this simulation has {now.get(key)!r}: a resume continues the same run",
                                key=f"physics.{key}", value=repr(now.get(key)), allowed=repr(then.get(key)))
        self.physics = Physics(**then)
        self._engine, more = _fracsph.restart_engine(json.dumps(self.case()), path, comm=self.comm)
        return list(notes) + list(more)

    def relax(self, *, steps, every=10):
        """Settles a scene: runs `steps` steps and removes all fluid velocity every `every` steps
        (kinetic-energy damping; time advances). Use it to let a lattice start find its
        equilibrium shape before measuring; returns self."""
        for _ in range(max(1, steps // every)):
            self.run(steps=every)
            self.set_fluid_velocity(np.zeros((self._engine.n_fluid, 3)))
        return self

    # ---- state -------------------------------------------------------------------------
    def gathered(self, *fields) -> dict:
        """Every rank's fluid, sorted by id: {field: array} on rank 0, {} on the others. Collective
        under MPI (every rank calls it); on one rank, the fluid sorted by id."""
        return self.engine.gather_fluid(list(fields or ParticleView.FIELDS))

    def everywhere(self, *fields) -> dict:
        """Every rank's fluid sorted by id, on every rank ({field: array}): for analyses that must
        see the whole fluid and give every rank the same answer. Collective under MPI."""
        g = self.gathered(*fields)
        if self.comm is not None:
            g = self.comm.bcast(g, root=0)
        return g

    @property
    def rank(self) -> int:
        """This process's rank (0 on one rank)."""
        return parallel.rank(self.comm)

    def _field(self, kind, name):
        if self._engine is not None:
            return self._engine.fluid(name) if kind == FLUID else self._engine.walls(name)
        p = self.particles()
        if name not in p:
            raise KeyError(f"field '{name}' exists once the simulation has started")
        return p[name][p["kind"] == kind]

    @property
    def time(self) -> float:
        return self._engine.time if self._engine else 0.0

    @property
    def step(self) -> int:
        return self._engine.step_count if self._engine else 0

    @property
    def dt(self) -> float:
        return self._engine.dt if self._engine else 0.0

    @property
    def outflow(self) -> dict:
        """Fluid that has left through the outflow faces (``Domain(outflow_lower=...,
        outflow_upper=...)``) so far, on all ranks: per face ``'x-'``, ``'x+'``, ..., ``'z+'`` a dict
        of ``particles`` and ``mass_kg``, and the totals ``particles`` and ``mass_kg``. Sampled
        against ``time`` it is the digital scale under a fracture."""
        if self._engine is None:
            faces = {f: {"particles": 0, "mass_kg": 0.0} for f in ("x-", "x+", "y-", "y+", "z-", "z+")}
            return {**faces, "particles": 0, "mass_kg": 0.0}
        return self._engine.outflow()
