"""Readers and writers of the benchmark dataset layouts (CULane, TuSimple)."""
