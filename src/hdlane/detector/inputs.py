"""What a detector's input is, in one place for everything that feeds one: the rows above the
horizon cut dropped, BGR less the Caffe-style means of the reference ERFNet setup, over 255.
Kept apart from the data sets so the painter's detector-feature term
(:mod:`hdlane.generator.detector_features`) hashes this and not the manifest code."""

from __future__ import annotations

import numpy as np

BGR_MEAN = np.array([103.939, 116.779, 123.68], np.float32)


def crop_rows(height: int, cut_top: float) -> int:
    """First image row the network sees."""
    return int(round(float(cut_top) * height))


def to_input(image_bgr: np.ndarray) -> np.ndarray:
    """(H, W, 3) or (N, H, W, 3) uint8 BGR -> float32 CHW / NCHW network input."""
    x = (image_bgr.astype(np.float32) - BGR_MEAN) / 255.0
    return x.transpose(2, 0, 1) if x.ndim == 3 else x.transpose(0, 3, 1, 2)
