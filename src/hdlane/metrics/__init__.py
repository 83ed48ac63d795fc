"""The benchmarks' own metrics: CULane F1 (per category) and TuSimple accuracy / FP / FN."""

from .culane import CulaneCounts, evaluate_culane, evaluate_culane_lists
from .tusimple import evaluate_tusimple

__all__ = ["CulaneCounts", "evaluate_culane", "evaluate_culane_lists", "evaluate_tusimple"]
