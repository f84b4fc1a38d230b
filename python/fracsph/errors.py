"""Exceptions raised by fracsph.

CaseError
    Bad input: an unknown or misspelled key, a wrong type, a value outside its range, particles
    overlapping at t = 0, an unwritable output folder. Raised before step 0; nothing is written.
    ``key``, ``value`` and ``allowed`` name what to fix.
SimulationError
    A run-time guard tripped (NaN/Inf in a field, a particle left the domain, dt below its
    floor). ``report`` holds kind, rank, step, time, particle_id, field and value; the message is
    the one greppable ``FRACSPH-ERROR ...`` line also printed by ``fracsph-run``.
"""


class CaseError(ValueError):
    def __init__(self, message, key=None, value=None, allowed=None):
        super().__init__(message)
        self.key = key
        self.value = value
        self.allowed = allowed


class SimulationError(RuntimeError):
    def __init__(self, message, report=None):
        super().__init__(message)
        self.report = dict(report or {})
