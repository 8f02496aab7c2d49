"""`nlslam.parse` and `nlslam.solve` against the CLI's own output."""

import json

import numpy as np
import pytest

import nlslam
from conftest import ROOT, run

DATA = ROOT.parent / "shared" / "data" / "posegraphs"


def test_parse_matches_the_cli():
    text = "go forward to the blue chair, turn left, stop at the wooden table"
    g = nlslam.parse(text)
    assert {"waypoints", "landmarks", "transitions", "relations"} <= set(g)
    cli = json.loads(run("parse", text))
    assert {k: g[k] for k in cli if k in g} == {k: cli[k] for k in cli if k in g}


def test_parse_refuses_with_a_python_exception():
    with pytest.raises(ValueError):
        nlslam.parse("x" * 100_000)


def test_solve_returns_arrays_matching_the_cli():
    path = DATA / "intel.g2o"
    if not path.exists():
        pytest.skip(f"{path} missing")
    r = nlslam.solve(str(path), method="lm")
    assert r["poses"].shape == (len(r["pose_ids"]), 3)
    cli = json.loads(run("solve", str(path), "--json"))
    assert r["final_error"] == pytest.approx(cli["final_error"], rel=1e-12)
    assert len(r["pose_ids"]) == cli["poses"]
    with pytest.raises(ValueError, match="method `x`"):
        nlslam.solve(str(path), method="x")
