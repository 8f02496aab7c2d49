#!/usr/bin/env python3
"""Side-by-side: GTSAM (PyPI gtsam) and `nlslam solve` on the same files, in the same run.

Batch: for every dataset, alternately times GTSAM's LevenbergMarquardtOptimizer.optimize()
(construction excluded, as gtsam_reference.json) and `nlslam solve FILE --json --repeat INNER`
(its solve_ms, the in-process median, covers graph checks, ordering, symbolic analysis and all
iterations; file reading excluded), `--repeat` rounds; reports medians and ours / GTSAM.
Incremental (--incremental): M3500 and INTEL fed pose by pose (one update per pose; a new pose
starts at the previous estimate composed with its odometry), iSAM2 defaults vs
`nlslam solve --incremental`; per-update p50 / p99.

Usage (from the repository root):
  cargo build --release -p nlslam-cli
  /work/venv-gtsam/bin/python crates/solver/benches/compare_gtsam.py [--repeat 5] [--incremental]
"""
import argparse, json, os, statistics, subprocess, sys, time

import gtsam
import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
DATA = os.path.abspath(os.path.join(ROOT, "..", "shared", "data", "posegraphs"))

# name, file, loader
DATASETS = [
    ("M3500", "M3500.g2o", "g2o"),
    ("manhattanOlson3500", "manhattanOlson3500.g2o", "g2o"),
    ("INTEL", "intel.g2o", "g2o"),
    ("INTEL943", "intel943.g2o", "g2o"),
    ("CSAIL", "csail.g2o", "g2o"),
    ("CSAIL_toro", "csail.toro", "toro"),
    ("FR079", "FR079.g2o", "g2o"),
    ("MITb", "MITb.g2o", "g2o"),
    ("city10000", "city10000.g2o", "g2o"),
    ("example_graph_BR", "example.graph", "gtsam_text"),
    ("victoria_park", "victoria_park.txt", "gtsam_text"),
    ("cityTrees10000", "cityTrees10000.txt", "isam_text"),
]

PRIOR = gtsam.noiseModel.Diagonal.Sigmas(np.array([1e-3, 1e-3, 1e-4]))


def load(path, loader):
    if loader == "g2o":
        graph, initial = gtsam.readG2o(path, False)
    elif loader == "toro":
        graph, initial = gtsam.load2D(path, None, 0, False, True, gtsam.NoiseFormat.NoiseFormatTORO)
    elif loader == "gtsam_text":
        graph, initial = gtsam.load2D(path)
    else:
        return None, None
    graph.add(gtsam.PriorFactorPose2(0, initial.atPose2(0), PRIOR))
    return graph, initial


def gtsam_lm(graph, initial):
    params = gtsam.LevenbergMarquardtParams()
    opt = gtsam.LevenbergMarquardtOptimizer(graph, initial, params)
    t = time.perf_counter()
    result = opt.optimize()
    dt = time.perf_counter() - t
    return dt * 1e3, graph.error(result), opt.iterations()


def ours(binary, path, extra=()):
    out = subprocess.run([binary, "solve", path, "--json", *extra], capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"nlslam failed on {path}: {out.stderr.strip()}")
    return json.loads(out.stdout)


def batch(args, ref):
    rows = []
    for name, file, loader in DATASETS:
        if args.datasets and name not in args.datasets:
            continue
        path = os.path.join(DATA, file)
        graph, initial = load(path, loader)
        g_times, o_times = [], []
        g_err = g_it = None
        o = None
        for _ in range(args.repeat):
            if graph is not None:
                t, g_err, g_it = gtsam_lm(graph, initial)
                g_times.append(t)
            # our binary repeats in-process too (median of --inner runs), as GTSAM's optimize()
            # calls all run in one warm Python process
            o = ours(args.nlslam, path, ["--repeat", str(args.inner)])
            o_times.append(o["solve_ms"])
        r = ref.get(name, {})
        if graph is None:  # cityTrees: GTSAM needs a Python CustomFactor (not comparable)
            g_err = r.get("LM", {}).get("final_error")
            g_it = r.get("LM", {}).get("iterations")
            g_ms = r.get("LM", {}).get("time_s_median", float("nan")) * 1e3
            src = "ref"
        else:
            g_ms = statistics.median(g_times)
            src = "run"
        o_ms = statistics.median(o_times)
        rows.append((name, g_err, o["final_error"], g_it, o["iterations"], g_ms, o_ms, src))
    print("| dataset | GTSAM LM error | nlslam LM error | rel. diff | GTSAM it | nlslam it | GTSAM ms | nlslam ms | ratio |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, ge, oe, gi, oi, gm, om, src in rows:
        rel = (oe - ge) / ge
        mark = "" if oe <= ge * (1 + 1e-6) else " **worse**"
        gms = f"{gm:.1f}" + (" (ref, Python CustomFactor)" if src == "ref" else "")
        ratio = f"{om / gm:.3f}" if src == "run" else "n/a"
        print(f"| {name} | {ge:.9g} | {oe:.9g} | {rel:+.2e}{mark} | {gi} | {oi} | {gms} | {om:.1f} | {ratio} |")
    return rows


def isam2_replay(graph, initial):
    """One iSAM2 update per pose; returns (per-update ms list, final error)."""
    steps = {}
    prior = None
    for i in range(graph.size()):
        f = graph.at(i)
        keys = f.keys()
        if len(keys) == 1:
            prior = f
            continue
        steps.setdefault(max(keys), []).append(f)
    isam = gtsam.ISAM2(gtsam.ISAM2Params())
    known = set()
    times = []
    order = sorted(set(steps) | {0})
    for k in order:
        g = gtsam.NonlinearFactorGraph()
        v = gtsam.Values()
        if k == 0:
            g.add(prior)
            v.insert(0, initial.atPose2(0))
            known.add(0)
        for f in steps.get(k, []):
            g.add(f)
            a, b = f.keys()
            for new, old in ((b, a), (a, b)):
                if new not in known and not v.exists(new):
                    if old in known and isinstance(f, gtsam.BetweenFactorPose2):
                        est = isam.calculateEstimatePose2(old)
                        z = f.measured()
                        v.insert(new, est.compose(z) if new == b else est.compose(z.inverse()))
                    else:
                        v.insert(new, initial.atPose2(new))
        t = time.perf_counter()
        isam.update(g, v)
        times.append((time.perf_counter() - t) * 1e3)
        for key in v.keys():
            known.add(key)
    full = gtsam.NonlinearFactorGraph(graph)
    return times, full.error(isam.calculateEstimate())


def pct(xs, q):
    s = sorted(xs)
    return s[int(round((len(s) - 1) * q))]


def incremental(args):
    print()
    print("| dataset | iSAM2 p50 ms | nlslam p50 ms | iSAM2 p99 ms | nlslam p99 ms | iSAM2 total s | nlslam total s | iSAM2 final error | nlslam final error |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, file in (("M3500", "M3500.g2o"), ("INTEL", "intel.g2o")):
        path = os.path.join(DATA, file)
        graph, initial = load(path, "g2o")
        times, err = isam2_replay(graph, initial)
        o = ours(args.nlslam, path, ["--incremental"])
        print(f"| {name} | {pct(times, .5):.3f} | {o['per_update_ms_p50']:.3f} | {pct(times, .99):.3f} | "
              f"{o['per_update_ms_p99']:.3f} | {sum(times) / 1e3:.2f} | {o['total_update_s']:.2f} | {err:.6f} | {o['final_error']:.6f} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--nlslam", default=os.path.join(ROOT, "target", "release", "nlslam"))
    ap.add_argument("--repeat", type=int, default=3, help="interleaved rounds (GTSAM run, nlslam run)")
    ap.add_argument("--inner", type=int, default=10,
                    help="in-process repeats of nlslam per round (median; 10 keeps a preempted run "
                         "on a loaded machine from setting a small dataset's figure)")
    ap.add_argument("--datasets", nargs="*")
    ap.add_argument("--incremental", action="store_true")
    ap.add_argument("--no-batch", action="store_true")
    args = ap.parse_args()
    with open(os.path.join(DATA, "gtsam_reference.json")) as f:
        ref = {d["name"]: d for d in json.load(f)["datasets"]}
    print(f"gtsam {gtsam.__version__ if hasattr(gtsam, '__version__') else '?'}, nlslam {args.nlslam}, repeat {args.repeat}")
    if not args.no_batch:
        batch(args, ref)
    if args.incremental:
        incremental(args)


if __name__ == "__main__":
    sys.exit(main())
