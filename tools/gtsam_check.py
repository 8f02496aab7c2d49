#!/usr/bin/env python3
"""GTSAM reads what `nlslam solve --out F.g2o` writes, and agrees on its error.

    tools/gtsam_check.py [--nlslam BIN] FILE.g2o [FILE.g2o ...]

For each file: `nlslam solve FILE --json --out OPT.g2o` (LM, the first pose anchored by a prior
with sigmas 1e-3 m, 1e-3 m, 1e-4 rad at its initial value, as GTSAM's examples do), then GTSAM's
`readG2o(OPT.g2o)` gives the graph and our optimum; the same prior is added (at the first
pose's value in the *input* file, as nlslam anchors it) and GTSAM's `graph.error(optimum)` is
compared with nlslam's `final_error` (both ½ Σ ‖whitened residual‖²). As a benchmark it also runs
GTSAM's own LM from the input file and prints both errors and times. Exits 1 when an error
differs by more than 1e-9 relative (1e-12 absolute). Needs the `gtsam` Python package
(`tools/fetch-pytools.sh`).
"""

import argparse
import json
import pathlib
import subprocess
import sys
import tempfile
import time

import gtsam
import numpy as np

SIGMAS = np.array([1e-3, 1e-3, 1e-4])


def first_pose_id(path: pathlib.Path) -> int:
    with open(path) as f:
        for line in f:
            t = line.split()
            if t and t[0] == "VERTEX_SE2":
                return int(t[1])
    raise SystemExit(f"{path}: no VERTEX_SE2 line")


def with_prior(graph, key: int, pose):
    g = gtsam.NonlinearFactorGraph(graph)
    g.add(gtsam.PriorFactorPose2(key, pose, gtsam.noiseModel.Diagonal.Sigmas(SIGMAS)))
    return g


def check(nlslam: str, path: pathlib.Path, tmp: pathlib.Path) -> bool:
    out = tmp / (path.stem + ".opt.g2o")
    r = subprocess.run(
        [nlslam, "solve", str(path), "--json", "--out", str(out)],
        check=True, capture_output=True, text=True,
    )
    ours = json.loads(r.stdout)
    key = first_pose_id(path)
    graph_in, initial = gtsam.readG2o(str(path), False)
    anchor = initial.atPose2(key)
    graph_opt, optimum = gtsam.readG2o(str(out), False)
    g = with_prior(graph_opt, key, anchor)
    err = g.error(optimum)
    t = time.perf_counter()
    gtsam_result = gtsam.LevenbergMarquardtOptimizer(
        with_prior(graph_in, key, anchor), initial, gtsam.LevenbergMarquardtParams()
    ).optimize()
    gtsam_ms = (time.perf_counter() - t) * 1e3
    gtsam_err = with_prior(graph_in, key, anchor).error(gtsam_result)
    diff = abs(err - ours["final_error"])
    ok = diff <= max(1e-12, 1e-9 * abs(ours["final_error"]))
    print(
        f"{path.name}: nlslam final_error {ours['final_error']:.12g} ({ours['solve_ms']:.1f} ms), "
        f"GTSAM error on nlslam's optimum {err:.12g} (|diff| {diff:.3g}) {'ok' if ok else 'MISMATCH'}; "
        f"GTSAM's own LM: {gtsam_err:.12g} ({gtsam_ms:.1f} ms)"
    )
    return ok


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+", type=pathlib.Path)
    ap.add_argument("--nlslam", default="target/release/nlslam")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        results = [check(a.nlslam, f, pathlib.Path(d)) for f in a.files]
    return 0 if all(results) else 1


if __name__ == "__main__":
    sys.exit(main())
