"""Bad input and faults, second pass: every entry point refuses out-of-range numbers and malformed
arrays naming the argument; one loader rule for model files; cross-key config errors before the
first job; the CULane reader's numeric and whitespace edge cases as the official reader has them;
preemption (SIGTERM) and a full disk."""

import errno
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest
import torch

from hdlane.core.errors import InputError, OutputError, redo_hint
from test_generator import source_pairs  # noqa: F401 - fixture

ROOT = Path(__file__).resolve().parents[1]


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "hdlane.cli", *args], capture_output=True, text=True)


# --- config files ----------------------------------------------------------------------------

@pytest.mark.parametrize("text", ["", "\n\n", "# only a comment\n"])
def test_an_empty_config_file_is_refused_by_the_cli_naming_it_and_writing_nothing(tmp_path, text):
    config = tmp_path / "empty.yaml"
    config.write_text(text)
    proc = _cli("world", "--config", str(config), "--domain", "source", "--out", str(tmp_path / "world"))
    assert proc.returncode != 0
    assert f"{config}: config file is empty" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "world").exists()


# --- numeric options -------------------------------------------------------------------------

@pytest.mark.parametrize("option, value, says", [
    ("--iou", "1.5", "argument --iou: must be in [0, 1), got 1.5"),
    ("--iou", "-0.1", "argument --iou: must be in [0, 1)"),
    ("--iou", "nan", "argument --iou: must be a finite number"),
    ("--width", "0", "argument --width: must be in [1, 16384], got 0"),
    ("--width", "-3", "argument --width: must be in [1, 16384], got -3"),
    ("--width", "2.5", "argument --width: not an integer: '2.5'"),
    ("--img-width", "0", "argument --img-width: must be in [1, 16384]"),
    ("--img-height", "100000", "argument --img-height: must be in [1, 16384]"),
    ("--workers", "0", "argument --workers: must be >= 1, got 0"),
])
def test_cli_numeric_options_outside_their_range_are_refused_naming_the_option(tmp_path, option, value, says):
    (tmp_path / "list.txt").write_text("/a.jpg\n")
    proc = _cli("eval", "culane", "--anno-dir", str(tmp_path), "--detect-dir", str(tmp_path),
                "--list", str(tmp_path / "list.txt"), option, value)
    assert proc.returncode == 2
    assert says in proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""


@pytest.mark.parametrize("kwargs, name", [
    ({"iou": 1.0}, "iou"), ({"iou": float("nan")}, "iou"), ({"lane_width": 0}, "lane_width"),
    ({"lane_width": 2.5}, "lane_width"), ({"width": -1}, "width"), ({"height": 0}, "height"),
    ({"workers": 0}, "workers"), ({"iou": True}, "iou"),
])
def test_library_metric_arguments_are_range_checked(tmp_path, kwargs, name):
    from hdlane.metrics.culane import evaluate_culane, evaluate_culane_lists

    (tmp_path / "list.txt").write_text("/a.jpg\n")
    for call in (evaluate_culane, lambda *a, **k: evaluate_culane_lists([a[0]], *a[1:], **k)):
        with pytest.raises(InputError) as info:
            call(tmp_path / "list.txt", tmp_path, tmp_path, **kwargs)
        assert info.value.where == name


def test_metric_roots_must_be_folders(tmp_path):
    from hdlane.metrics.culane import evaluate_culane

    (tmp_path / "list.txt").write_text("/a.jpg\n")
    with pytest.raises(InputError, match="nowhere: detect_dir is not an existing folder"):
        evaluate_culane(tmp_path / "list.txt", tmp_path, tmp_path / "nowhere")
    proc = _cli("eval", "culane", "--anno-dir", str(tmp_path / "typo"), "--detect-dir", str(tmp_path),
                "--list", str(tmp_path / "list.txt"))
    assert proc.returncode == 2 and "typo: anno_dir is not an existing folder" in proc.stderr


def test_hand_made_training_configs_get_the_schema_ranges(tmp_path):
    from test_detector import CFG, POST, _lane_set
    from test_generator import TINY

    from hdlane.detector.train import train_detector
    from hdlane.generator.train import train_generator

    manifest, val = _lane_set(tmp_path, n=8)
    with pytest.raises(InputError, match="^detector.lr: "):
        train_detector(manifest, {**CFG, "lr": -1.0}, 0, tmp_path / "m.pt", tmp_path / "ck", val, POST, 0.0)
    with pytest.raises(InputError, match="^threads: must be >= 1, got 0"):
        train_detector(manifest, CFG, 0, tmp_path / "m.pt", tmp_path / "ck", val, POST, 0.0, threads=0)
    with pytest.raises(InputError, match="^generator.batch_size: "):
        train_generator(tmp_path / "photos.parquet", {**TINY, "batch_size": 0}, 0, tmp_path / "g.pt", tmp_path / "ck")
    assert not (tmp_path / "m.pt").exists() and not (tmp_path / "ck").exists()


def test_a_folder_output_over_a_file_is_refused(tmp_path):
    from hdlane.core import io

    (tmp_path / "out").write_text("a file")
    with pytest.raises(InputError, match="out: exists and is not a folder"):
        with io.atomic_dir(tmp_path / "out"):
            pass
    assert (tmp_path / "out").read_text() == "a file"


# --- library entry points --------------------------------------------------------------------

def test_pairwise_ms_ssim_refuses_bad_batches_naming_the_image():
    from hdlane import pairwise_ms_ssim

    good = torch.rand(3, 32, 48)
    cases = [
        ([good, torch.rand(3, 32, 40)], "images[1]", "all images must have one size"),
        ([good, torch.rand(32, 48)], "images[1]", "must be C x H x W"),
        ([], "images", "no images given"),
        (torch.rand(0, 3, 32, 48), "images", "no images given"),
        (torch.rand(3, 32, 48), "images", "must be N x C x H x W"),
        (torch.stack([good, good.clone().fill_(float("nan"))]), "images[1]", "NaN or infinite"),
        (torch.stack([good, good * 255]), "images[1]", "must lie in [0, 1]"),
        ("pictures", "images", "must be a tensor"),
    ]
    for images, where, says in cases:
        with pytest.raises(InputError, match=__import__("re").escape(says)) as info:
            pairwise_ms_ssim(images)
        assert info.value.where == where
    for kwargs, where in (({"win_size": 4}, "win_size"), ({"win_sigma": 0}, "win_sigma"),
                          ({"k": (0.01,)}, "k"), ({"weights": [0.5, -0.5]}, "weights[1]"),
                          ({"weights": []}, "weights"), ({"batch_size": 0}, "batch_size"),
                          ({"workers": 0}, "workers")):
        with pytest.raises(InputError) as info:
            pairwise_ms_ssim(torch.stack([good, good]), **kwargs)
        assert info.value.where == where
    # A list of one-size images is the same as their stacked tensor.
    pair = [torch.rand(3, 32, 48), torch.rand(3, 32, 48)]
    assert torch.equal(pairwise_ms_ssim(pair), pairwise_ms_ssim(torch.stack(pair)))


def test_select_diverse_refuses_nan_asymmetric_and_empty_matrices():
    from hdlane import select_diverse
    from hdlane.selection.core_set import DenseMatrix

    rng = np.random.default_rng(0)
    m = rng.random((6, 6))
    m = m + m.T
    np.fill_diagonal(m, 0)
    assert len(select_diverse(m, 3)) == 3
    bad = m.copy()
    bad[1, 4] = bad[4, 1] = np.nan  # would otherwise be picked as the "most distant" pair
    with pytest.raises(InputError, match=r"entry \(1, 4\) is nan"):
        select_diverse(bad, 3)
    one_sided = m.copy()
    one_sided[0, 5] += 1.0
    with pytest.raises(InputError, match="not symmetric"):
        select_diverse(one_sided, 3)
    with pytest.raises(InputError, match="empty"):
        select_diverse(np.zeros((0, 0)), 1)
    with pytest.raises(InputError, match=r"entry \(0, 1\) is -.*distances must be >= 0"):
        select_diverse(-m, 3)
    with pytest.raises(InputError, match=r"similarity \(0, 1\) = 1.5 is above 1"):
        select_diverse(np.array([[1.0, 1.5], [1.5, 1.0]]), 1, kind="similarity")
    with pytest.raises(InputError, match="K: must be a positive integer, got True"):
        select_diverse(m, True)
    for kwargs, where in (({"max_swap_passes": -1}, "max_swap_passes"), ({"seed": -2}, "seed"),
                          ({"method": "best"}, "method")):
        with pytest.raises(InputError) as info:
            select_diverse(m, 3, **kwargs)
        assert info.value.where == where

    class Stored(DenseMatrix):  # a row source whose stored rows hold a NaN
        def row(self, i):
            r = self.m[i].copy()
            if i == 2:
                r[3] = np.nan
            return r

    for method in ("greedy", "kcenter"):
        with pytest.raises(InputError, match="row 2 has a non-finite entry at column 3"):
            select_diverse(Stored(m), 6, method=method)

    class Huge(DenseMatrix):  # finite rows whose sum overflows: the quick sum check must not refuse them
        def row(self, i):
            return self.m[i] * (1.7e308 / self.m.max())  # entries finite, row sums overflow

    from hdlane.selection.core_set import _CheckedRows

    assert np.isfinite(_CheckedRows(Huge(m)).row(1)).all()


def test_candidates_of_mixed_sizes_name_the_image_and_scene(tmp_path):
    from hdlane.core.io import write_png, write_table
    from hdlane.surroundings.diversity import load_candidates

    write_png(tmp_path / "s1" / "000.png", np.zeros((32, 64, 3), np.uint8))
    write_png(tmp_path / "s1" / "001.png", np.zeros((32, 60, 3), np.uint8))
    write_table(tmp_path / "index.parquet", pa.Table.from_pandas(pd.DataFrame(
        {"scene_id": ["s1", "s1"], "candidate": [0, 1], "seed": [1, 2], "path": ["s1/000.png", "s1/001.png"]})))
    with pytest.raises(InputError, match="001.png: candidate of scene s1 is 60 x 32 but s1/000.png is 64 x 32"):
        load_candidates(tmp_path)


# --- model files -----------------------------------------------------------------------------

class _Payload:
    """Stands for any pickled object a model file must not be allowed to bring in."""

    def __reduce__(self):
        return (os.getcwd, ())


def _bad_model_files(tmp_path, good: Path) -> dict[str, tuple[Path, str]]:
    data = good.read_bytes()
    files = {"missing": (tmp_path / "none.pt", "does not exist"),
             "empty": (tmp_path / "empty.pt", "is empty"),
             "truncated": (tmp_path / "half.pt", "truncated or not a PyTorch file"),
             "text": (tmp_path / "text.pt", "truncated or not a PyTorch file"),
             "pickle": (tmp_path / "evil.pt", "holds Python objects other than tensors"),
             "foreign": (tmp_path / "foreign.pt", "not a hdlane")}
    files["empty"][0].write_bytes(b"")
    files["truncated"][0].write_bytes(data[: len(data) // 2])
    files["text"][0].write_text("model weights\n")
    torch.save({"model": _Payload(), "config": "{}"}, files["pickle"][0])
    torch.save({"weights": torch.zeros(2)}, files["foreign"][0])
    return files


def test_every_model_loader_refuses_bad_files_the_same_way(tmp_path):
    from hdlane.detector import build_detector
    from hdlane.detector.checkpoint import load_detector
    from hdlane.generator import load_generator
    from hdlane.core.model_files import load_model_file

    cfg = {"name": "erfnet", "input_height": 32, "input_width": 96, "width": 0.25}
    good = tmp_path / "good.pt"
    torch.save({"model": build_detector("erfnet", input_height=32, input_width=96, width=0.25).state_dict(),
                "config": json.dumps(cfg)}, good)
    loaders = {"detector": load_detector, "generator": load_generator,
               "resume": lambda p: load_model_file(p, "detector training checkpoint", ("model", "step"),
                                                   remedy="delete it to start training over")}
    for name, (path, says) in _bad_model_files(tmp_path, good).items():
        for loader_name, loader in loaders.items():
            with pytest.raises(InputError) as info:
                loader(path)
            message = str(info.value)
            assert message.startswith(str(path)), (name, loader_name, message)
            assert says in message, (name, loader_name, message)
            assert "weights_only" not in message  # never advise loading a refused file unsafely
            if loader_name == "resume":
                assert "delete it to start training over" in message


def test_resume_from_a_damaged_latest_checkpoint_names_it(tmp_path):
    from test_detector import CFG, POST, _lane_set

    from hdlane.detector.train import train_detector

    manifest, val = _lane_set(tmp_path, n=8)
    train_detector(manifest, CFG, 0, tmp_path / "m.pt", tmp_path / "ck", val, POST, 0.0, stop_after_steps=2)
    (latest,) = (tmp_path / "ck").glob("*/latest.pt")
    latest.write_bytes(latest.read_bytes()[:100])
    with pytest.raises(InputError, match="latest.pt: detector training checkpoint is truncated.*delete it"):
        train_detector(manifest, CFG, 0, tmp_path / "m.pt", tmp_path / "ck", val, POST, 0.0)
    assert not (tmp_path / "m.pt").exists()


# --- cross-key config errors -----------------------------------------------------------------

@pytest.mark.parametrize("override, key", [
    ({"experiments": {"ours": {"K_image": 30}}}, "experiments.ours.K_image"),
    ({"surroundings": {"n_candidates": 4}}, "surroundings.K_image (used by experiments.ours)"),
    ({"structure": {"K_scene": 700}}, "structure.K_scene"),
    ({"source_preselection": {"n_frames": 50}, "structure": {"K_scene": 60}}, "structure.K_scene"),
    ({"surroundings": {"n_chunks": 100}, "structure": {"K_scene": 20}}, "surroundings.n_chunks"),
    ({"masks": {"max_left": 3, "max_right": 1}}, "config key 'masks/max_left'"),  # the label contract, in the schema
    ({"structure": {"rank": 12}, "masks": {"n_rows": 10}}, "structure.rank"),
    ({"source_preselection": {"n_frames": 1}, "structure": {"K_scene": 1}, "surroundings": {"n_chunks": 1}},
     "source_preselection.n_frames"),
    ({"generator": {"width": 196, "n_blocks": 4}}, "generator.width"),
    ({"generator": {"name": "pix2pixhd", "height": 64, "n_downsample": 4, "width": 200}}, "generator.width"),
    ({"generator": {"name": "oasis", "n_blocks": 9}}, "generator.n_blocks"),
    ({"masks": {"attributes": False}, "generator": {"condition": "lanes_attributes"}}, "generator.condition"),
    ({"generator": {"keep_every": 150, "checkpoint_every": 100}}, "generator.keep_every"),
    ({"generator": {"name": "pix2pixhd", "z_dim": 0, "lambda_diversity": 1.0}}, "generator.lambda_diversity"),
    ({"generator": {"name": "oasis", "style_dim": 4}}, "generator.style_dim"),
    ({"generator_variants": {"attributes": {"diversity_scale": 200}}}, "generator_variants.attributes.diversity_scale"),
    ({"domains": {"culane": {"benchmark": {"n_test": 600, "n_val": 100}}}}, "domains.culane.benchmark"),
    ({"domains": {"tusimple": {"benchmark": {"root": "/no/such/root"}}}}, "/no/such/root"),
    ({"domains": {"source": {"map": {"kind": "lanelet2", "path": None}}}}, "domains.source.map.path"),
    ({"domains": {"source": {"poses": {"kind": "table", "path": "/no/poses.parquet"}}}}, "/no/poses.parquet"),
])
def test_cross_key_errors_are_found_from_the_config_alone(tmp_path, override, key):
    import yaml

    from hdlane.config import load_config

    path = tmp_path / "c.yaml"
    base = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    from hdlane.config import deep_update

    path.write_text(yaml.safe_dump(deep_update(base, override)))
    with pytest.raises(InputError) as info:
        load_config(path)
    assert str(info.value).startswith(f"{path}: {key}: ")


def test_pix2pixhd_sizes_follow_its_downsamplings_not_the_oasis_blocks(tmp_path):
    import yaml

    from hdlane.config import deep_update, load_config

    base = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    path = tmp_path / "c.yaml"
    # 2^(n_blocks - 1) = 32 does not divide 48, but pix2pixHD's 2^n_downsample = 16 does
    path.write_text(yaml.safe_dump(deep_update(base, {"generator": {"name": "pix2pixhd", "height": 48, "n_blocks": 6,
                                                                    "n_downsample": 4}})))
    assert load_config(path)["generator"]["name"] == "pix2pixhd"
    path.write_text(yaml.safe_dump(deep_update(base, {"generator": {"name": "pix2pixhd", "height": 48,
                                                                    "n_downsample": 5}})))
    with pytest.raises(InputError, match="2\\^\\(generator.n_downsample\\) = 32"):
        load_config(path)


def test_detector_input_sizes_must_be_multiples_of_16():
    from hdlane.config import validate_config

    with pytest.raises(InputError, match="config key 'detector/input_width'.*multiple of 16"):
        validate_config({"detector": {"input_width": 100}})


# --- CULane reader edge cases ----------------------------------------------------------------
# Expected lanes are what the official evaluator reads: checked by running it (SCNN's
# tools/lane_evaluation, built with its Makefile) on these lines as prediction files against the
# GT lane "100 590 200 400 300 300" — 3 points read give a TP, 1 point an FP + FN.
GT = [[100.0, 590.0], [200.0, 400.0], [300.0, 300.0]]
READER_CASES = {
    "overflow stops reading": ("100 590 1e999 400 300 300 ", [GT[:1]]),
    "overflow in y drops the pair": ("100 590 200 1e999 300 300 ", [GT[:1]]),
    "NBSP is not whitespace": ("100 590\xa0200 400 300 300 ", [GT[:1]]),
    "EM SPACE is not whitespace": ("100 590 200\u2003400 300 300 ", [GT[:1]]),
    "FS (0x1c) is not whitespace": ("100 590\x1c200 400 300 300 ", [GT[:1]]),
    "lone CR is whitespace, not a line break": ("100 590 200 400\r300 300 ", [GT]),
    "VT and FF are whitespace": ("100\x0b590\x0c200 400 300 300 ", [GT]),
    "CRLF line ends": ("100 590 200 400 300 300 \r\n", [GT]),
    "exponent without digits fails the token": ("100 590 200 4e 300 300 ", [GT[:1]]),
    "underflow reads as 0": ("100 590 200 400 300 300 1e-999 1e-999", [GT + [[0.0, 0.0]]]),
    "exponent reads": ("1e2 5.9e2 200 400 300 300 ", [GT]),
}


@pytest.mark.parametrize("name", sorted(READER_CASES))
def test_culane_reader_matches_the_official_reader_on_edge_cases(tmp_path, name):
    from hdlane.datasets.culane import read_lines_file

    text, expected = READER_CASES[name]
    (tmp_path / "a.lines.txt").write_bytes(text.encode())
    lanes = read_lines_file(tmp_path / "a.lines.txt")
    assert [lane.tolist() for lane in lanes] == expected


def test_culane_reader_reports_why_it_stopped(tmp_path):
    from hdlane.datasets.culane import read_lines_file

    (tmp_path / "a.lines.txt").write_text("100 590 1e999 400 300 300 \n")
    with pytest.raises(InputError, match="line 1: stops reading at '1e999' \\(overflows a double\\)"):
        read_lines_file(tmp_path / "a.lines.txt", strict=True)


# --- full disk -------------------------------------------------------------------------------

def _no_space(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_a_full_disk_ends_the_write_saying_so_and_leaves_nothing(tmp_path, monkeypatch):
    import pyarrow.parquet as pq

    from hdlane.core import io
    from hdlane.core.model_files import save_model_file

    table = pa.table({"a": [1, 2]})

    def partly(table, where, **kwargs):  # writes some bytes, then the disk is full
        Path(where).write_bytes(b"PAR1 partial")
        raise OSError("Error writing bytes to file. Detail: [errno 28] No space left on device")

    out = tmp_path / "out"
    out.mkdir()
    monkeypatch.setattr(pq, "write_table", partly)
    with pytest.raises(OutputError, match="t.parquet: no space left on device while writing it"):
        io.write_table(out / "t.parquet", table)
    monkeypatch.setattr(torch, "save", lambda *a, **k: (_ for _ in ()).throw(
        RuntimeError("[enforce fail at inline_container.cc:626] . PytorchStreamWriter failed writing file "
                     "data/0: file write failed")))
    monkeypatch.setattr(io.shutil, "disk_usage", lambda p: type("U", (), {"free": 0})())
    with pytest.raises(OutputError, match="m.pt: no space left on device"):
        save_model_file(out / "m.pt", {"x": torch.zeros(1)})
    monkeypatch.setattr(io.cv2 if hasattr(io, "cv2") else __import__("cv2"), "imencode",
                        lambda *a, **k: _no_space())
    with pytest.raises(OutputError, match="d: no space left on device"):
        with io.atomic_dir(out / "d") as tmp:
            io.write_png(tmp / "a.png", np.zeros((4, 4), np.uint8))
    assert _leftovers(out) == []  # neither outputs nor temporary siblings


def test_an_unrelated_write_error_is_not_called_a_full_disk(tmp_path):
    from hdlane.core import io

    with pytest.raises(PermissionError):
        with io.atomic_path(tmp_path / "x.txt"):
            raise PermissionError(errno.EACCES, "Permission denied")
    assert _leftovers(tmp_path) == []


# --- preemption ------------------------------------------------------------------------------

def _run_until_sigterm(code: str, ready: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    """Start ``code`` in a fresh interpreter, SIGTERM it once ``ready`` shows in its output."""
    proc = subprocess.Popen([sys.executable, "-c", textwrap.dedent(code)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, cwd=Path(__file__).parent)
    seen, t0 = [], time.monotonic()
    for line in proc.stdout:
        seen.append(line)
        if ready in line:
            proc.send_signal(signal.SIGTERM)
            break
        assert time.monotonic() - t0 < timeout, "".join(seen)
    rest, _ = proc.communicate(timeout=timeout)
    return subprocess.CompletedProcess(proc.args, proc.returncode, "".join(seen) + rest, "")


def test_sigterm_during_detector_training_saves_a_checkpoint_the_rerun_resumes(tmp_path):
    from test_detector import CFG, POST, _lane_set

    from hdlane.detector.train import train_detector

    manifest, val = _lane_set(tmp_path, n=8)
    cfg = {**CFG, "steps": 40, "val_every": 10}
    train_detector(manifest, cfg, 0, tmp_path / "whole.pt", tmp_path / "ck1", val, POST, 0.0)
    proc = _run_until_sigterm(f"""
        import json
        from hdlane.detector.train import train_detector
        train_detector({str(manifest)!r}, json.loads({json.dumps(cfg)!r}), 0, {str(tmp_path / 'm.pt')!r},
                       {str(tmp_path / 'ck2')!r}, {str(val)!r}, json.loads({json.dumps(POST)!r}), 0.0)
        """, ready="step 10/40")
    assert proc.returncode != 0, proc.stdout
    assert "Preempted: stopped on SIGTERM" in proc.stdout and "run the job again to resume" in proc.stdout
    assert not (tmp_path / "m.pt").exists()
    (latest,) = (tmp_path / "ck2").glob("*/latest.pt")
    state = torch.load(latest, weights_only=True)
    assert 10 <= state["step"] < 40  # saved at a step boundary, not only at the last validation
    summary = train_detector(manifest, cfg, 0, tmp_path / "m.pt", tmp_path / "ck2", val, POST, 0.0)
    assert [h["step"] for h in summary["history"]] == [10, 20, 30, 40]
    a = torch.load(tmp_path / "whole.pt", weights_only=True)["model"]
    b = torch.load(tmp_path / "m.pt", weights_only=True)["model"]
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_sigterm_during_generator_training_saves_a_checkpoint_the_rerun_resumes(source_pairs, tmp_path):
    from test_generator import TINY

    from hdlane.generator.train import train_generator

    cfg = {**TINY, "iterations": 60, "checkpoint_every": 50, "keep_every": 0, "sample_every": 0, "log_every": 5}
    train_generator(source_pairs, cfg, 0, tmp_path / "whole.pt", tmp_path / "ck1")
    proc = _run_until_sigterm(f"""
        import json
        from hdlane.generator.train import train_generator
        train_generator({str(source_pairs)!r}, json.loads({json.dumps(cfg)!r}), 0, {str(tmp_path / 'g.pt')!r},
                        {str(tmp_path / 'ck2')!r})
        """, ready="iteration 10/60")
    assert proc.returncode != 0 and "Preempted: stopped on SIGTERM" in proc.stdout, proc.stdout
    assert not (tmp_path / "g.pt").exists()
    (latest,) = (tmp_path / "ck2").glob("*/latest.pt")
    assert 10 <= torch.load(latest, weights_only=True)["iteration"] < 50  # before the first periodic checkpoint
    train_generator(source_pairs, cfg, 0, tmp_path / "g.pt", tmp_path / "ck2")
    a = torch.load(tmp_path / "whole.pt", weights_only=True)["ema"]
    b = torch.load(tmp_path / "g.pt", weights_only=True)["ema"]
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_sigterm_during_synthesis_keeps_painted_scenes_for_the_rerun(source_pairs, tmp_path, monkeypatch):
    from test_generator import TINY

    from hdlane.generator import synthesize
    from hdlane.generator.train import train_generator
    from hdlane.core.io import write_table
    from hdlane.core.preemption import Preempted

    train_generator(source_pairs, TINY, 0, tmp_path / "g.pt", tmp_path / "ck")
    scenes = pd.DataFrame({"frame_id": [f"src{i:06d}" for i in range(4)], "mask": [f"m{i}.png" for i in range(4)],
                           "chunk": 0})
    write_table(source_pairs.parent / "scenes.parquet", pa.Table.from_pandas(scenes))
    args = (tmp_path / "g.pt", source_pairs.parent / "scenes.parquet", 0, 3, 7)
    synthesize.synthesize_chunk(*args, tmp_path / "whole")
    painted = synthesize.synthesize_images
    calls = []

    def paint_then_get_preempted(*a, **k):
        calls.append(1)
        if len(calls) == 2:  # SIGTERM arrives while the second scene is being painted
            os.kill(os.getpid(), signal.SIGTERM)
        return painted(*a, **k)

    monkeypatch.setattr(synthesize, "synthesize_images", paint_then_get_preempted)
    out = tmp_path / "cands" / "chunk0"
    with pytest.raises(Preempted, match="2 painted scene"):
        synthesize.synthesize_chunk(*args, out)
    assert not out.exists() and _leftovers(out.parent) == [".chunk0.partial"]
    calls.clear()
    synthesize.synthesize_chunk(*args, out)
    assert len(calls) == 2  # only the two scenes not painted before the stop
    assert _leftovers(out.parent) == ["chunk0"]
    whole_pngs = sorted((tmp_path / "whole").rglob("*.png"))
    assert whole_pngs
    for p in whole_pngs:
        assert p.read_bytes() == (out / p.relative_to(tmp_path / "whole")).read_bytes()
    assert pd.read_parquet(out / "index.parquet").equals(pd.read_parquet(tmp_path / "whole" / "index.parquet"))
    # A scene painted before the stop is not taken up when its mask changed since: same scene table
    # bytes, same model, other label pixels (masks redrawn with another line width, say).
    calls.clear()
    with pytest.raises(Preempted, match="2 painted scene"):
        synthesize.synthesize_chunk(*args, tmp_path / "again" / "chunk0")
    (source_pairs.parent / "m0.png").write_bytes((source_pairs.parent / "m3.png").read_bytes())
    calls.clear()
    monkeypatch.setattr(synthesize, "synthesize_images", lambda *a, **k: (calls.append(1), painted(*a, **k))[1])
    synthesize.synthesize_chunk(*args, tmp_path / "again" / "chunk0")
    assert len(calls) == 4  # every scene painted again: the kept ones were made from the old mask


# --- corrupt cache ---------------------------------------------------------------------------

def test_an_unreadable_workflow_file_names_the_rule_that_redoes_it():
    made_by = {"files": {"results/world/source/poses.parquet": "world",
                         "results/surroundings/source/candidates/chunk1": "synthesize"}}
    assert "rule 'world'" in redo_hint("results/world/source/poses.parquet", made_by)
    hint = redo_hint(os.path.abspath("results/surroundings/source/candidates/chunk1/src1/003.png"), made_by)
    assert "`snakemake --forcerun synthesize`" in hint
    assert redo_hint("results/surroundings/source/candidates/chunk10/index.parquet", made_by) is None
    assert redo_hint("my/own/poses.parquet", made_by) is None
    # A file reached through an index (not an input of the job) is found by the rules' output patterns.
    both = {**made_by, "patterns": [[r"results/masks/(?P<domain>source|culane)/chunk(?P<chunk>\d+)$",
                                            "masks_chunk"]]}
    hint = redo_hint("results/masks/source/chunk3/src000012.png", both)
    assert hint.startswith("results/masks/source/chunk3 is made by rule 'masks_chunk'")
    assert redo_hint("results/masks/other/chunk3/a.png", both) is None
