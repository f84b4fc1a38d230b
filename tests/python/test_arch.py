"""The build's choice of compiler flags (cmake/FracsphArch.cmake) and the bench's check of it
(fracsph.bench.arch): what was chosen is recorded beside the module, the installed probes of the
chosen and the portable flags run and compute the same sums, and a build whose code is slower
than portable here is reported as a failure. No timing is judged: the check is fed its figures."""
import pytest

from fracsph import SimulationError
from fracsph.bench import arch


def test_the_build_records_its_choice_and_installs_both_probes():
    info = arch.build_info()
    assert info["arch"] in ("portable", "x86-64-v3", "native"), info
    assert info["arch_requested"] in ("auto", "portable", "x86-64-v3", "native")
    if info["arch_requested"] == "auto":
        # The probe ran at configure time and named a rate for every candidate that compiled.
        assert "portable=" in info["arch_probe"] and "pair evaluations/s" in info["arch_probe"]
    assert (info["arch_flags"] == "") == (info["arch"] == "portable")
    result = arch.side_by_side(rounds=1)
    assert result is not None, "the probes are installed beside the module"
    for flavour in ("chosen", "portable"):
        assert all(result[flavour][k] > 0 for k in ("density", "force", "cohesion", "step"))
    # The flags change the instructions, and at most the last digits of the arithmetic (GCC may
    # contract a * b + c into an FMA where the target has one): the same sums to 1e-9.
    assert result["sums_rel_difference"] < 1e-9
    assert "arch: built for" in arch.describe(result)


def _result(ratio, same_code=False):
    return {"arch": "native", "arch_flags": "-march=native", "chosen": {"step": ratio * 1e8},
            "portable": {"step": 1e8}, "ratio": ratio, "same_code": same_code, "sums_rel_difference": 0.0, "rounds": 3}


def test_the_bench_fails_loudly_when_the_chosen_code_is_slower_than_portable():
    arch.check(_result(1.5))
    arch.check(_result(0.98))              # inside the probes' scatter
    arch.check(_result(0.5, same_code=True))
    arch.check(None)                       # a build tree: nothing to compare
    with pytest.raises(SimulationError, match="FRACSPH_ARCH=portable"):
        arch.check(_result(0.45))
