"""What a marking record says about its paint: which lines it has, where its dashes fall along the
feature, and the attribute class the masks stage writes for it.

One owner for these rules, so the renderer paints dashes exactly where the attribute map of the
masks stage says they are: both measure arc length along the feature resampled at 1 m, from the
feature's first vertex, and place dash k over [phase + k (dash + gap), phase + k (dash + gap) + dash].
"""

from __future__ import annotations

from typing import Any

import numpy as np

# Attribute classes of the optional attribute map (masks.attributes): 0 = no marking, then one per
# colour and line type. "double" is any two-line pattern; its pixels follow the lane's line with
# gaps only where both lines are dashed.
ATTRIBUTE_NAMES = ("none", "white_solid", "white_dashed", "white_double", "yellow_solid", "yellow_dashed",
                   "yellow_double", "other")
N_ATTRIBUTES = len(ATTRIBUTE_NAMES)

# A dotted line's dots (length, gap), whatever the record says.
DOTTED = (0.3, 0.9)


def line_kinds(pattern: str) -> list[str]:
    """The line types of a pattern, left to right: ``solid_dashed`` -> [solid, dashed]."""
    if pattern == "none":
        return []
    if pattern in ("solid", "dashed", "dotted"):
        return [pattern]
    return pattern.split("_")


def dash_pattern(record: dict[str, Any]) -> tuple[float, float, float]:
    """(dash length, gap length, phase) in metres; the defaults of a record that leaves them out."""
    if record["pattern"] == "dotted":
        dash, gap = DOTTED
    else:
        dash, gap = float(record["dash_length_m"] or 3.0), float(record["gap_length_m"] or 6.0)
    return dash, gap, float(record["dash_phase_m"] or 0.0)


def dash_intervals(s_first: float, s_last: float, dash: float, gap: float, phase: float,
                   min_length: float = 0.05) -> list[tuple[float, float]]:
    """The painted stretches [a, b] of arc length within [s_first, s_last] (shorter than
    ``min_length`` dropped)."""
    period = dash + gap
    out = []
    for k in np.arange(np.floor((s_first - phase) / period), np.ceil((s_last - phase) / period) + 1):
        a, b = max(phase + k * period, s_first), min(phase + k * period + dash, s_last)
        if b - a >= min_length:
            out.append((float(a), float(b)))
    return out


def attribute_class(record: dict[str, Any]) -> int:
    """The attribute class of a marking record (0 for an unpainted one)."""
    kinds = line_kinds(record["pattern"])
    if not kinds:
        return 0
    colour = record["color"]
    if colour not in ("white", "yellow"):
        return ATTRIBUTE_NAMES.index("other")
    kind = "double" if len(kinds) == 2 else ("solid" if kinds[0] == "solid" else "dashed")
    return ATTRIBUTE_NAMES.index(f"{colour}_{kind}")


def painted_stretches(record: dict[str, Any], s: np.ndarray) -> list[tuple[float, float]]:
    """Arc-length stretches of a vertex run (arc lengths ``s``, increasing) where the lane's line
    is painted: the whole run when any of its lines is solid, else its dashes (or dots)."""
    kinds = line_kinds(record["pattern"])
    if not kinds or len(s) < 2:
        return []
    if "solid" in kinds:
        return [(float(s[0]), float(s[-1]))]
    return dash_intervals(float(s[0]), float(s[-1]), *dash_pattern(record))
