"""Every example in examples/ runs at its --quick size (as PySPH smoke-runs its examples) and
prints what it promises."""
import os
import re
import subprocess
import sys

import pytest

EXAMPLES = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "examples")
PROMISE = {
    "channel.py": r"max error \d+\.\d+ % of the steady peak",
    "drop_on_inclined_plate.py": r"mean speed down the slope \d+\.\d+ m/s, Mach \d+\.\d+",
    "fracture_intersection.py": r"injected \d+\.\d+ mg, on the scale \d+\.\d+ mg",
}


def test_every_example_is_covered():
    assert set(os.listdir(EXAMPLES)) - {"__pycache__"} == set(PROMISE) | {"mpi_run.sh"}


@pytest.mark.parametrize("name", sorted(PROMISE))
def test_example_runs_quick(name, tmp_path):
    r = subprocess.run([sys.executable, os.path.join(EXAMPLES, name), "--quick", "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert r.returncode == 0, r.stderr
    assert re.search(PROMISE[name], r.stdout), r.stdout
    assert (tmp_path / "out" / "fracsph.xdmf").exists()


def test_the_mpi_example_runs_one_case_on_one_and_two_ranks(tmp_path):
    r = subprocess.run(["bash", os.path.join(EXAMPLES, "mpi_run.sh"), str(tmp_path / "mpi")], capture_output=True,
                       text=True, cwd=tmp_path, timeout=300)
    assert r.returncode == 0, r.stderr
    m = re.search(r"step (\d+) on one rank, (\d+) on two: largest position difference (\S+) m", r.stdout)
    assert m and m.group(1) == m.group(2) == "200"
    assert float(m.group(3)) < 1e-9          # round-off of the other summation order, not a different flow
