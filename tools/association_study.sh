#!/usr/bin/env bash
# The association study of issue 15: nlslam's association rules (`pairwise`, the paper's;
# `joint`; `instances`, instance level with the instruction's order), with and without the
# policy changes that let a rule's restraint pay (search before stopping, stale-target redraw,
# ordered selection), each in two settings: the oracle detector with
# the oracle navigator on the true map, and the defaults (noisy detector, SLAM pose, sensed map).
# Slices by the goal's tags, paired differences with world-cluster intervals, stage costs.
#
#   tools/association_study.sh            # val_unseen, seeds 0 1 2 -> results/association.md
#   SPLIT=test tools/association_study.sh # test (frozen defaults) -> results/test/association.md
#
# Environment (defaults in brackets): NLSLAM [<repo>/target/release/nlslam], SPLIT [val_unseen],
# SEEDS [3] (run seeds 0..SEEDS-1), THREADS [2], RUNS [<repo>/target/association-<split>],
# OUT [results/association.md, or results/test/association.md for test], BIN_COMMIT [git HEAD].
# Needs bash, jq and python3 (standard library only). Runs are resumable.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
NLSLAM=${NLSLAM:-$ROOT/target/release/nlslam}
SPLIT=${SPLIT:-val_unseen}
SEEDS=${SEEDS:-3}
THREADS=${THREADS:-2}
RUNS=${RUNS:-$ROOT/target/association-$SPLIT}
BIN_COMMIT=${BIN_COMMIT:-$(git -C "$ROOT" rev-parse HEAD)}
case $SPLIT in
val_unseen) EPISODES=$ROOT/instructions/val_unseen.jsonl OUT=${OUT:-$ROOT/results/association.md}
    NOTE="**val_unseen** (12 unseen worlds, 4 of them real floor plans; used to choose defaults, never for final figures)" ;;
test) EPISODES=$ROOT/instructions/test.jsonl OUT=${OUT:-$ROOT/results/test/association.md}
    NOTE="**test** (22 unseen worlds, real floor plans among them; run with the frozen defaults, never used to choose one)" ;;
*) echo "association_study.sh: SPLIT must be val_unseen or test, got '$SPLIT'" >&2; exit 2 ;;
esac
[ -x "$NLSLAM" ] || { echo "association_study.sh: no nlslam binary at $NLSLAM (cargo build --release --bin nlslam)" >&2; exit 2; }
mkdir -p "$RUNS"
T0=$(date +%s)
say() { echo "[association $(date -u +%H:%M:%S)] $*" >&2; }
# The configurations, declared before the runs (name, then --set pairs; every key the study
# varies is set explicitly, so the cells mean the same whatever the defaults are):
P0="agent.search.rounds=0 agent.target.redraw_after_steps=0"
P1="agent.search.rounds=4 agent.target.redraw_after_steps=50"
CONFIGS=(
    "pairwise|association=pairwise $P0"
    "pairwise+policy|association=pairwise $P1"
    "joint|association=joint $P0"
    "instances|association=instances $P0"
    "instances+policy|association=instances $P1"
    "instances+policy+ordered|association=instances $P1 agent.skip_matched_waypoints=false"
)
declare -A SETS=([oracle]="detector=oracle navigator=oracle map=known" [default]="")
cell() { echo "$RUNS/$1/$2/seed=$3"; }
for setting in oracle default; do
    for c in "${CONFIGS[@]}"; do
        name=${c%%|*} sets="${SETS[$setting]} ${c#*|}"
        args=()
        for kv in $sets; do args+=(--set "$kv"); done
        for ((s = 0; s < SEEDS; s++)); do
            out=$(cell "$setting" "$name" "$s")
            say "$setting $name seed $s"
            mkdir -p "$(dirname "$out")"
            "$NLSLAM" eval --episodes "$EPISODES" --worlds "$ROOT/worlds" --method nlslam --seed "$s" \
                --threads "$THREADS" --out "$out" "${args[@]}" >"$out.log" 2>&1
        done
    done
done
cells() { # cells SETTING NAME -> DIR,DIR,... over the seeds
    local s out=()
    for ((s = 0; s < SEEDS; s++)); do out+=("$(cell "$1" "$2" "$s")"); done
    (IFS=,; echo "${out[*]}")
}
fp() { jq -r .config_fingerprint "$1/run.json"; }
{
    echo "# Association: \"the door\" when there are five (issue 15)"
    echo
    echo "Made by \`$( [ "$SPLIT" = val_unseen ] || echo "SPLIT=$SPLIT ")tools/association_study.sh\` ($SEEDS run seeds 0..$((SEEDS - 1)), $THREADS threads) with the \`nlslam\` binary built"
    echo "(\`cargo build --release --bin nlslam\`) from commit \`$BIN_COMMIT\`, on $(date -u '+%Y-%m-%d %H:%M UTC'), on the shared"
    echo "2-core machine, in $(($(date +%s) - T0)) s of runs. Episodes: \`${EPISODES#"$ROOT"/}\` ($(wc -l <"$EPISODES") episodes) of that commit."
    echo
    echo "Split: $NOTE."
    echo "Settings: **oracle** = \`detector=oracle navigator=oracle map=known\` (every visible object with its exact"
    echo "label, true pose, true map: association is the only thing left to get wrong); **default** = the defaults"
    echo "(noisy detector with look-alike confusions, SLAM pose estimate, map sensed from the robot's own scans)."
    echo "Configurations (every key not named at the binary's default; \`policy\` = \`agent.search.rounds=4\`"
    echo "\`agent.target.redraw_after_steps=50\`, without it both are 0; \`ordered\` = \`agent.skip_matched_waypoints=false\`;"
    echo "the defaults fingerprint of the binary is \`$(grep -v '^#' "$ROOT/results/defaults.fingerprint" | head -1)\`):"
    echo
    echo "| configuration | \`--set\` | fingerprint, oracle | fingerprint, default |"
    echo "|---|---|---|---|"
    for c in "${CONFIGS[@]}"; do
        name=${c%%|*}
        echo "| $name | \`${c#*|}\` | \`$(fp "$(cell oracle "$name" 0)")\` | \`$(fp "$(cell default "$name" 0)")\` |"
    done
    echo
    echo "Declared before the first run (at \`c2bdc7a\`, when \`pairwise\` without search or redraw was the default):"
    echo "\`instances+policy\` becomes the default only if, in the **default** setting, its paired SR difference"
    echo "against \`pairwise\` has a world-cluster 95 % interval above 0 and no slice's interval lies below 0"
    echo "(issue 15). Every other comparison here is descriptive."
    echo
    echo "Intervals: 95 %, world-cluster bootstrap (worlds resampled, then episodes within them), seeds pooled;"
    echo "differences are paired by (seed, episode). Slices by the goal's tags in the episode file:"
    echo "\`goal_multi_instance\` (other objects of the goal's category exist), \`goal_lookalike\` (objects the noisy"
    echo "detector can confuse with it exist), \`ambiguous_door\` (a door named by a phrase that fits several)."
    for setting in oracle default; do
        echo
        echo "## Setting: $setting"
        echo
        args=()
        for c in "${CONFIGS[@]}"; do name=${c%%|*}; args+=("$name=$(cells "$setting" "$name")"); done
        python3 "$ROOT/tools/association_slices.py" "$EPISODES" "${args[@]}" \
            --base pairwise --base pairwise+policy
    done
    # A hand-written reading in the previous file is kept (everything from its heading on).
    if [ -f "$OUT" ] && grep -q '^## Reading (hand-written)' "$OUT"; then
        echo
        sed -n '/^## Reading (hand-written)/,$p' "$OUT"
    fi
} >"$OUT.tmp"
mv "$OUT.tmp" "$OUT"
say "wrote $OUT"
