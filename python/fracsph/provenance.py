"""Where a result came from: core_build(), the hash of the compiled core this process loaded.

A validation report (fracsph.validation.report.write) and each sessile drop's row
(fracsph.measurements.sessile_drops.run_drop) record it, so that a report merged from jobs run
at different times can say whether they all ran the same core.
"""
from __future__ import annotations

import functools
import hashlib

from . import _fracsph


@functools.lru_cache(maxsize=None)
def core_build():
    """The first 16 hex digits of the SHA-256 of the compiled core this process loaded (the
    _fracsph extension module): which build produced a report or a row, so that a report merged
    from jobs run at different times can say whether they all ran the same core."""
    with open(_fracsph.__file__, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()[:16]
