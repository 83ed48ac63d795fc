"""The conda env the rules name pins the same versions as constraints-cpu.txt (the CI pins)."""

import re

import yaml

from conftest import ROOT


def _constraints():
    pins = {}
    for line in (ROOT / "constraints-cpu.txt").read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, version = line.split("==")
            pins[name.lower()] = version
    return pins


def test_conda_env_matches_constraints():
    env = yaml.safe_load((ROOT / "envs" / "hdlane.yaml").read_text())
    pins = _constraints()
    conda = {}
    for dep in env["dependencies"]:
        if isinstance(dep, str) and "=" in dep:
            name, version = re.split(r"\s*=\s*", dep, maxsplit=1)
            conda[name.lower()] = version
    conda.pop("python")
    if "pytorch" in conda:  # conda-forge's name for torch
        conda["torch"] = conda.pop("pytorch")
    for name, version in conda.items():
        assert pins.get(name) == version, f"envs/hdlane.yaml pins {name}={version}, constraints {pins.get(name)}"


def test_every_runtime_dependency_is_pinned():
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    pins = _constraints()
    for requirement in project["dependencies"] + project["optional-dependencies"]["test"]:
        name = re.split(r"[<>=!~\[; ]", requirement, maxsplit=1)[0].lower()
        assert name in pins, f"{name} is not pinned in constraints-cpu.txt"
