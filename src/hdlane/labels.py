"""The label contract: what a lane-label pixel value, a lane flag and a benchmark row mean.

Every stage that writes or reads lane labels takes its numbers from here — masks, photos, the
structure core set, the generator, the detector and the report — so a change of the contract is a
change of this file.

* **Lane slots** are numbered left to right: with ``max_left = max_right = 2`` (CULane's four
  lanes) 1 = second left, 2 = ego left, 3 = ego right, 4 = second right. A label map holds 0 for
  background, a slot id on a lane's pixels, and (detector training only) 255 for pixels to
  ignore (those rotated in from outside the image by augmentation). Any other value is an error:
  one rule, :meth:`LaneSlots.check_label`, for every reader.
* A **horizontal flip** mirrors the slots, s -> n + 1 - s, so slot order stays left to right
  (:meth:`LaneSlots.mirror_lookup`); it exists only for as many slots left as right.
* **Lane flags** (``exists``, CULane's ``e1..e4``) say which slots a frame has.
* **Benchmark rows**: CULane labels are points every 10 rows up from the image's bottom edge;
  CULane predictions are points every 20 rows from the last image row up to the cut (the
  reference's 18 rows on 1640 x 590 images); TuSimple's are its ``h_samples`` (160..710 on 720-row
  images) or, for other images, every 10 rows below the cut.
* One **palette** draws slots in every figure.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from .core.errors import InputError

BACKGROUND = 0
IGNORE = 255  # label value of pixels that carry no lane information (detector training only)


@dataclass(frozen=True)
class LaneSlots:
    """``left`` slots left of the vehicle and ``right`` on its right, numbered 1..left+right."""

    left: int = 2
    right: int = 2

    @property
    def count(self) -> int:
        return self.left + self.right

    @property
    def ids(self) -> tuple[int, ...]:
        return tuple(range(1, self.count + 1))

    @property
    def n_classes(self) -> int:
        """Background plus one class per slot: the channels of a one-hot label / segmentation head."""
        return self.count + 1

    @property
    def ego(self) -> tuple[int, int]:
        """The slots of the ego lane's left and right boundaries."""
        return self.left, self.left + 1

    def exists(self, present: Iterable[int]) -> list[int]:
        """Lane flags (1 per slot, in slot order) of a frame whose lanes are in ``present``."""
        present = {int(s) for s in present}
        return [int(s in present) for s in self.ids]

    def mirror_lookup(self) -> np.ndarray:
        """Label lookup (256 entries, uint8) of a mirrored image: slot s -> count + 1 - s, every
        other value (background, ignore) kept."""
        if self.left != self.right:
            raise InputError("masks.max_left/masks.max_right",
                             f"{self.left} + {self.right} lane slots cannot be mirrored (a flip needs as many "
                             "slots left as right)")
        lookup = np.arange(256, dtype=np.uint8)
        ids = np.array(self.ids)
        lookup[ids] = self.count + 1 - ids
        return lookup

    def check_label(self, label: np.ndarray, where: str | Path, allow_ignore: bool = False) -> np.ndarray:
        """``label`` if it is a single-channel 8-bit map of background and slot ids (and, where
        ``allow_ignore``, the ignore value); otherwise one error naming ``where`` and the value."""
        if label.ndim != 2:
            raise InputError(where, f"lane label must be single-channel, got shape {label.shape}")
        if label.dtype != np.uint8:
            raise InputError(where, f"lane label must be 8-bit, got {label.dtype}")
        bad = label > self.count
        if allow_ignore:
            bad &= label != IGNORE
        if bad.any():
            allowed = f"0..{self.count}" + (f" or {IGNORE} (ignore)" if allow_ignore else "")
            raise InputError(where, f"lane label has value {int(label[bad].max())}; values are {allowed} "
                                    f"(background and {self.count} lane slots)")
        return label


# The slots every trained model has (the generator's label classes, the detector's segmentation
# and existence heads): CULane's four lanes. The schema holds masks.max_left/max_right to these.
SLOTS = LaneSlots(2, 2)
# TuSimple's ground truth keeps up to 5 lanes; the fifth (a second right) has no detector slot.
TUSIMPLE_GT_SLOTS = LaneSlots(2, 3)


def slots_from_config(masks: dict) -> LaneSlots:
    """The slots a (validated) config's ``masks`` block asks for; refused unless they are the
    models' :data:`SLOTS`."""
    asked = LaneSlots(int(masks["max_left"]), int(masks["max_right"]))
    if asked != SLOTS:
        raise InputError("masks.max_left/masks.max_right",
                         f"{asked.left} + {asked.right} lane slots asked for, but the detector and the generator have "
                         f"{SLOTS.left} + {SLOTS.right} slots (CULane's four lanes)")
    return asked


# --- benchmark rows ------------------------------------------------------------------------------

CULANE_LABEL_ROW_STEP = 10
CULANE_OUTPUT_ROW_STEP = 20
TUSIMPLE_H_SAMPLES = list(range(160, 720, 10))
TUSIMPLE_HEIGHT = 720
TUSIMPLE_ROW_STEP = 10


def culane_label_rows(height: int, step: int = CULANE_LABEL_ROW_STEP) -> np.ndarray:
    """Rows (float) of a CULane label: ``height``, ``height - step``, ... down to 0."""
    rows = height - step * np.arange(0, height // step + 1)
    return rows[rows >= 0].astype(float)


def culane_output_rows(height: int, first_row: int, step: int = CULANE_OUTPUT_ROW_STEP) -> list[int]:
    """Rows of a CULane prediction: every ``step`` rows from the last image row up to ``first_row``."""
    return [height - 1 - step * m for m in range((height - 1 - first_row) // step + 1)]


# The reference's 18 rows on CULane's 1640 x 590 images (its cut is the top 240 rows).
CULANE_OUTPUT_ROWS = culane_output_rows(590, 240)


def tusimple_label_rows(height: int) -> np.ndarray:
    """TuSimple's ``h_samples`` scaled to an image of ``height`` rows (float)."""
    return np.array(TUSIMPLE_H_SAMPLES, float) * height / TUSIMPLE_HEIGHT


def tusimple_output_rows(height: int, first_row: int) -> list[int]:
    """Rows of a TuSimple-format prediction on an image of any height: every 10 rows below the cut."""
    return list(range(first_row, height, TUSIMPLE_ROW_STEP))


# --- one palette for every figure ----------------------------------------------------------------

# BGR (OpenCV) colour of each slot; slot 5 is TuSimple ground truth's fifth lane.
SLOT_COLOURS = {1: (60, 60, 255), 2: (60, 220, 60), 3: (255, 160, 60), 4: (60, 230, 230), 5: (230, 60, 230)}
OTHER_COLOUR = (255, 255, 255)  # a value outside the palette (e.g. ignore)


def slot_colour(slot: int) -> tuple[int, int, int]:
    return SLOT_COLOURS.get(int(slot), OTHER_COLOUR)


def label_colours(background: Sequence[int] = (0, 0, 0)) -> np.ndarray:
    """(256, 3) uint8 BGR lookup: ``label_colours()[label]`` draws a label map."""
    lut = np.tile(np.array(OTHER_COLOUR, np.uint8), (256, 1))
    lut[BACKGROUND] = background
    for slot, colour in SLOT_COLOURS.items():
        lut[slot] = colour
    return lut
