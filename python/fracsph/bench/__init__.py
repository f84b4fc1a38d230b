"""Benchmarks (not tests): they print their figures and write JSON. Compare speeds as ratios
measured in the same run; this machine is shared and noisy."""
from .cost import cost_model
from .fracture import fracture
from .tank import tank

BENCHMARKS = {"tank": tank, "fracture": fracture, "cost-model": cost_model}
