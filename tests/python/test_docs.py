"""The docs that ship: the generated pages (scripts/make_docs.py) match what the repository holds,
they follow the registry they are made from, and every relative link in docs/ stays inside the
repository and finds its file."""
import glob
import json
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MAKE_DOCS = os.path.join(ROOT, "scripts", "make_docs.py")


def _make_docs(*args):
    # sys.executable: the interpreter running pytest, the one with fracsph installed.
    return subprocess.run([sys.executable, MAKE_DOCS, *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)


def test_the_committed_generated_pages_are_up_to_date():
    done = _make_docs("--check")
    assert done.returncode == 0, f"stale generated docs:\n{done.stderr}"


def test_a_changed_registry_entry_changes_the_calibration_table(tmp_path, monkeypatch):
    from fracsph import materials

    monkeypatch.setenv("FRACSPH_CALIBRATIONS", str(tmp_path / "none.json"))    # the shipped entry, not a user's
    # The user's registry overrides the shipped one entry by entry: change one entry there.
    shipped = materials.entry("water-pmma", dx=5e-4)
    changed = json.loads(json.dumps(shipped))
    changed["sigma_measured"] = 0.0654321
    changed["physics"]["c0"] = 7.25
    registry = tmp_path / "registry.json"
    registry.write_text(json.dumps({"calibrations": {"water-pmma": {"0.0005": changed}}}))

    done = _make_docs("--registry", str(registry), "--out", str(tmp_path))
    assert done.returncode == 0, done.stderr
    page = (tmp_path / "docs" / "calibration.md").read_text()
    with open(os.path.join(ROOT, "docs", "calibration.md")) as f:
        committed = f.read()
    assert page != committed
    assert "| 0.06543 |" in page and "| 7.25 |" in page
    assert "0.06543" not in committed and "| 7.25 |" not in committed
    # And the committed page, checked against that registry, is reported stale by name.
    check = _make_docs("--registry", str(registry), "--check")
    assert check.returncode == 1 and "docs/calibration.md" in check.stderr


def test_every_relative_link_in_docs_resolves_to_a_file_in_the_repository():
    pages = sorted(glob.glob(os.path.join(ROOT, "docs", "*.md"))
                   + glob.glob(os.path.join(ROOT, "docs", "validation", "*.md")))
    assert any(p.endswith("calibration.md") for p in pages) and any(p.endswith("reports.md") for p in pages)
    link = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
    broken = []
    for page in pages:
        with open(page) as f:
            text = f.read()
        for target in link.findall(text):
            if re.match(r"[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
                continue        # a web address or an anchor on the same page
            path = target.split("#")[0]
            resolved = os.path.realpath(os.path.join(os.path.dirname(page), path))
            inside = resolved.startswith(os.path.realpath(ROOT) + os.sep)
            if target.startswith("/") or not inside or not os.path.exists(resolved):
                broken.append(f"{os.path.relpath(page, ROOT)}: {target}")
    assert not broken, "links that leave the repository or find no file:\n" + "\n".join(broken)


def test_the_reports_page_has_every_committed_report_and_its_figures():
    with open(os.path.join(ROOT, "docs", "validation", "reports.md")) as f:
        page = f.read()
    for png in glob.glob(os.path.join(ROOT, "docs", "validation", "*", "*.png")):
        rel = os.path.relpath(png, os.path.join(ROOT, "docs", "validation")).replace(os.sep, "/")
        assert f"]({rel})" in page, rel
    for report in glob.glob(os.path.join(ROOT, "docs", "validation", "*", "*.json")):
        folder = os.path.basename(os.path.dirname(report))
        assert f"## `{folder}/`" in page, folder
