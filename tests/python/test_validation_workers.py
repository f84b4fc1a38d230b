"""The sessile sweep's worker processes and a long drop's own progress line."""
import os

import pytest

import fracsph
from fracsph import validation


def test_sessile_workers_run_the_drops_of_one_process(tmp_path):
    """Two drops in two worker processes give the rows one process gives at their thread count
    (half of this one's: the same arithmetic, bit for bit), in the report's order."""
    from fracsph.validation import sessile

    volumes = (0.005, 0.01)
    rep = sessile.sessile(str(tmp_path / "two"), volumes=volumes, resolutions=(5e-4,), workers=2, plot=False,
                          schedule=sessile.QUICK_SCHEDULE)
    assert [r["volume_ml"] for r in rep["runs"]] == list(volumes)
    assert not (tmp_path / "two" / "sessile.partial.json").exists()
    threads = fracsph.get_threads()
    fracsph.set_threads(max(1, threads // 2))
    try:
        one = sessile.sessile(str(tmp_path / "one"), volumes=volumes, resolutions=(5e-4,), plot=False,
                              schedule=sessile.QUICK_SCHEDULE)
    finally:
        fracsph.set_threads(threads)
    for a, b in zip(rep["runs"], one["runs"]):
        assert a["status"] == b["status"] == "ran"
        assert a["steps"] == b["steps"] and a["height_m"] == b["height_m"]
    assert sessile.drop_cost(2.0, 2.5e-4, 0.6) > sessile.drop_cost(1.0, 2.5e-4, 0.6) > sessile.drop_cost(2.0, 5e-4, 0.6)


def test_a_sessile_drop_that_fails_in_its_worker_is_named():
    """A drop whose worker raises (here a bad keyword reaches run_drop) is named with its error,
    after the other drops have run; nothing is handed over for it."""
    from fracsph.validation import sessile

    rows = []
    with pytest.raises(RuntimeError) as failed:
        sessile._run_in_workers([(0.005, 5e-4, None), (0.01, 5e-4, None)], 2, {"free_steps": "many"},
                                lambda *row: rows.append(row))
    # In the order the workers failed, which the machine decides.
    assert "0.005 mL at dx = 0.5 mm: TypeError" in str(failed.value)
    assert "0.01 mL at dx = 0.5 mm: TypeError" in str(failed.value)
    assert rows == []


def test_sessile_workers_are_refused_where_they_cannot_run(tmp_path, monkeypatch):
    from fracsph.validation import sessile

    for bad in (0, -1, 1.5, True):
        with pytest.raises(fracsph.CaseError, match="workers"):
            sessile.sessile(str(tmp_path), workers=bad)
    with pytest.raises(fracsph.CaseError, match="--workers is for sessile"):
        validation.run("laplace", str(tmp_path), quick=True, workers=2)
    monkeypatch.setenv("OMPI_COMM_WORLD_SIZE", "2")
    with pytest.raises(fracsph.CaseError, match="under mpirun"):
        sessile.sessile(str(tmp_path), workers=2)
    assert not os.listdir(tmp_path)        # refused before anything is written


def test_a_sessile_drop_tells_its_own_eta(tmp_path, capsys):
    """The drop's progress line counts the steps left in the whole drop (ring, damp and the
    measurement), not in the run it is in: from the ring's end on, step plus steps left is the
    drop's length, and the last line has none left. Telling does not change the steps: the
    drop is the one settle gives without its progress calls, bit for bit (a work_dir does
    change the round-off: each checkpoint rebuilds the lists)."""
    import functools
    import re

    from fracsph.measurements import sessile_drops
    from fracsph.validation import sessile

    ring, damp, free = sessile.QUICK_SCHEDULE
    every_call = functools.partial(sessile_drops.run_drop, progress_interval_s=1e-6)
    rep = sessile.sessile(str(tmp_path), volumes=(0.005,), resolutions=(5e-4,), plot=False,
                          schedule=sessile.QUICK_SCHEDULE, run=every_call)
    lines = [(float(t), int(step), int(left)) for step, t, left in re.findall(
        r"step (\d+), t = (\S+) s, about (\d+) steps left in this drop, ETA \d+ s", capsys.readouterr().out)]
    steps = rep["runs"][0]["steps"]
    assert len(lines) >= 21                 # 1 ring and 10 damp stages, 10 measurement chunks
    assert all(left == 0 for t, step, left in lines if step == steps) and lines[-1][1] == steps
    for t, step, left in lines:
        assert step + left == pytest.approx(steps, rel=0.05 if t >= ring else 0.3)
    untold = sessile_drops.run_drop(0.005, 5e-4, ring_time=ring, damp_time=damp, free_steps=free,
                                    work_dir=str(tmp_path / "untold"), symmetry="quarter", progress_interval_s=None)
    assert untold["steps"] == steps and untold["height_m"] == rep["runs"][0]["height_m"]
