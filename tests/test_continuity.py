"""Lane continuity: decoded lanes keep their most probable smooth points, so they cannot zig-zag."""

import numpy as np

from hdlane.detector.continuity import is_zigzag, smooth_chain, zigzag_lanes
from hdlane.detector.infer import probabilities_to_lanes

ROWS = [589 - 20 * m for m in range(18)]


def test_a_zigzag_is_a_reversal_between_two_steep_adjacent_steps():
    straight = [(800 + 10 * k, y) for k, y in enumerate(ROWS)]
    zigzag = [(800 + (40 if k % 2 else 0), y) for k, y in enumerate(ROWS)]  # +-40 px per 20 px row
    wobble = [(800 + (20 if k % 2 else 0), y) for k, y in enumerate(ROWS)]  # +-20 px: below the 1.5 slope
    assert not is_zigzag(straight) and is_zigzag(zigzag) and not is_zigzag(wobble)
    assert is_zigzag(list(reversed(zigzag)))  # point order does not matter, rows do
    assert zigzag_lanes([straight, zigzag, zigzag[:2]]) == 1


def test_the_smooth_chain_drops_the_points_on_the_other_ridge_and_the_far_jump():
    # a steep lane (2 px per px) with every third point taken from a ridge 120 px to its right,
    # and a jump back to the image's left edge at the top row (the "719 at row 349, 1.6 at row 289"
    # of a real prediction)
    xs = [600 + 2.0 * (589 - y) + (120 if k % 3 == 1 else 0) for k, y in enumerate(ROWS)]
    xs[-1] = 1.6
    weights = [200.0] * len(ROWS)
    kept = smooth_chain(xs, ROWS, weights)
    on_lane = {k for k in range(len(ROWS) - 1) if k % 3 != 1}
    hops = set(kept) - on_lane
    assert on_lane <= set(kept) and len(ROWS) - 1 not in kept
    assert hops <= {min(kept), max(kept)} and len(hops) <= 1  # at most one hop, at an end: no way back
    assert is_zigzag(list(zip(xs, ROWS))) and not is_zigzag([(xs[k], ROWS[k]) for k in kept])


def test_the_smooth_chain_keeps_every_point_of_a_lane_that_turns_and_follows_the_stronger_ridge():
    ys = np.array(ROWS, float)
    curve = 700 + 0.004 * (589 - ys) ** 2  # slope grows from 0 to ~2.7 along the lane
    assert smooth_chain(curve, ys, np.ones(len(ys))) == list(range(len(ys)))
    # a curve beyond the vanishing region of a ground-truth lane: it turns back near the horizon,
    # the turn's first step shallow (0.3 px per px), then steep (7.3)
    gt = [(1115, 320), (1082, 310), (1053, 300), (1033, 290), (1036, 280), (1109, 270)]
    assert smooth_chain(*zip(*gt), np.ones(len(gt))) == list(range(len(gt))) and not is_zigzag(gt)
    # two ridges alternating row by row: the chain keeps the more probable one, whole; it may hop
    # to the other once (one reversal), never back and forth
    a, b = 500 + 0.3 * (589 - ys), 900 - 0.3 * (589 - ys)
    xs = np.where(np.arange(len(ys)) % 2 == 0, a, b)
    weights = np.where(np.arange(len(ys)) % 2 == 0, 150.0, 250.0)
    kept = smooth_chain(xs, ys, weights, flat_dx=6.0)
    assert set(range(1, len(ys), 2)) <= set(kept) and len(set(kept) - set(range(1, len(ys), 2))) <= 1
    assert smooth_chain(xs, ys, weights, flat_dx=6.0, max_reversals=0) == list(range(1, len(ys), 2))
    assert smooth_chain([1.0, 2.0], [10.0, 5.0], [1.0, 1.0]) == [0, 1]


def test_the_slot_decoder_with_reversal_slope_returns_no_zigzag_and_without_it_is_the_reference():
    """A slot map with two ridges of one slot: per-row arg-max hops between them (the reference
    decoder, kept when reversal_slope is None); with it the lane follows one ridge."""
    h, w = 36, 96
    prob = np.zeros((5, h, w), np.float32)
    prob[0] = 1.0
    for r in range(h):
        left, right = 30 + r // 6, 60 - r // 6
        stronger = (left, right) if r % 4 < 2 else (right, left)  # the ridges trade the lead
        prob[1, r, stronger[0]], prob[1, r, stronger[1]] = 0.9, 0.8
        prob[0, r, [left, right]] = 0.1
    exist = np.array([0.9, 0.0, 0.0, 0.0])
    (slot, hopping), = probabilities_to_lanes(prob, exist, ROWS, 1640, 590, blur=1, cut_top=240 / 590)
    (_, smooth), = probabilities_to_lanes(prob, exist, ROWS, 1640, 590, blur=1, cut_top=240 / 590,
                                          reversal_slope=1.5)
    assert slot == 1 and is_zigzag(hopping) and not is_zigzag(smooth)
    assert len(smooth) >= len(hopping) // 2
