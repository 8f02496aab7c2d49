#!/usr/bin/env python3
"""Outlier loop-closure benchmark: nlslam's robust kernels and GNC next to GTSAM's, same files, same run.

Generates (seeded, into a temporary directory) M3500, INTEL and CSAIL with 10 / 30 / 50 % wrong
loop closures of three kinds (uniform, local, grouped; see crates/solver/examples/outliers.rs),
then for every file runs, interleaved:

  nlslam  `nlslam solve FILE --json --robust R --out O.g2o` (R = none, huber, cauchy, gm, tukey
          (kernels on the loop closures, LM), gnc (TLS), gnc-gm); time = its solve_ms
          (optimisation alone, file reading excluded);
  GTSAM   LevenbergMarquardtOptimizer on the graph with noiseModel.Robust(mEstimator.K) on the
          loop closures (same kernels, same k); GncLMOptimizer (TLS, GTSAM 4.3's default, and GM)
          with the prior and odometry as known inliers, in a subprocess killed after
          --gnc-limit seconds; time = optimize() alone (construction excluded).

Both anchor pose 0 with a prior of sigmas (1e-3, 1e-3, 1e-4) at its initial value. ATE = RMSE of
the positions against the outlier-free optimum (GTSAM LM on the file without wrong closures), no
alignment (both anchored the same way); the map diameter is the largest distance between two
poses of that optimum.

Usage (from the repository root):
  cargo build --release -p nlslam-cli
  cargo build --release -p nlslam-solver --example outliers
  /work/venv/bin/python crates/solver/benches/outliers_gtsam.py \
      --nlslam target/release/nlslam --generator target/release/examples/outliers
"""
import argparse, json, os, shutil, subprocess, sys, tempfile, time

import gtsam
import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
DATA = os.path.abspath(os.path.join(ROOT, "..", "shared", "data", "posegraphs"))
DATASETS = [("M3500", "M3500"), ("INTEL", "intel"), ("CSAIL", "csail")]
KINDS = ["uniform", "local", "grouped"]
RATES = [10, 30, 50]
# name -> (GTSAM mEstimator, k) with nlslam's defaults (GTSAM's)
KERNELS = {
    "huber": (gtsam.noiseModel.mEstimator.Huber, 1.345),
    "cauchy": (gtsam.noiseModel.mEstimator.Cauchy, 0.1),
    "gm": (gtsam.noiseModel.mEstimator.GemanMcClure, 1.0),
    "tukey": (gtsam.noiseModel.mEstimator.Tukey, 4.6851),
}
PRIOR = gtsam.noiseModel.Diagonal.Sigmas(np.array([1e-3, 1e-3, 1e-4]))


def load(path):
    """GTSAM graph with the pose-0 prior appended, initial values, odometry/prior mask."""
    graph, initial = gtsam.readG2o(path, False)
    graph.add(gtsam.PriorFactorPose2(0, initial.atPose2(0), PRIOR))
    known = []
    for i in range(graph.size()):
        k = graph.at(i).keys()
        known.append(len(k) == 1 or abs(k[1] - k[0]) == 1)
    return graph, initial, known


def robust_graph(graph, known, kernel):
    est, k = KERNELS[kernel]
    g = gtsam.NonlinearFactorGraph()
    for i in range(graph.size()):
        f = graph.at(i)
        if known[i]:
            g.add(f)
        else:
            noise = gtsam.noiseModel.Robust.Create(est.Create(k), f.noiseModel())
            ks = f.keys()
            g.add(gtsam.BetweenFactorPose2(ks[0], ks[1], f.measured(), noise))
    return g


def positions(values, n):
    return np.array([[values.atPose2(i).x(), values.atPose2(i).y()] for i in range(n)])


def read_g2o_positions(path):
    xy = {}
    with open(path) as fh:
        for line in fh:
            if line.startswith("VERTEX_SE2"):
                p = line.split()
                xy[int(p[1])] = (float(p[2]), float(p[3]))
    return np.array([xy[i] for i in range(len(xy))])


def diameter(p):
    best = 0.0
    for i in range(0, len(p), 512):
        d = np.linalg.norm(p[i:i + 512, None, :] - p[None, :, :], axis=2)
        best = max(best, float(d.max()))
    return best


def ate(p, ref):
    return float(np.sqrt(np.mean(np.sum((p - ref) ** 2, axis=1))))


def gtsam_lm(graph, initial):
    opt = gtsam.LevenbergMarquardtOptimizer(graph, initial, gtsam.LevenbergMarquardtParams())
    t = time.perf_counter()
    result = opt.optimize()
    return result, (time.perf_counter() - t) * 1e3, opt.iterations()


def gnc_worker(path, loss, out):
    """Subprocess body: GTSAM GncLMOptimizer on `path`, positions written to `out` (.npy)."""
    graph, initial, known = load(path)
    params = gtsam.GncLMParams()
    params.setLossType(gtsam.GncLossType.TLS if loss == "tls" else gtsam.GncLossType.GM)
    params.setKnownInliers([i for i, k in enumerate(known) if k])
    opt = gtsam.GncLMOptimizer(graph, initial, params)
    t = time.perf_counter()
    result = opt.optimize()
    ms = (time.perf_counter() - t) * 1e3
    np.save(out, positions(result, initial.size()))
    w = np.array(opt.getWeights())
    print(json.dumps({"ms": ms, "rejected": [int(i) for i in np.flatnonzero(w < 0.5)]}))


def gtsam_gnc(path, loss, limit, tmp):
    out = os.path.join(tmp, f"gnc_{loss}.npy")
    try:
        r = subprocess.run([sys.executable, __file__, "--gnc-worker", path, loss, out],
                           capture_output=True, text=True, timeout=limit)
    except subprocess.TimeoutExpired:
        return None
    if r.returncode != 0:
        raise RuntimeError(f"GTSAM GNC failed on {path}: {r.stderr.strip()[-400:]}")
    j = json.loads(r.stdout.strip().splitlines()[-1])
    j["positions"] = np.load(out)
    return j


def ours(binary, path, robust, tmp):
    out = os.path.join(tmp, "ours.g2o")
    r = subprocess.run([binary, "solve", path, "--json", "--robust", robust, "--out", out],
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"nlslam --robust {robust} failed on {path}: {r.stderr.strip()}")
    j = json.loads(r.stdout)
    j["positions"] = read_g2o_positions(out)
    return j


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--nlslam", default=os.path.join(ROOT, "target", "release", "nlslam"))
    ap.add_argument("--generator", default=os.path.join(ROOT, "target", "release", "examples", "outliers"))
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--datasets", nargs="*", default=[d[0] for d in DATASETS])
    ap.add_argument("--kinds", nargs="*", default=KINDS)
    ap.add_argument("--rates", nargs="*", type=int, default=RATES)
    ap.add_argument("--kernels", nargs="*", default=list(KERNELS), help="robust kernels to run (LM)")
    ap.add_argument("--gnc-losses", nargs="*", default=["tls", "gm"])
    ap.add_argument("--gtsam-gnc-kinds", nargs="*", default=KINDS,
                    help="kinds on which GTSAM's GNC runs (it is slow)")
    ap.add_argument("--gnc-limit", type=float, default=120.0, help="seconds per GTSAM GNC run")
    ap.add_argument("--skip-least-squares", action="store_true",
                    help="drop the plain least-squares rows (GTSAM LM takes minutes on M3500 with outliers)")
    ap.add_argument("--json", help="also write every row to this file")
    ap.add_argument("--gnc-worker", nargs=3, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.gnc_worker:
        gnc_worker(*a.gnc_worker)
        return
    tmp = tempfile.mkdtemp(prefix="nlslam-outliers-")
    gen = subprocess.run([a.generator, tmp, "--seed", str(a.seed),
                          *[os.path.join(DATA, f + ".g2o") for n, f in DATASETS if n in a.datasets]],
                         capture_output=True, text=True, check=True)
    sys.stderr.write(gen.stdout)
    rows = []
    print("| dataset | kind | rate | method | ours ATE m | GTSAM ATE m | ours % diam | GTSAM % diam "
          "| ours it | GTSAM it | ours wrong kept / true lost | GTSAM wrong kept / true lost "
          "| ours ms | GTSAM ms | ratio |")
    print("|---|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, stem in DATASETS:
        if name not in a.datasets:
            continue
        clean = os.path.join(tmp, f"{stem}_clean.g2o")
        graph, initial, known = load(clean)
        n_true = graph.size() - 1  # the file's edges (the prior is appended last)
        ref_vals, _, _ = gtsam_lm(graph, initial)
        n = initial.size()
        ref = positions(ref_vals, n)
        diam = diameter(ref)
        sys.stderr.write(f"{name}: {n} poses, diameter {diam:.2f} m\n")
        for kind in a.kinds:
            for rate in a.rates:
                path = os.path.join(tmp, f"{stem}_{kind}_{rate}.g2o")
                g, init, kn = load(path)
                methods = ([] if a.skip_least_squares else ["none"]) + [
                    *a.kernels, *[("gnc" if l == "tls" else "gnc-gm") for l in a.gnc_losses]]
                n_wrong = g.size() - 1 - n_true

                def split(rejected):
                    """(wrong closures kept, true closures lost) from the rejected factor indices."""
                    if rejected is None:
                        return ""
                    rej = set(rejected)
                    kept = sum(1 for i in range(n_true, n_true + n_wrong) if i not in rej)
                    lost = sum(1 for i in rej if i < n_true)
                    return f"{kept} / {lost}"
                for m in methods:
                    o = ours(a.nlslam, path, m, tmp)
                    g_rej = None
                    o_ate = ate(o["positions"], ref)
                    if m == "none":
                        vals, g_ms, g_it = gtsam_lm(g, init)
                        g_ate = ate(positions(vals, n), ref)
                    elif m in KERNELS:
                        vals, g_ms, g_it = gtsam_lm(robust_graph(g, kn, m), init)
                        g_ate = ate(positions(vals, n), ref)
                    elif kind in a.gtsam_gnc_kinds:
                        loss = "tls" if m == "gnc" else "gm"
                        r = gtsam_gnc(path, loss, a.gnc_limit, tmp)
                        if r is None:
                            g_ate, g_ms, g_it = float("nan"), float("inf"), None
                        else:
                            g_ate, g_ms, g_it = ate(r["positions"], ref), r["ms"], None
                            g_rej = r["rejected"]
                    else:
                        g_ate, g_ms, g_it = float("nan"), float("nan"), None
                    row = {
                        "dataset": name, "kind": kind, "rate": rate, "method": m,
                        "ours_ate_m": o_ate, "gtsam_ate_m": g_ate, "diameter_m": diam,
                        "ours_iterations": o["iterations"], "gtsam_iterations": g_it,
                        "ours_inner_iterations": o.get("inner_iterations"),
                        "ours_ms": o["solve_ms"], "gtsam_ms": g_ms,
                        "ours_termination": o["termination"],
                        "ours_rejected": len(o["rejected"]) if "rejected" in o else None,
                        "ours_wrong_kept_true_lost": split(o.get("rejected")),
                        "gtsam_wrong_kept_true_lost": split(g_rej),
                        "ours_recheck_rounds": o.get("recheck_rounds"),
                    }
                    rows.append(row)
                    gtxt = "timeout" if g_ms == float("inf") else (
                        "n/a" if g_ms != g_ms else f"{g_ms:.1f}")
                    it = o["iterations"] if o.get("inner_iterations") is None else \
                        f"{o['iterations']} ({o['inner_iterations']})"
                    print(f"| {name} | {kind} | {rate} | {m} | {o_ate:.3g} | {g_ate:.3g} | "
                          f"{100 * o_ate / diam:.3g} | {100 * g_ate / diam:.3g} | {it} | "
                          f"{'' if g_it is None else g_it} | {split(o.get('rejected'))} | {split(g_rej)} | "
                          f"{o['solve_ms']:.1f} | {gtxt} | "
                          f"{(o['solve_ms'] / g_ms) if g_ms == g_ms and g_ms not in (0, float('inf')) else float('nan'):.3f} |",
                          flush=True)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"seed": a.seed, "rows": rows}, fh, indent=1)
    shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
