"""The Section classes' docstrings list every key of their case section as the C++ schema has it
(generated at class creation), after a short hand-written intro that lists none."""
import re

import pytest

import fracsph
from fracsph import config

SECTIONS = {"physics": fracsph.Physics, "domain": fracsph.Domain, "time": fracsph.Time,
            "neighbors": fracsph.Neighbors, "output": fracsph.Output}


def _as_written(value):
    # How a script writes a schema default: a tuple for a list, a Python literal otherwise.
    return "(" + ", ".join(map(_as_written, value)) + ")" if isinstance(value, list) else repr(value)


def _entries(doc):
    """{key: its entry (header line and description)} of a generated key list."""
    return {m.group(1): m.group(0) for m in re.finditer(r"^(\w+) : .*\n(?:    .*\n?)*", doc, re.M)}


def test_every_schema_section_with_a_class_is_covered():
    # inlet has no Section class: Simulation.add_tube_inlet / add_area_inlet take its keys.
    assert set(fracsph.schema()) - {"inlet"} == set(SECTIONS)


@pytest.mark.parametrize("section", sorted(SECTIONS))
def test_each_key_is_listed_with_its_default_unit_range_and_meaning(section):
    cls = SECTIONS[section]
    entries = _entries(cls.__doc__.split(config.KEYS_HEADING.format(section=section))[1])
    schema = fracsph.schema()[section]
    assert sorted(entries) == sorted(schema)
    for key, spec in schema.items():
        entry = entries[key]
        header, text = entry.split("\n", 1)
        if spec["required"]:
            assert "required" in header, entry
        elif spec["default"] is None:
            assert "default unset" in header, entry
        else:
            assert f"default {_as_written(spec['default'])}," in header + ",", entry
        if spec["unit"] not in ("", "1"):
            assert f"[{spec['unit']}]" in header, entry
        if spec["range"] != "(-inf, inf)":       # the schema's "no bound"
            allowed = (f"one of {', '.join(spec['range'].split(','))}" if spec["type"] == "a string"
                       else f"in {spec['range']}")
            assert allowed in header, entry
        assert " ".join(text.split()) == " ".join(spec["doc"].split()), entry


@pytest.mark.parametrize("section", sorted(SECTIONS))
def test_the_hand_written_intro_is_short_and_names_no_key(section):
    """A key list written by hand falls behind the schema (Physics once said eta2_over_h2 = 0.01
    when the schema said 0.0025; Neighbors named 3 of its keys): the intro says what the
    section is for, in a sentence or two, and leaves the keys to the generated list."""
    cls = SECTIONS[section]
    intro, generated = cls.__doc__.split(config.KEYS_HEADING.format(section=section))
    named = [k for k in fracsph.schema()[section] if re.search(rf"\b{re.escape(k)}\b", intro)]
    assert not named, f"{cls.__name__}'s intro names keys {named}: say it in the schema's doc (cpp/src/case_schema.cpp)"
    assert 0 < len(intro.strip()) <= 400


def test_help_reads_the_generated_docstring():
    import pydoc

    text = pydoc.render_doc(fracsph.Physics, renderer=pydoc.plaintext)
    assert "eta2_over_h2 : a number, default 0.0025, in (0, 1]" in text
    assert "dx : a number [m], required, in (0, inf)" in text
