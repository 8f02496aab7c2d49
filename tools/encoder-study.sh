#!/usr/bin/env bash
# The encoder study of results/language.md ("## Encoder"): SR on a split (default val_unseen)
# for nlslam and the baselines, detector label set (closed `world` vs the HM3D detector's
# `hm3d`) x phrase vectors (compiled-in `table` vs the real encoder `model`), every other key at
# its default. Needs the model (tools/fetch-model.sh) and a built binary:
#   NLSLAM=target/release/nlslam SPLIT=val-unseen tools/encoder-study.sh
# Run directories in target/encoder-study/<labels>-<encoder>, reports beside them.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN="${NLSLAM:-target/release/nlslam}"
SPLIT="${SPLIT:-val-unseen}"
LIMIT="${LIMIT:-0}"
OUT="${OUT:-target/encoder-study}"
mkdir -p "$OUT"
for labels in world hm3d; do
    for encoder in table model; do
        cell="$labels-$encoder"
        "$BIN" benchmark --split "$SPLIT" --methods nlslam,objectnav,planner --limit "$LIMIT" \
            --threads "${THREADS:-2}" --runs "$OUT/$cell" --report "$OUT/report-$cell" \
            --set "sim.detector.labels=$labels" --set "text.encoder=$encoder" \
            > "$OUT/$cell.txt" 2> "$OUT/$cell.log" || { cat "$OUT/$cell.log"; exit 1; }
        echo "== $cell"; grep -E "^\| (nlslam|objectnav|planner) " "$OUT/$cell.txt" || cat "$OUT/$cell.txt"
        grep "text encoder" "$OUT/$cell.log" || true
    done
done
