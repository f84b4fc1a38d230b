"""fracsph: pairwise-force SPH for water moving through unsaturated fractured rock.

The model is Kordilla, Noffz & Tartakovsky (2016) as corrected in docs/physics.md: Wendland C2
density summation, Tait EOS, symmetric pressure, Morris viscosity, frozen wall particles,
modified velocity Verlet. Compose a scene with :class:`Simulation`; all quantities are SI.
"""
from ._fracsph import __version__, get_threads, set_threads
from .config import Domain, Neighbors, Output, Physics, Time, schema
from .errors import CaseError, SimulationError
from .materials import calibrated
from .simulation import Simulation

__all__ = ["Simulation", "Physics", "Domain", "Time", "Neighbors", "Output", "CaseError",
           "SimulationError", "calibrated", "schema", "set_threads", "get_threads", "__version__"]
