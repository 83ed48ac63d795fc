"""Run digests (hdlane digest): what shows two runs made the same results."""

import json

import pytest

from hdlane.cli import main
from hdlane.core.digest import compare_digests, file_digest, output_digests, read_digests, write_digests
from hdlane.core.errors import InputError


def _run(root, accuracy=0.5, seconds=12.0, run_time=31.0):
    (root / "logs").mkdir(parents=True)
    (root / "logs" / "x.log").write_text(f"took {seconds}")
    (root / "detector" / "r" / "cache").mkdir(parents=True)
    (root / "detector" / "r" / "cache" / f"train-{int(seconds)}.npz").write_bytes(b"cache")
    (root / "detector" / "r" / "train.json").write_text(json.dumps(
        {"selected_step": 40, "train_seconds": seconds, "history": [{"step": 40, "iterations_per_s": 1 / seconds}]}))
    (root / "predictions.json").write_text("\n".join(json.dumps({"raw_file": f"{i}.jpg", "lanes": [[1, 2]],
                                                                 "run_time": run_time + i}) for i in range(3)) + "\n")
    (root / "evaluation.json").write_text(json.dumps({"accuracy": accuracy, "over_run_time": int(run_time > 200)}))
    (root / "mask.png").write_bytes(b"\x89PNG...")


def test_timings_logs_and_caches_do_not_count_but_results_do(tmp_path):
    _run(tmp_path / "a")
    _run(tmp_path / "b", seconds=99.0, run_time=250.0)  # a slower run of the same results
    a, b = output_digests(tmp_path / "a"), output_digests(tmp_path / "b")
    assert a == b and sorted(a) == ["detector/r/train.json", "evaluation.json", "mask.png", "predictions.json"]
    _run(tmp_path / "c", accuracy=0.51)
    assert compare_digests(a, output_digests(tmp_path / "c")) == {"missing": [], "new": [],
                                                                   "changed": ["evaluation.json"]}


def test_digest_file_round_trip_and_cli_exit_codes(tmp_path, capsys):
    _run(tmp_path / "a")
    _run(tmp_path / "c", accuracy=0.9)
    assert write_digests(tmp_path / "a", tmp_path / "a.txt") == 4
    assert read_digests(tmp_path / "a.txt") == output_digests(tmp_path / "a")
    assert main(["digest", str(tmp_path / "a"), "--against", str(tmp_path / "a.txt")]) == 0
    assert main(["digest", str(tmp_path / "c"), "--against", str(tmp_path / "a.txt")]) == 1
    assert "changed\tevaluation.json" in capsys.readouterr().out


def test_a_bad_digest_file_is_named(tmp_path):
    (tmp_path / "d.txt").write_text("not a digest line\n")
    with pytest.raises(InputError, match="d.txt: line 1: expected"):
        read_digests(tmp_path / "d.txt")
    with pytest.raises(InputError, match="is not a results folder"):
        output_digests(tmp_path / "none")


def test_model_files_are_byte_identical_for_equal_states_and_digested_by_content(tmp_path):
    import torch

    from hdlane.core.model_files import save_model_file

    state = {"model": {"w": torch.arange(6.0).view(2, 3)}, "config": "{}"}
    save_model_file(tmp_path / "a.pt", state)
    save_model_file(tmp_path / "b" / "a.pt", state)  # another folder, another temporary name
    assert (tmp_path / "a.pt").read_bytes() == (tmp_path / "b" / "a.pt").read_bytes()
    torch.save(state, tmp_path / "old.pt")  # how files were written before: named inner folder
    assert (tmp_path / "old.pt").read_bytes() != (tmp_path / "a.pt").read_bytes()
    assert file_digest(tmp_path / "old.pt") == file_digest(tmp_path / "a.pt")
    save_model_file(tmp_path / "c.pt", {**state, "config": "{\"x\": 1}"})
    assert file_digest(tmp_path / "c.pt") != file_digest(tmp_path / "a.pt")


def test_a_resumed_optimizer_state_is_written_as_the_uninterrupted_one(tmp_path):
    """Pickle refers back to a string wherever the same object recurs, so which equal strings are
    one object changed a checkpoint's bytes: a resumed run's Adam state holds "step" as read from
    its checkpoint, the uninterrupted run's the code's own. Equal states must give equal files."""
    import io

    import torch

    from hdlane.core.model_files import save_model_file

    def step(model, opt):
        opt.zero_grad()
        model(torch.ones(1, 3)).sum().backward()
        opt.step()

    def two_steps(resume: bool, out):
        torch.manual_seed(0)
        model = torch.nn.Linear(3, 2)
        opt = torch.optim.Adam(model.parameters(), lr=0.1)
        step(model, opt)
        if resume:  # the checkpoint round trip of a killed and resumed run
            buf = io.BytesIO()
            torch.save({"model": model.state_dict(), "optimizer": opt.state_dict()}, buf)
            buf.seek(0)
            saved = torch.load(buf, weights_only=True)
            model.load_state_dict(saved["model"])
            opt = torch.optim.Adam(model.parameters(), lr=0.1)
            opt.load_state_dict(saved["optimizer"])
        step(model, opt)
        save_model_file(out, {"model": model.state_dict(), "optimizer": opt.state_dict(), "step": 2})
        return out.read_bytes()

    assert two_steps(False, tmp_path / "a.pt") == two_steps(True, tmp_path / "b.pt")


def test_a_markdown_table_compares_without_its_timing_columns(tmp_path):
    def tables(train_s, f1):
        return ("# Results\n\n| run | images | train s | F1 |\n|---|---|---|---|\n"
                f"| ours-source-s0 | 24 | {train_s} | {f1} |\n\nA paragraph: 12 s of text stays.\n")
    paths = []
    for name, train_s, f1 in (("a", "1.50", "0.412"), ("b", "0.65", "0.412"), ("c", "1.50", "0.413")):
        (tmp_path / name).mkdir()
        (tmp_path / name / "tables.md").write_text(tables(train_s, f1))
        paths.append(tmp_path / name / "tables.md")
    a, b, c = (file_digest(p) for p in paths)
    assert a == b and a != c  # the time does not count, the score does
    (tmp_path / "b" / "tables.md").write_text(tables("0.65", "0.412").replace("12 s of", "13 s of"))
    assert file_digest(tmp_path / "b" / "tables.md") != a  # only table columns headed as times are blanked
