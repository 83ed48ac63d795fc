"""The label contract (hdlane.labels): one owner for slots, mirror, lane flags, rows and palette,
and a package whose modules do not import each other in a circle."""

import ast
from pathlib import Path

import numpy as np
import pytest

from hdlane.core.errors import InputError
from hdlane.labels import (CULANE_OUTPUT_ROWS, IGNORE, SLOTS, TUSIMPLE_H_SAMPLES, LaneSlots, culane_label_rows,
                           culane_output_rows, label_colours, slots_from_config, tusimple_label_rows,
                           tusimple_output_rows)

SRC = Path(__file__).resolve().parents[1] / "src" / "hdlane"


def test_slots_are_culane_four_lanes_left_to_right():
    assert SLOTS.ids == (1, 2, 3, 4) and SLOTS.n_classes == 5 and SLOTS.ego == (2, 3)
    assert SLOTS.exists([3, 2]) == [0, 1, 1, 0]
    assert LaneSlots(2, 3).ids == (1, 2, 3, 4, 5) and LaneSlots(2, 3).ego == (2, 3)


def test_mirror_swaps_slots_and_keeps_background_and_ignore():
    lookup = SLOTS.mirror_lookup()
    assert lookup.dtype == np.uint8 and lookup.shape == (256,)
    assert [int(lookup[v]) for v in (0, 1, 2, 3, 4, IGNORE)] == [0, 4, 3, 2, 1, IGNORE]
    assert np.array_equal(lookup[lookup], np.arange(256))  # a flip undone by a second flip
    assert [int(v) for v in LaneSlots(1, 1).mirror_lookup()[:3]] == [0, 2, 1]


def test_asymmetric_slots_cannot_be_mirrored():
    with pytest.raises(InputError, match="3 \\+ 1 lane slots cannot be mirrored"):
        LaneSlots(3, 1).mirror_lookup()


@pytest.mark.parametrize("value, allow_ignore, ok", [(4, False, True), (5, False, False), (255, False, False),
                                                     (255, True, True), (7, True, False)])
def test_one_rule_for_label_values(value, allow_ignore, ok):
    label = np.zeros((4, 4), np.uint8)
    label[1, 1] = value
    if ok:
        assert SLOTS.check_label(label, "m.png", allow_ignore) is label
    else:
        with pytest.raises(InputError, match=f"m.png: lane label has value {value}; values are 0..4"):
            SLOTS.check_label(label, "m.png", allow_ignore)


def test_labels_must_be_single_channel_8_bit():
    with pytest.raises(InputError, match="single-channel"):
        SLOTS.check_label(np.zeros((4, 4, 3), np.uint8), "m.png")
    with pytest.raises(InputError, match="8-bit, got uint16"):
        SLOTS.check_label(np.zeros((4, 4), np.uint16), "m.png")


def test_config_slots_other_than_the_models_are_refused():
    assert slots_from_config({"max_left": 2, "max_right": 2}) == SLOTS
    with pytest.raises(InputError, match="masks.max_left/masks.max_right: 3 \\+ 1 lane slots"):
        slots_from_config({"max_left": 3, "max_right": 1})


def test_schema_holds_the_slots_to_the_contract():
    from hdlane.config import validate_config

    assert validate_config({})["masks"]["max_left"] == SLOTS.left
    with pytest.raises(InputError, match="masks/max_right"):
        validate_config({"masks": {"max_right": 1}})


def test_benchmark_rows():
    assert CULANE_OUTPUT_ROWS == [589 - 20 * m for m in range(18)]  # the reference's 18 rows
    assert culane_output_rows(590, 240) == CULANE_OUTPUT_ROWS
    assert list(culane_label_rows(590)[:3]) == [590.0, 580.0, 570.0] and culane_label_rows(590)[-1] == 0.0
    assert list(tusimple_label_rows(720)) == [float(r) for r in TUSIMPLE_H_SAMPLES]
    assert tusimple_label_rows(360)[0] == 80.0
    assert tusimple_output_rows(720, 160) == TUSIMPLE_H_SAMPLES


def test_palette_draws_every_slot_apart_from_background():
    lut = label_colours(background=(40, 40, 40))
    drawn = {tuple(lut[v]) for v in range(SLOTS.n_classes)}
    assert len(drawn) == SLOTS.n_classes and tuple(lut[0]) == (40, 40, 40)


def _imports(path: Path, package: str) -> set[str]:
    """hdlane modules ``path`` imports (function-level imports included)."""
    from hdlane import _local_imports, _module_file

    return {m for m in _local_imports(path, package) if _module_file(m) is not None}


def test_no_module_imports_itself_in_a_circle():
    from hdlane import _module_file

    graph = {}
    for path in SRC.rglob("*.py"):
        parts = path.relative_to(SRC.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
        assert _module_file(name) == path
        graph[name] = _imports(path, package)
    # Depth-first search for a back edge.
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                cycle = stack[stack.index(nxt):] + [nxt]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node)
    assert {"hdlane.generator.train", "hdlane.generator.synthesize", "hdlane.labels"} <= set(graph)


def test_synthesis_and_inference_do_not_hash_their_trainers():
    """What each rule's lib_hash covers: editing a trainer must not rerun synthesis or inference."""
    from hdlane import _module_file

    def closure(name):
        todo, seen = [name], set()
        while todo:
            n = todo.pop()
            if n in seen or _module_file(n) is None:
                continue
            seen.add(n)
            path = _module_file(n)
            todo.extend(_imports(path, n if path.name == "__init__.py" else n.rsplit(".", 1)[0]))
        return seen

    assert "hdlane.generator.train" not in closure("hdlane.generator.synthesize")
    assert "hdlane.generator.train" not in closure("hdlane.surroundings.diversity")
    assert "hdlane.detector.train" not in closure("hdlane.detector.infer")
    assert "hdlane.generator.synthesize" not in closure("hdlane.generator.train")
    assert "hdlane.labels" in closure("hdlane.detector.train") & closure("hdlane.generator.train")
    # The upstream stages read their parameter blocks through hdlane.core.schema, not hdlane.config
    # (which imports the experiments and so the detector): an edit of the experiments or of the
    # detector's training must not rerun the world, the masks, the photos or the GAN training.
    for upstream in ("hdlane.world.build", "hdlane.masks.from_map", "hdlane.photos.render", "hdlane.generator.train"):
        assert not {"hdlane.config", "hdlane.experiments", "hdlane.detector.train",
                    "hdlane.detector.augment"} & closure(upstream), upstream


def test_no_module_writes_the_slots_out_again():
    """Slot tuples, slot counts and mirror tables live in hdlane.labels only."""
    patterns = ("(1, 2, 3, 4)", "[0, 4, 3, 2, 1]", "N_SLOTS = ", "589 - 20 *", "range(160, 720, 10)")
    for path in SRC.rglob("*.py"):
        if path.name == "labels.py":
            continue
        text = path.read_text()
        for pattern in patterns:
            assert pattern not in text, f"{path.relative_to(SRC)} writes out {pattern!r}: use hdlane.labels"
    tree = ast.parse((SRC / "labels.py").read_text())
    assert any(isinstance(n, ast.ClassDef) and n.name == "LaneSlots" for n in tree.body)


def test_kappa_names_only_the_eq5_lane_count_penalty():
    """Curvature is called curvature; kappa is eq. 5's penalty, used by the structure stage only."""
    users = sorted(str(p.relative_to(SRC)) for p in SRC.rglob("*.py") if "kappa" in p.read_text())
    assert users == ["structure/distance.py", "structure/scene_set.py", "world/preselection.py"]
