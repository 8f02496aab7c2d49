#!/usr/bin/env bash
# The tuning protocol of issue 13: every method gets the same budget, on val_unseen only.
#
#   tools/tune.sh            # sweeps, selection, results/tuning.md
#
# Budget, the same for every method: a 3 x 3 grid (9 configurations, the current default at
# its centre) of the method's text-match threshold and of the radius at which it counts a
# target as reached, x all val_unseen episodes x 1 run seed. Selection rule, the same for
# every method: the highest SR; ties broken by SPL; a remaining tie keeps the default.
# Environment: NLSLAM [<repo>/target/release/nlslam], RUNS [<repo>/target/tuning],
# RESULTS [<repo>/results], SEED [0], THREADS [2], EPISODES [instructions/val_unseen.jsonl].
# Needs bash and python3 (standard library only). Resumable (nlslam sweep skips finished cells).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
NLSLAM=${NLSLAM:-$ROOT/target/release/nlslam}
RUNS=${RUNS:-$ROOT/target/tuning}
RESULTS=${RESULTS:-$ROOT/results}
SEED=${SEED:-0}
THREADS=${THREADS:-2}
EPISODES=${EPISODES:-instructions/val_unseen.jsonl}
cd "$ROOT"

# method | threshold key | reach key | reach values | the defaults before this tuning (threshold, reach)
GRIDS=(
  "nlslam|agent.similarity_threshold|agent.waypoint_reached_m|0.35,0.5,0.75|0.8|0.5"
  "objectnav|baselines.objectnav.similarity_threshold|baselines.objectnav.reach_m|0.75,1,1.5|0.8|1"
  "planner|baselines.planner.similarity_threshold|baselines.planner.reach_m|0.75,1,1.5|0.8|1"
)
THRESHOLDS=0.75,0.8,0.85

start=$(date -u +%Y-%m-%dT%H:%M:%SZ)
for g in "${GRIDS[@]}"; do
  IFS='|' read -r method tkey rkey rvals _ _ <<<"$g"
  "$NLSLAM" sweep --episodes "$EPISODES" --method "$method" --seed "$SEED" --threads "$THREADS" \
    --grid "$tkey=$THRESHOLDS" --grid "$rkey=$rvals" --out "$RUNS/$method" >&2
done
end=$(date -u +%Y-%m-%dT%H:%M:%SZ)

commit=$(git rev-parse HEAD)
dirty=$(git status --porcelain --untracked-files=no | head -c1)
fp=$(grep -v '^#' results/defaults.fingerprint | head -1)
ep_hash=$(python3 -c "import sys;h=0xcbf29ce484222325
for b in open(sys.argv[1],'rb').read(): h=((h^b)*0x100000001b3)&0xffffffffffffffff
print('%016x'%h)" "$EPISODES")

python3 - "$RUNS" "$RESULTS/tuning.md" "$start" "$end" "$commit${dirty:+-dirty}" "$fp" "$EPISODES" "$ep_hash" "${GRIDS[@]}" <<'PY'
import csv, sys, os
runs, out, start, end, commit, fp, episodes, ep_hash = sys.argv[1:9]
grids = [g.split('|') for g in sys.argv[9:]]
lines = []
w = lines.append
w("# Tuning: the same budget for every method, on val_unseen (issue 13)\n")
import json
def cell_metrics(method, r):
    return json.load(open(os.path.join(runs, method, r["dir"], "metrics.json")))
first = grids[0]
rows0 = list(csv.DictReader(open(os.path.join(runs, first[0], "sweep.csv"))))
# The tree the cells ran in (metrics.json `source_commit`), not the tree this file is written in.
commit = cell_metrics(first[0], rows0[0]).get("source_commit") or commit
w(f"Made by `tools/tune.sh` ({start} – {end} UTC), cells run in the tree at `{commit}`, defaults fingerprint "
  f"`{fp}` (`results/defaults.fingerprint`), episodes `{episodes}` (FNV-1a `{ep_hash}`), sensed map, "
  "each method on its own default pose source, run seed 0, 2 threads.\n")
w("**Protocol.** Every method gets the same budget: a 3 × 3 grid (9 configurations, the default at "
  "the centre) of its text-match threshold (similarity units) and of the radius at which it counts a "
  "target as reached (m), each configuration on all val_unseen episodes with one run seed. One "
  "selection rule for all: the highest SR, ties broken by SPL, a remaining tie keeps the default. "
  "Nothing here reads `test`. The intervals are per-episode 95 % bootstrap intervals "
  "(`nlslam sweep`), then the world-cluster interval of SR (worlds resampled, then episodes; "
  "`metrics.json` `ci95_world`); on 300 episodes adjacent cells are often not separated, so the selection "
  "is the rule's, not a claim that the selected cell is best. The selected configuration of each "
  "method becomes its default, and the test split is then run with those frozen defaults.\n")
for method, tkey, rkey, rvals, dflt_t, dflt_r in grids:
    path = os.path.join(runs, method, "sweep.csv")
    rows = list(csv.DictReader(open(path)))
    def key(r):
        return (float(r["SR"]), float(r["SPL"]), (r[tkey] == dflt_t and r[rkey] == dflt_r))
    best = max(rows, key=key)
    w(f"## {method}\n")
    w(f"| `{tkey}` | `{rkey}` | episodes | SR | SR world-cluster | SPL | OSR | nDTW |")
    w("|---:|---:|---:|---|---|---|---|---|")
    for r in rows:
        mark = " **(selected)**" if r is best else ""
        d = " (paper-era default)" if (r[tkey] == dflt_t and r[rkey] == dflt_r) else ""
        f = lambda m: f"{float(r[m]):.3f} [{float(r[m+'_lo']):.3f}, {float(r[m+'_hi']):.3f}]"
        lo, hi = cell_metrics(method, r)["ci95_world"]["SR"]
        w(f"| {r[tkey]} | {r[rkey]}{d} | {r['episodes']} | {f('SR')}{mark} | [{lo:.3f}, {hi:.3f}] | {f('SPL')} | {f('OSR')} | {f('nDTW')} |")
    w("")
    w(f"Selected: `{tkey}={best[tkey]}`, `{rkey}={best[rkey]}`.\n")
open(out, "w").write("\n".join(lines) + "\n")
print(out)
PY
