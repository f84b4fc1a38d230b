"""Case sections as small validated objects.

Each class mirrors one section of the case JSON (the schema lives in C++ and is shared with
``fracsph-run``). Keyword arguments are checked when the object is made: an unknown keyword
raises :class:`CaseError` with a "did you mean", a bad value raises it with the allowed range.
All quantities are SI.
"""
from __future__ import annotations

import difflib
import inspect
import json
import math
import textwrap

import numpy as np

from . import _fracsph
from .errors import CaseError

_SCHEMA = json.loads(_fracsph.case_schema())
# The kernel support h/dx a scene gets when it names none (the schema's default, 40^(1/3)).
DEFAULT_H_OVER_DX = _SCHEMA["physics"]["h_over_dx"]["default"]


def schema() -> dict:
    """The case schema: for each section and key its type, default, range, unit and meaning."""
    return json.loads(json.dumps(_SCHEMA))


def _plain(key, value):
    """Converts numpy scalars / arrays / tuples to JSON types; refuses NaN and Inf."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if not math.isfinite(v):
            raise CaseError(f"case key '{key}' = {v}: must be a finite number", key=key, value=repr(v),
                            allowed="finite numbers")
        return v
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(key, v) for v in value]
    if value is None or isinstance(value, str):
        return value
    raise CaseError(f"case key '{key}' = {value!r}: unsupported type {type(value).__name__}", key=key,
                    value=repr(value), allowed="numbers, booleans, strings or lists of them")


#: The line that starts the generated key list of a Section class's docstring.
KEYS_HEADING = "Keys of the case section '{section}', from its schema (fracsph.schema(); SI units in brackets):"


def _python_value(value):
    """A schema default as a script writes it: tuples for lists, Python's literals otherwise."""
    if isinstance(value, list):
        return "(" + ", ".join(_python_value(v) for v in value) + ")"
    return repr(value)


def _key_entry(key, spec):
    """One key of a section as its class docstring lists it: a line with the key, its type, unit,
    default and allowed range, then the schema's doc text, wrapped and indented."""
    unit = spec.get("unit", "")
    parts = [spec["type"] + (f" [{unit}]" if unit not in ("", "1") else "")]
    if spec.get("required"):
        parts.append("required")
    elif spec["default"] is None:
        parts.append("default unset")
    else:
        parts.append(f"default {_python_value(spec['default'])}")
    allowed = spec.get("range", "")
    if allowed and allowed != "(-inf, inf)":      # the schema's "no bound" (also of strings and booleans)
        parts.append("one of " + ", ".join(allowed.split(",")) if spec["type"] == "a string" else f"in {allowed}")
    doc = textwrap.fill(spec.get("doc", ""), width=96, initial_indent="    ", subsequent_indent="    ")
    return f"{key} : {', '.join(parts)}\n{doc}"


def _section_doc(intro, section):
    """A Section class's docstring: its short hand-written intro, then every key of its section
    from the schema (the list cannot fall behind the C++ schema, which fracsph-run reads too)."""
    keys = _SCHEMA[section]
    head = KEYS_HEADING.format(section=section)
    entries = "\n".join(_key_entry(k, keys[k]) for k in sorted(keys))
    return f"{inspect.cleandoc(intro or '')}\n\n{head}\n\n{entries}\n"


class Section:
    """Base class: validated keyword arguments of one case section. A subclass names its
    `section`; its docstring is its own short intro followed by every key of that section, with
    type, unit, default, allowed range and meaning, generated from the schema at class creation."""

    section = ""

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.section:
            cls.__doc__ = _section_doc(cls.__doc__, cls.section)

    def __init__(self, **kwargs):
        known = _SCHEMA[self.section]
        values = {}
        for k, v in kwargs.items():
            if k not in known:
                close = difflib.get_close_matches(k, list(known), n=1, cutoff=0.6)
                hint = f"; did you mean '{close[0]}'?" if close else ""
                raise CaseError(f"unknown keyword '{k}' for {type(self).__name__} (case section "
                                f"'{self.section}'){hint} Known: {', '.join(sorted(known))}",
                                key=f"{self.section}.{k}", value=repr(v), allowed=", ".join(sorted(known)))
            if v is not None:
                values[k] = _plain(f"{self.section}.{k}", v)
        _fracsph.validate_section(self.section, json.dumps(values))
        self._values = values

    def to_dict(self) -> dict:
        """The keys given (not the defaults), as JSON values."""
        return dict(self._values)

    def get(self, key):
        """The value of `key`: the one given, else the schema's default (None: unset)."""
        if key in self._values:
            return self._values[key]
        return _SCHEMA[self.section][key]["default"]

    def __repr__(self):
        args = ", ".join(f"{k}={v!r}" for k, v in self._values.items())
        return f"{type(self).__name__}({args})"


class Physics(Section):
    """The physics of a scene: the particle spacing and kernel, the fluid's equation of state and
    viscosity, the walls' treatment, the cohesion and adhesion pair force (docs/physics.md) and the
    optional remedies against pairing. All quantities are SI."""

    section = "physics"


class Domain(Section):
    """The box the scene lives in, and what each of its faces does: a face is closed (fluid that
    crosses it stops the run) unless its axis wraps around or it is marked as an outflow face or a
    mirror plane."""

    section = "domain"


class Time(Section):
    """How the time step is chosen (adaptive, the least of its limits, unless fixed here; physics.md
    s5) and when a run ends."""

    section = "time"


class Neighbors(Section):
    """Neighbour lists, the decomposition over MPI ranks, and the run-time watches (pairing,
    agitation, Mach) that warn about or stop a run going wrong."""

    section = "neighbors"


class Output(Section):
    """What a run writes and says: frames for ParaView, restart checkpoints, guard dumps, the
    digital scale and the progress line."""

    section = "output"
