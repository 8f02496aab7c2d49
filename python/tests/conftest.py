"""Paths shared by the tests: the repository root, and the `nlslam` binary the CLI checks run
(`NLSLAM_BIN`, default `target/debug/nlslam` as `cargo test` builds it)."""

import os
import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
EPISODES = ROOT / "instructions" / "oc2d.jsonl"
# Every test runs the compiled-in phrase table: the model is not needed for these checks.
CONFIG = {"text": {"encoder": "table"}}


def nlslam_bin() -> pathlib.Path:
    exe = os.environ.get("NLSLAM_BIN")
    if exe:
        return pathlib.Path(exe)
    for p in (ROOT / "target" / "debug" / "nlslam", ROOT / "target" / "release" / "nlslam"):
        if p.exists():
            return p
    found = shutil.which("nlslam")
    if found:
        return pathlib.Path(found)
    if os.environ.get("CI") == "true":
        pytest.fail("no nlslam binary (set NLSLAM_BIN or run cargo build --bin nlslam)")
    pytest.skip("no nlslam binary (set NLSLAM_BIN or run cargo build --bin nlslam)")


def run(*args: str) -> str:
    return subprocess.run(
        [str(nlslam_bin()), *args], check=True, capture_output=True, text=True, cwd=ROOT
    ).stdout
