#!/usr/bin/env bash
# The figures of results/language.md ("## After"): nlslam on the paraphrase set's held-out half
# (templated vs paraphrased instructions of the same 98 train episodes), and the parser's
# recovery of landmarks and actions on both. Needs a built binary; the text encoder is whatever
# the config says (default text.encoder = auto: the model when tools/fetch-model.sh fetched it).
#   NLSLAM=target/release/nlslam tools/language-study.sh
# Pass extra config with SET="--set text.encoder=table" (every eval gets it).
set -euo pipefail
cd "$(dirname "$0")/.."
BIN="${NLSLAM:-target/release/nlslam}"
OUT="${OUT:-target/language-study}"
THREADS="${THREADS:-2}"
read -r -a EXTRA <<< "${SET:-}"
mkdir -p "$OUT"
sha256sum instructions/paraphrase/heldout.jsonl
python3 tools/paraphrase_episodes.py --half heldout --out "$OUT/para"
for kind in templated paraphrased; do
    "$BIN" eval --episodes "$OUT/para/heldout_$kind.jsonl" --worlds worlds --method nlslam \
        --seed 0 --threads "$THREADS" --out "$OUT/ho_$kind" "${EXTRA[@]}" \
        > "$OUT/ho_$kind.txt" 2> "$OUT/ho_$kind.log" || { cat "$OUT/ho_$kind.log"; exit 1; }
    grep "text encoder" "$OUT/ho_$kind.log" || true
done
"$BIN" report "$OUT/ho_templated" "$OUT/ho_paraphrased" --out "$OUT/report" \
    --episodes "$OUT/para/heldout_templated.jsonl"
cat "$OUT/report/README.md"
