"""Shared fixtures: the repository, and the Rust programs the tests check the
Python package against (the `flatloops` command line and the
`controller_commands` example), built with cargo if they are not there yet.

Where the tests go:

* test_flights.py     run / compare / sweep against the command line's files
* test_errors.py      bad scenarios, specs and settings raise ScenarioError
* test_controllers.py the registry's controllers against the Rust library, bit for bit
* test_loop.py        vehicles, trajectories and the plant in a loop of one's own
* test_gym.py         the Gymnasium environment
"""

import os
import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]


def target_dir() -> pathlib.Path:
    return pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))


def _built(path: pathlib.Path, cargo_args) -> pathlib.Path:
    """Builds (or finds up to date: a second or so) a release program of the workspace."""
    if shutil.which("cargo"):
        subprocess.run(["cargo", "build", "--release", "--quiet", *cargo_args], cwd=ROOT, check=True)
    assert path.exists(), f"{path} was not built"
    return path


@pytest.fixture(scope="session")
def root() -> pathlib.Path:
    return ROOT


@pytest.fixture(scope="session")
def cli() -> pathlib.Path:
    """The `flatloops` binary (release)."""
    return _built(target_dir() / "release" / "flatloops", ["-p", "flatloops-cli", "--bin", "flatloops"])


@pytest.fixture(scope="session")
def commands_program() -> pathlib.Path:
    """The `controller_commands` example (release): reference commands from the Rust library."""
    return _built(
        target_dir() / "release" / "examples" / "controller_commands",
        ["-p", "flatloops-experiments", "--example", "controller_commands"],
    )
