from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
# The real example maps travel with the project (data/maps/, licences beside them).
LANELET2_MAP = ROOT / "data" / "maps" / "lanelet2" / "mapping_example.osm"


@pytest.fixture(scope="session")
def lanelet2_map() -> Path:
    assert LANELET2_MAP.is_file(), f"the example map is part of the repository: {LANELET2_MAP}"
    return LANELET2_MAP


def straight_road_features(offsets=(5.4, 1.8, -1.8, -5.4, -9.0), length=200.0, kinds=None):
    """A flat straight road along +x with lane-line markings at the given lateral offsets."""
    from hdlane.maps.tiles import MapFeatures

    features = MapFeatures(frame={"type": "enu", "origin_lat": None, "origin_lon": None, "origin_h": None,
                                  "h_datum": "local"}, source={"format": "test"})
    x = np.arange(-50.0, length + 1e-9, 2.0)
    for i, y in enumerate(offsets):
        kind = kinds[i] if kinds else "lane_line"
        features.add(np.stack([x, np.full_like(x, y), np.zeros_like(x)], axis=1), feature_id=f"t:{i}",
                     layer="marking", kind=kind, pattern="dashed", color="white")
    features.add(np.stack([x, np.zeros_like(x), np.zeros_like(x)], axis=1), feature_id="t:centre",
                 layer="lane_centerline", kind="lane", pattern="none", lane_id="t:lane")
    return features


def write_culane_frame(root: Path, entry: str, image: np.ndarray, label: np.ndarray) -> None:
    """One frame of a CULane-layout root: the image at ``entry`` and its seg label under
    ``laneseg_label_w16/`` (the reference's label folder)."""
    import cv2

    for path, pixels in ((root / entry.lstrip("/"), image), (root / label_entry(entry).lstrip("/"), label)):
        path.parent.mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(path), pixels)


def label_entry(entry: str) -> str:
    return "/laneseg_label_w16" + entry.replace(".jpg", ".png")


def write_culane_lists(root: Path, splits: dict[str, list[str]]) -> None:
    """``list/train_gt.txt`` and ``val_gt.txt`` (every lane present) and ``list/test.txt``."""
    from hdlane.datasets import culane as culane_ds

    (root / "list").mkdir(parents=True, exist_ok=True)
    for split in ("train", "val"):
        culane_ds.write_train_list(root / "list" / f"{split}_gt.txt", [
            culane_ds.TrainEntry(e, label_entry(e), (1, 1, 1, 1)) for e in splits[split]])
    culane_ds.write_list(root / "list" / "test.txt", splits["test"])


def snakemake_command(workdir: Path, *args: str) -> list[str]:
    """The command line that runs the project's Snakefile in ``workdir``; only for tests marked
    ``workflow`` (request the ``snakemake`` fixture and they are)."""
    if _CURRENT_ITEM is not None and _CURRENT_ITEM.get_closest_marker("workflow") is None:
        raise AssertionError(f"{_CURRENT_ITEM.nodeid} runs Snakemake but is not marked 'workflow': request the "
                             "`snakemake` fixture (tests/conftest.py marks every test that does)")
    return [sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"), "--directory", str(workdir), *args]


def run_snakemake(workdir: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    cmd = snakemake_command(workdir, *args)
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=workdir)
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake failed ({proc.returncode}):\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
    return proc


@pytest.fixture(scope="session")
def snakemake():
    """``run_snakemake``: a test (or fixture) that runs the workflow requests it, which marks the
    test ``workflow`` (see ``pytest_collection_modifyitems``)."""
    return run_snakemake


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    (tmp_path / "config").mkdir()
    shutil.copy(ROOT / "config" / "config.yaml", tmp_path / "config" / "config.yaml")
    return tmp_path


@pytest.fixture(scope="session")
def synthetic_world():
    """A small seeded synthetic world: (features, 40 poses, camera)."""
    from hdlane.world.camera import Camera
    from hdlane.maps.lanelet2 import drivable_centerlines
    from hdlane.world.poses import sample_poses_along
    from hdlane.maps.synthetic import RoadConvention, build_synthetic_map

    features = build_synthetic_map(RoadConvention(n_roads=2, road_length_m=600.0), seed=3)
    lines, ids = drivable_centerlines(features)
    poses = sample_poses_along(lines, ids, 40, 10.0, np.random.default_rng(0))
    camera = Camera.from_convention(1920, 640, 80.0, 1.6, 3.0)
    return features, poses, camera


# --- Markers -----------------------------------------------------------------------------------
# `workflow` and `slow` are applied here, in one place, not in the test files: several people edit
# the test modules, and a table here is one reviewable list (pyproject.toml registers the markers,
# --strict-markers refuses others). The fast loop is `pytest -m "not workflow and not slow"`.
#
# workflow: every test whose fixture closure includes a fixture that runs Snakemake. `snakemake`
# (the runner; module fixtures such as test_workflow.py's `smoke_run` request it too) is one;
# `snakemake_command` refuses to build a Snakemake command line for a test without the marker, so a
# test that calls the runner directly instead of requesting the fixture fails rather than slipping
# into the fast loop.
WORKFLOW_FIXTURES = {"snakemake"}

# slow: tests that run no Snakemake but take more than ~5 s on the 2-core development machine
# or close to it (measured with `pytest -m "not workflow" --durations=25`, setup and call).
# Keys: "<file>::<test function>" (every parametrization of it).
SLOW: dict[str, str] = {  # key: what takes the time (seconds measured on 2026-12-17, beside a pipeline run)
    "test_detector.py::test_slot_identity_is_learned_left_to_right": "trains a detector until it learns (58 s)",
    "test_faults.py::test_sigterm_during_generator_training_saves_a_checkpoint_the_rerun_resumes":
        "generator training interrupted and resumed, against an uninterrupted run (37 s)",
    "test_faults.py::test_sigterm_during_detector_training_saves_a_checkpoint_the_rerun_resumes":
        "detector training interrupted and resumed, against an uninterrupted run (20 s)",
    "test_detect.py::test_onnx_export_equals_pytorch_and_detects_the_same_lanes": "ONNX export + onnxruntime (24 s)",
    # 3.7-4.9 s each; marked so that the fast loop stays well under two minutes on 2 busy cores
    "test_detector.py::test_budget_is_steps_whatever_the_training_set_size": "detector training runs (4.9 s)",
    "test_detector.py::test_resume_gives_the_same_model_as_an_uninterrupted_run": "two detector trainings (4.1 s)",
    "test_detector.py::test_bf16_path_gives_a_finite_loss_and_the_same_prediction_format": "bf16 training (3.7 s)",
    "test_generator.py::test_train_resume_restores_optimizer_state": "two generator trainings (4.5 s)",
    "test_preselection.py::test_preselection_keeps_a_subset_in_order_without_duplicates":
        "farthest-first over a large pose set (4.1 s)",
    "test_preselection.py::test_farthest_first_covers_better_than_consecutive_frames": "same (3.8 s)",
    "test_faults.py::test_sigterm_during_synthesis_keeps_painted_scenes_for_the_rerun":
        "generator training, then synthesis interrupted and resumed (6.4 s)",
    "test_detector.py::test_checkpoint_selection_uses_validation_and_is_recorded": "detector training (5.6 s)",
    "test_generator.py::test_synthesis_same_seed_same_image": "generator training + synthesis (4.6 s)",
    "test_ganet.py::test_ganet_trains_through_the_detector_trainer_and_finds_the_lanes":
        "trains GANet-small until it finds the lanes (39 s)",
    "test_ganet.py::test_one_training_step_lowers_the_loss_on_a_fixed_batch": "GANet-small step (7.2 s)",
    "test_ganet.py::test_a_checkpoint_of_one_detector_is_refused_by_the_other": "three short trainings (4.8 s)",
}

_CURRENT_ITEM = None


def _key(item) -> str:
    return f"{item.path.name}::{getattr(item, 'originalname', item.name)}"


@pytest.hookimpl(tryfirst=True)  # before -m / -k deselect by these markers
def pytest_collection_modifyitems(config, items):
    modules = {}
    for item in items:
        if getattr(item, "module", None) is not None:
            modules[item.path.name] = item.module
        if WORKFLOW_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.workflow)
        elif _key(item) in SLOW:
            item.add_marker(pytest.mark.slow)
    stale = [k for k in SLOW if k.split("::")[0] in modules and not hasattr(modules[k.split("::")[0]], k.split("::")[1])]
    if stale:  # a renamed or removed test: its entry would silently stop marking anything
        import warnings

        warnings.warn(pytest.PytestWarning(f"tests/conftest.py SLOW names tests that do not exist: {stale}"))


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item, nextitem):
    global _CURRENT_ITEM
    _CURRENT_ITEM = item
    try:
        return (yield)
    finally:
        _CURRENT_ITEM = None
