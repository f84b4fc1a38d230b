"""The README is a user guide: its script runs as printed, the files it names exist, and it
stays short (the details live in docs/)."""
import os
import re
import runpy

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
README = os.path.join(ROOT, "README.md")


def _text():
    with open(README) as f:
        return f.read()


def test_the_readme_is_a_short_guide_and_every_file_it_names_exists():
    text = _text()
    assert len(text.splitlines()) <= 160
    named = set(re.findall(r"`((?:docs|scripts|bench|cpp|bindings|python|tests)/[^`\s]*|ARCHITECTURE\.md)`", text))
    named |= set(re.findall(r"\]\(((?:docs)/[^)]+)\)", text))
    assert "docs/physics.md" in named and "docs/validation/README.md" in named
    for path in named:
        assert os.path.exists(os.path.join(ROOT, path.rstrip("/"))), path


def test_the_readmes_script_runs_as_printed(tmp_path, monkeypatch, capsys):
    (script,) = re.findall(r"```python\n(.*?)```", _text(), re.S)
    path = tmp_path / "drop.py"
    path.write_text(script)
    monkeypatch.chdir(tmp_path)
    runpy.run_path(str(path), run_name="__main__")
    out = capsys.readouterr().out
    assert re.search(r"\d+ particles, apex \d+\.\d+ mm, \d+ steps", out)
    assert (tmp_path / "drop-out" / "fracsph.xdmf").exists() and (tmp_path / "drop.json").exists()
    import json

    assert json.load(open(tmp_path / "drop.json"))["time"]["t_end"] == pytest.approx(0.05)
