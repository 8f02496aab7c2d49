#!/usr/bin/env bash
# The studies of issue 7: every figure committed in results/ (except solver.md and dataset.md) is
# written by one function of this script, from `nlslam eval` / `nlslam sweep` runs.
#
# Usage (from anywhere):
#   tools/studies.sh [table2|table3|alpha|noise|failure_modes|index|all]...
# Environment (defaults in brackets):
#   NLSLAM     the nlslam binary                        [<repo>/target/release/nlslam]
#   DATA_ROOT  where instructions/ and worlds/ are read [<repo>]
#   RESULTS    where the markdown and plots go          [<repo>/results]
#   RUNS       run directories (not committed)          [<repo>/target/studies]
#   SEED [0], THREADS [2]
#   SPLIT [train]: train (instructions/oc2d.jsonl), val_unseen or test (instructions/<split>.jsonl);
#              with a split other than train, RESULTS defaults to <repo>/results/<split> and RUNS
#              to <repo>/target/studies-<split>. Test is for final tables with frozen defaults only.
#   N_TABLE2 [1400], N_TABLE3 [1400], N_ALPHA [250], N_NOISE [200], N_FAIL [150]
#              episodes per run (first N of oc2d.jsonl, or of each failure-mode slice)
#   BIN_COMMIT the commit the binary was built from     [git HEAD of DATA_ROOT]
#   SEEDS2 [0]: 1 makes table3 and alpha also run seed SEED+1 and report it and the pooled differences
#   ALPHA_EXT ["8 16 32 64"]: the extra α of the alpha study's covariance-only extension sweep
#   SCREEN [1]: 0 skips the step-0 screen (see screen(); the panic it works around was fixed in
#              82182da, so with a binary from that commit or later the screen excludes nothing)
# Needs bash, jq and python3 (standard library only).
#
# Runs are resumable (`nlslam eval` skips finished episodes of an existing --out with the same
# config); remove $RUNS to start afresh.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
NLSLAM=${NLSLAM:-$ROOT/target/release/nlslam}
DATA_ROOT=${DATA_ROOT:-$ROOT}
SPLIT=${SPLIT:-train}
case $SPLIT in
train) EPISODES_NAME=oc2d.jsonl SPLIT_NOTE="**train** (\`oc2d\`, the 14 worlds on which every default was chosen: not an unseen-world result)" ;;
val_unseen) EPISODES_NAME=val_unseen.jsonl SPLIT_NOTE="**val_unseen** (12 unseen worlds, 4 of them real floor plans; used to choose defaults, never for final figures)" ;;
test) EPISODES_NAME=test.jsonl SPLIT_NOTE="**test** (unseen worlds, real floor plans among them; run with the frozen defaults, never used to choose one)" ;;
*) echo "SPLIT=$SPLIT: expected train, val_unseen or test" >&2; exit 2 ;;
esac
if [ "$SPLIT" = train ]; then
    RESULTS=${RESULTS:-$ROOT/results}
    RUNS=${RUNS:-$ROOT/target/studies}
else
    RESULTS=${RESULTS:-$ROOT/results/$SPLIT}
    RUNS=${RUNS:-$ROOT/target/studies-$SPLIT}
fi
SEED=${SEED:-0}
THREADS=${THREADS:-2}
N_TABLE2=${N_TABLE2:-1400}
N_TABLE3=${N_TABLE3:-1400}
N_ALPHA=${N_ALPHA:-250}
N_NOISE=${N_NOISE:-200}
N_FAIL=${N_FAIL:-150}
SCREEN=${SCREEN:-1}
SEEDS2=${SEEDS2:-0}
ALPHA_EXT=${ALPHA_EXT:-8 16 32 64}
BIN_COMMIT=${BIN_COMMIT:-$(git -C "$DATA_ROOT" rev-parse HEAD 2>/dev/null || echo unknown)}
EPISODES=$DATA_ROOT/instructions/$EPISODES_NAME
WORLDS=$DATA_ROOT/worlds
LOG=$RUNS/log
mkdir -p "$RUNS" "$LOG" "$RESULTS"

say() { echo "[studies $(date -u +%H:%M:%S)] $*" >&2; }

# The provenance block every results file starts with: $1 = the study name, $2 = its sizes,
# $3... = run directories whose config fingerprints (run.json) are listed.
provenance() {
    local study=$1 sizes=$2
    shift 2
    cat <<EOF
Made by \`$sizes$([ "$SCREEN" = 1 ] || echo " SCREEN=$SCREEN")$([ "$SEEDS2" = 1 ] && echo " SEEDS2=1") tools/studies.sh $study\` (seed $SEED, $THREADS threads) with the \`nlslam\` binary built
(\`cargo build --release --bin nlslam\`) from commit \`$BIN_COMMIT\`, on $(date -u '+%Y-%m-%d %H:%M UTC'),
on the shared 2-core machine, in $(($(date +%s) - STUDY_T0)) s of runs. Episodes: \`instructions/$EPISODES_NAME\` of that commit.

Split: $SPLIT_NOTE.
Map: **sensed** (\`navigation.map=sensed\`, the default: each method plans on the map it builds from its
own range scans) unless a row says otherwise; the \`oracle\` method and the true-pose navigator with
\`map=known\` use the true map. Localisation: nlslam on its SLAM estimate, \`objectnav\` and \`planner\` on
dead reckoning (their default), unless a row says otherwise.
EOF
    if [ $# -gt 0 ]; then
        printf 'Config fingerprints (`run.json`):'
        local d
        for d in "$@"; do
            printf ' %s `%s`' "$(basename "$d")" "$(jq -r .config_fingerprint "$d/run.json")"
        done
        echo
    fi
}

# eval METHOD FILE OUT [--set k=v ...]: one `nlslam eval` run (resumable), progress to the log.
run_eval() {
    local method=$1 file=$2 out=$3
    shift 3
    say "eval $method $(wc -l <"$file") episodes -> $out $*"
    "$NLSLAM" eval --episodes "$file" --worlds "$WORLDS" --method "$method" --seed "$SEED" \
        --threads "$THREADS" --out "$out" "$@" >"$LOG/$(basename "$out").out" 2>"$LOG/$(basename "$out").err"
}

# screen METHOD IN OUT_FILE [--set ...]: copy IN to OUT_FILE without the episodes in which METHOD
# calls `stop` before its first move. Such a one-point path makes `nlslam eval` panic at
# crates/eval/src/metrics.rs (`path[1..len-1]` with len 1) at bf55bc0; a one-step run
# (`max_steps=1`) finds them cheaply. Writes the excluded ids to OUT_FILE.excluded (one a line).
screen() {
    local method=$1 in=$2 outf=$3
    shift 3
    local work=$RUNS/screen/$(basename "$outf" .jsonl)
    cp "$in" "$outf"
    : >"$outf.excluded"
    [ "$SCREEN" = 1 ] || return 0
    rm -rf "$work" && mkdir -p "$work"
    local round=0
    while ! "$NLSLAM" eval --episodes "$outf" --worlds "$WORLDS" --method "$method" --seed "$SEED" \
        --threads "$THREADS" --out "$work/r$round" --set max_steps=1 "$@" >/dev/null 2>"$work/r$round.err"; do
        grep -q "panicked" "$work/r$round.err" || { cat "$work/r$round.err" >&2; return 1; }
        # The episodes not finished when the run died: test each alone.
        local missing
        missing=$(python3 - "$outf" "$work/r$round/episodes.jsonl" <<'EOF'
import json, sys
done = set()
try:
    for line in open(sys.argv[2]):
        try:
            done.add(json.loads(line)["id"])
        except Exception:
            pass
except FileNotFoundError:
    pass
for line in open(sys.argv[1]):
    e = json.loads(line)
    if e["id"] not in done:
        print(e["id"])
EOF
        )
        local found=0 id
        for id in $missing; do
            jq -c --arg id "$id" 'select(.id == $id)' "$outf" >"$work/one.jsonl"
            rm -rf "$work/one"
            if ! "$NLSLAM" eval --episodes "$work/one.jsonl" --worlds "$WORLDS" --method "$method" \
                --seed "$SEED" --threads 1 --out "$work/one" --set max_steps=1 "$@" >/dev/null 2>&1; then
                echo "$id" >>"$outf.excluded"
                found=1
            fi
        done
        [ "$found" = 1 ] || { say "screen: a crash with no culprit"; return 1; }
        jq -c --rawfile ex "$outf.excluded" 'select(.id as $i | ($ex | split("\n") | index($i)) | not)' \
            "$in" >"$outf.tmp" && mv "$outf.tmp" "$outf"
        round=$((round + 1))
    done
    say "screen $method: $(wc -l <"$outf.excluded") excluded of $(wc -l <"$in")"
}

# table LABEL::DIR ...: a markdown table of SR/SPL/OSR/nDTW (the runner's 95 % bootstrap
# intervals: per episode, then world-cluster) and the OSR−SR gap (paired percentile bootstrap over episodes, 1000 replicates,
# Python random seeded 0), one row per run.
table() {
    python3 - "$@" <<'EOF'
import json, random, sys
rows = [a.split("::", 1) for a in sys.argv[1:]]
print("| run | episodes | worlds | SR | SPL | OSR | nDTW | OSR − SR gap |")
print("|---|---:|---:|---|---|---|---|---|")
for label, d in rows:
    m = json.load(open(f"{d}/metrics.json"))
    eps = [json.loads(l) for l in open(f"{d}/episodes.jsonl")]
    gaps = [float(e["oracle_success"]) - float(e["success"]) for e in eps]
    rng = random.Random(0)
    n = len(gaps)
    reps = sorted(sum(rng.choice(gaps) for _ in range(n)) / n for _ in range(1000))
    gap = sum(gaps) / n
    def f(k):
        lo, hi = m["ci95"][k]
        wlo, whi = m["ci95_world"][k]
        return f"{m[k]:.3f} [{lo:.3f}, {hi:.3f}] [{wlo:.3f}, {whi:.3f}]"
    print(f"| {label} | {m['episodes']} | {m['worlds']} | {f('SR')} | {f('SPL')} | {f('OSR')} | {f('nDTW')} "
          f"| {gap:.3f} [{reps[24]:.3f}, {reps[974]:.3f}] |")
EOF
}

# paired A_DIR B_DIR: SR, SPL and nDTW differences A − B on the episodes both ran (paired bootstrap
# over episodes). A_DIR and B_DIR may be comma-separated lists (one run per seed, same order): the
# pairs are then (seed, episode) and the count is of episode-runs.
# paired A B: mean paired difference A − B with a per-episode bootstrap interval and, when
# $PAIRED_EPISODES names the episode file (id → world), a world-cluster one (worlds resampled,
# then episodes within each; the runner's rule, crates/eval/src/summary.rs).
paired() {
    python3 - "$1" "$2" "${PAIRED_EPISODES:-}" <<'EOF'
import json, random, sys
def load(ds):
    # DIR[,DIR...]: runs of the same episodes at different seeds, paired by (position, id).
    return {(k, e["id"]): e for k, d in enumerate(ds.split(","))
            for e in map(json.loads, open(f"{d}/episodes.jsonl"))}
a, b = load(sys.argv[1]), load(sys.argv[2])
world = {}
if sys.argv[3]:
    world = {e["id"]: e["world"] for e in map(json.loads, open(sys.argv[3]))}
ids = sorted(set(a) & set(b))
out = []
for key in ("success", "spl", "ndtw"):
    diff = [float(a[i][key]) - float(b[i][key]) for i in ids]
    rng = random.Random(0)
    n = len(diff)
    reps = sorted(sum(rng.choice(diff) for _ in range(n)) / n for _ in range(1000))
    name = {"success": "SR", "spl": "SPL", "ndtw": "nDTW"}[key]
    cell = f"{name} {sum(diff)/n:+.3f} [{reps[24]:+.3f}, {reps[974]:+.3f}]"
    if world and all(i[1] in world for i in ids):
        groups = {}
        for i, d in zip(ids, diff):
            groups.setdefault(world[i[1]], []).append(d)
        gs = [groups[w] for w in sorted(groups)]
        rng = random.Random(1)
        wreps = []
        for _ in range(1000):
            s = c = 0
            for g in [rng.choice(gs) for _ in gs]:
                for _ in g:
                    s += rng.choice(g)
                    c += 1
            wreps.append(s / c)
        wreps.sort()
        cell += f" world-cluster [{wreps[24]:+.3f}, {wreps[974]:+.3f}]"
    out.append(cell)
print(f"{len(ids)} {'episode-runs' if ',' in sys.argv[1] else 'episodes'}: " + ", ".join(out))
EOF
}

# write FILE: stdin to FILE through a temp file in the same folder (never half-written).
write() {
    local tmp
    tmp=$(mktemp "$1.XXXXXX")
    cat >"$tmp"
    chmod 644 "$tmp"
    mv "$tmp" "$1"
    say "wrote $1"
}

# reading FILE: the hand-written "## Reading" section of an existing FILE (kept across reruns:
# the numbers above it are regenerated, the interpretation is the author's), or a stub.
reading() {
    echo
    if [ -f "$1" ] && grep -q '^## Reading' "$1"; then
        sed -n '/^## Reading/,$p' "$1"
    else
        printf '## Reading\n\n(to be written from the numbers above)\n'
    fi
}

first() { head -n "$1" "$EPISODES" >"$2"; }

# ---------------------------------------------------------------------------------------------
study_table2() {
    local d=$RUNS/table2
    mkdir -p "$d"
    first "$N_TABLE2" "$d/all.jsonl"
    screen objectnav "$d/all.jsonl" "$d/episodes.jsonl"
    local m
    for m in nlslam objectnav planner oracle; do
        run_eval "$m" "$d/episodes.jsonl" "$d/$m"
    done
    mkdir -p "$RESULTS/table2"
    "$NLSLAM" report "$d/nlslam" "$d/objectnav" "$d/planner" "$d/oracle" --out "$RESULTS/table2" \
        >"$LOG/table2_report.out" 2>&1
    local k
    k=$(wc -l <"$d/episodes.jsonl.excluded")
    {
        echo "# Table II analog: methods on $SPLIT"
        echo
        provenance table2 "N_TABLE2=$N_TABLE2" "$d/nlslam" "$d/objectnav" "$d/planner" "$d/oracle"
        echo
        if [ "$k" -gt 0 ]; then
            echo "First $N_TABLE2 episodes of \`$EPISODES_NAME\` (the file interleaves its worlds), minus $k in"
            echo "which \`objectnav\` calls \`stop\` before moving (listed below): \`nlslam eval\` at this commit"
            echo "panics on a one-point path (\`crates/eval/src/metrics.rs\`, \`path[1..len-1]\`), so every"
            echo "method runs on the same $(wc -l <"$d/episodes.jsonl") episodes. Default config of each method; 95 % intervals."
        else
            echo "First $N_TABLE2 episodes of \`$EPISODES_NAME\` (the file interleaves its worlds; none dropped)."
            echo "Default config of each method; 95 % intervals."
        fi
        echo
        echo "## Ours"
        echo
        table nlslam::"$d/nlslam" objectnav::"$d/objectnav" planner::"$d/planner" oracle::"$d/oracle"
        echo
        echo "Paired differences on the same episodes (bootstrap over episodes, 95 %):"
        echo
        local b
        for b in objectnav planner; do
            echo "- nlslam − $b: $(paired "$d/nlslam" "$d/$b")"
        done
        echo "- planner − objectnav: $(paired "$d/planner" "$d/objectnav")"
        echo
        echo "## The paper (Table II: Habitat, HM3DSem scenes, GPT-4 instructions; no intervals given)"
        echo
        echo "| method | SR | SPL | OSR | nDTW | OSR − SR gap |"
        echo "|---|---|---|---|---|---|"
        echo "| VLFM (→ objectnav) | 0.33 | 0.24 | 0.75 | 0.33 | 0.42 |"
        echo "| InstructNav (→ planner) | 0.24 | 0.07 | 0.67 | 0.33 | 0.43 |"
        echo "| NL-SLAM | 0.58 | 0.40 | 0.78 | 0.48 | 0.20 |"
        echo
        echo "Failure reasons (\`failure\` field of episodes.jsonl):"
        echo
        echo "| method | success | step_limit | stopped_far | passed_goal | other |"
        echo "|---|---:|---:|---:|---:|---:|"
        for m in nlslam objectnav planner oracle; do
            jq -r '.failure // "success"' "$d/$m/episodes.jsonl" | sort | uniq -c |
                awk -v m="$m" '{c[$2]=$1} END {o=0; for (k in c) if (k!="success"&&k!="step_limit"&&k!="stopped_far"&&k!="passed_goal") o+=c[k];
                printf "| %s | %d | %d | %d | %d | %d |\n", m, c["success"], c["step_limit"], c["stopped_far"], c["passed_goal"], o}'
        done
        echo
        echo "Of the \`step_limit\` failures, those whose true position stayed within a 0.3 m box over the last"
        echo "200 steps (stuck: turning in place or pressing on an obstacle, rather than still searching):"
        echo
        python3 - "$d" <<'PY'
import json, sys
for m in ("nlslam", "objectnav", "planner"):
    lim = stuck = 0
    for line in open(f"{sys.argv[1]}/{m}/episodes.jsonl"):
        e = json.loads(line)
        if e["failure"] != "step_limit":
            continue
        lim += 1
        p = e["path"][-200:]
        xs, ys = [q[0] for q in p], [q[1] for q in p]
        stuck += max(xs) - min(xs) < 0.3 and max(ys) - min(ys) < 0.3
    print(f"- {m}: {stuck} of {lim}")
PY
        echo
        if [ "$k" -gt 0 ]; then
            echo "Excluded (objectnav stops at step 0): $(tr '\n' ' ' <"$d/episodes.jsonl.excluded")."
            echo "Counting them as objectnav failures would scale its SR and SPL by"
            echo "$(wc -l <"$d/episodes.jsonl")/$N_TABLE2."
            echo
        fi
        echo "Plot: [table2/metrics.svg](table2/metrics.svg); the runner's own table: [table2/README.md](table2/README.md)."
        reading "$RESULTS/table2.md"
    } | write "$RESULTS/table2.md"
}

study_table3() {
    local d=$RUNS/table3
    mkdir -p "$d"
    first "$N_TABLE3" "$d/all.jsonl"
    screen nlslam "$d/all.jsonl" "$d/episodes.jsonl"
    local grid=(--grid detector=oracle,noisy --grid navigator=oracle,planner --grid map=known,sensed)
    say "sweep table3"
    "$NLSLAM" sweep --episodes "$d/episodes.jsonl" --worlds "$WORLDS" --method nlslam \
        "${grid[@]}" --seeds 1 --seed "$SEED" \
        --threads "$THREADS" --out "$d/sweep" >"$LOG/table3.out" 2>"$LOG/table3.err"
    local s2=$((SEED + 1))
    if [ "$SEEDS2" = 1 ]; then
        say "sweep table3, seed $s2"
        "$NLSLAM" sweep --episodes "$d/episodes.jsonl" --worlds "$WORLDS" --method nlslam \
            "${grid[@]}" --seeds 1 --seed "$s2" \
            --threads "$THREADS" --out "$d/sweep_s2" >"$LOG/table3_s2.out" 2>"$LOG/table3_s2.err"
    fi
    mkdir -p "$RESULTS/table3"
    rm -f "$RESULTS/table3/"*.svg "$RESULTS/table3/"*.csv
    cp "$d/sweep/"*.svg "$d/sweep/"*.csv "$RESULTS/table3/"
    local c="$d/sweep/cells"
    # cell DETECTOR NAVIGATOR MAP [SEED]: a cell's run directory.
    cell() { echo "$c/detector=$1__navigator=$2__map=$3__seed=${4:-$SEED}"; }
    {
        echo "# Table III analog: detector × navigator × map ablation of nlslam"
        echo
        provenance table3 "N_TABLE3=$N_TABLE3" "$(cell noisy planner sensed)" "$(cell noisy planner known)" \
            "$(cell noisy oracle sensed)" "$(cell noisy oracle known)"
        echo
        echo "First $N_TABLE3 episodes of \`$EPISODES_NAME\` ($(wc -l <"$d/episodes.jsonl.excluded") excluded: nlslam stops at step 0)."
        echo "\`detector\`: \`noisy\` (the default sensor model) or \`oracle\` (every visible object, exact range,"
        echo "bearing and label). Pose: *estimated* (\`navigator=planner\`, the default: the planner drives from the"
        echo "SLAM estimate) or *true* (\`navigator=oracle\`: true pose, keyframes anchored at the true pose). Map:"
        echo "*sensed* (\`map=sensed\`, the default: built from the range scans at the pose the navigator uses) or"
        echo "*true* (\`map=known\`: the world's grid; with the true pose this is Habitat's shortest-path follower,"
        echo "the paper's oracle navigator). Other keys default. Intervals: 95 %, per episode then world-cluster."
        echo
        echo "## Ours"
        echo
        table "oracle detector, true pose + true map::$(cell oracle oracle known)" \
            "noisy detector, true pose + true map::$(cell noisy oracle known)" \
            "oracle detector, true pose + sensed map::$(cell oracle oracle sensed)" \
            "noisy detector, true pose + sensed map::$(cell noisy oracle sensed)" \
            "oracle detector, estimated pose + sensed map::$(cell oracle planner sensed)" \
            "noisy detector, estimated pose + sensed map (default)::$(cell noisy planner sensed)" \
            "oracle detector, estimated pose + true map::$(cell oracle planner known)" \
            "noisy detector, estimated pose + true map (the former default)::$(cell noisy planner known)"
        echo
        echo "Paired differences (same episodes; 95 % bootstrap over episodes, then world-cluster over the $(jq -r .world "$d/episodes.jsonl" | sort -u | wc -l) worlds):"
        echo
        export PAIRED_EPISODES="$d/episodes.jsonl"
        echo "- map, true − sensed (noisy detector, estimated pose): $(paired "$(cell noisy planner known)" "$(cell noisy planner sensed)")"
        echo "- map, true − sensed (noisy detector, true pose): $(paired "$(cell noisy oracle known)" "$(cell noisy oracle sensed)")"
        echo "- pose, true − estimated (noisy detector, sensed map): $(paired "$(cell noisy oracle sensed)" "$(cell noisy planner sensed)")"
        echo "- pose, true − estimated (noisy detector, true map): $(paired "$(cell noisy oracle known)" "$(cell noisy planner known)")"
        echo "- oracle navigator (true pose + true map) − default: $(paired "$(cell noisy oracle known)" "$(cell noisy planner sensed)")"
        echo "- oracle detector − noisy (default navigator and map): $(paired "$(cell oracle planner sensed)" "$(cell noisy planner sensed)")"
        echo "- oracle detector − noisy (oracle navigator): $(paired "$(cell oracle oracle known)" "$(cell noisy oracle known)")"
        echo "- both oracles − default: $(paired "$(cell oracle oracle known)" "$(cell noisy planner sensed)")"
        echo
        if [ "$SEEDS2" = 1 ]; then
            echo "## Second seed ($s2)"
            echo
            c="$d/sweep_s2/cells"
            table "noisy detector, true pose + true map::$(cell noisy oracle known "$s2")" \
                "noisy detector, estimated pose + sensed map (default)::$(cell noisy planner sensed "$s2")" \
                "noisy detector, estimated pose + true map::$(cell noisy planner known "$s2")"
            echo
            c="$d/sweep/cells"
        fi
        echo "## The paper (Table III)"
        echo
        echo "| detector | navigator | SR | SPL | OSR | nDTW |"
        echo "|---|---|---|---|---|---|"
        echo "| Oracle | Oracle | 0.70 | 0.53 | 0.80 | 0.58 |"
        echo "| RAM+GDino+SAM | Oracle | 0.67 | 0.48 | 0.80 | 0.53 |"
        echo "| RAM+GDino+SAM | PointNav | 0.58 | 0.40 | 0.78 | 0.48 |"
        echo
        echo "The paper's PointNav navigator sees only depth images, so its row is our *estimated pose + sensed map*;"
        echo "its oracle navigator is our *true pose + true map*."
        echo
        echo "Plots: [detector](table3/sweep_detector.svg), [navigator](table3/sweep_navigator.svg), [map](table3/sweep_map.svg); CSVs in [table3/](table3/)."
        reading "$RESULTS/table3.md"
    } | write "$RESULTS/table3.md"
}

study_alpha() {
    local d=$RUNS/alpha
    mkdir -p "$d"
    first "$N_ALPHA" "$d/all.jsonl"
    screen nlslam "$d/all.jsonl" "$d/episodes.jsonl"
    say "sweep alpha"
    "$NLSLAM" sweep --episodes "$d/episodes.jsonl" --worlds "$WORLDS" --method nlslam \
        --grid alpha=0,0.25,0.5,1,2,4 --grid uncertainty=information,covariance --seeds 1 --seed "$SEED" \
        --threads "$THREADS" --out "$d/sweep" >"$LOG/alpha.out" 2>"$LOG/alpha.err"
    local s2=$((SEED + 1))
    if [ "$SEEDS2" = 1 ]; then
        say "sweep alpha, seed $s2"
        "$NLSLAM" sweep --episodes "$d/episodes.jsonl" --worlds "$WORLDS" --method nlslam \
            --grid alpha=0,0.25,0.5,1,2,4 --grid uncertainty=information,covariance --seeds 1 --seed "$s2" \
            --threads "$THREADS" --out "$d/sweep_s2" >"$LOG/alpha_s2.out" 2>"$LOG/alpha_s2.err"
    fi
    # Larger α for the covariance form only (its response had not levelled off at α = 4).
    say "sweep alpha, covariance, α ∈ {$ALPHA_EXT}"
    "$NLSLAM" sweep --episodes "$d/episodes.jsonl" --worlds "$WORLDS" --method nlslam \
        --grid "alpha=${ALPHA_EXT// /,}" --grid uncertainty=covariance --seeds $((1 + SEEDS2)) --seed "$SEED" \
        --threads "$THREADS" --out "$d/sweep_ext" >"$LOG/alpha_ext.out" 2>"$LOG/alpha_ext.err"
    mkdir -p "$RESULTS/alpha"
    cp "$d/sweep/"*.svg "$d/sweep/"*.csv "$RESULTS/alpha/"
    local c="$d/sweep/cells" args=() a u
    for u in information covariance; do
        for a in 0 0.25 0.5 1 2 4; do
            args+=("α = $a, u = $u::$c/alpha=${a}__uncertainty=${u}__seed=$SEED")
        done
    done
    {
        echo "# α and the uncertainty term u of the waypoint selection"
        echo
        provenance alpha "N_ALPHA=$N_ALPHA"
        echo
        echo "\`w* = argmin_j ‖w_j ⊖ x_i‖² + α·u(w_j)\` with u = tr(Σ_xy⁻¹) (\`information\`, the paper's tr Λ as"
        echo "written) or tr(Σ_xy) (\`covariance\`), on the 2×2 position block of the waypoint marginal; α in m²"
        echo "per unit of u. First $N_ALPHA episodes of \`oc2d.jsonl\` ($(wc -l <"$d/episodes.jsonl.excluded") excluded: nlslam"
        echo "stops at step 0), same episodes and seed in every cell (differences are paired). Other keys default."
        echo
        table "${args[@]}"
        echo
        echo "Paired SR/SPL/nDTW differences against α = 0 (the distance-only rule; u does not matter there):"
        echo
        for u in information covariance; do
            for a in 0.5 1 4; do
                echo "- α = $a, $u − α = 0: $(paired "$c/alpha=${a}__uncertainty=${u}__seed=$SEED" "$c/alpha=0__uncertainty=${u}__seed=$SEED")"
            done
        done
        echo "- α = 1: information − covariance: $(paired "$c/alpha=1__uncertainty=information__seed=$SEED" "$c/alpha=1__uncertainty=covariance__seed=$SEED")"
        echo "- α = 4: information − covariance: $(paired "$c/alpha=4__uncertainty=information__seed=$SEED" "$c/alpha=4__uncertainty=covariance__seed=$SEED")"
        echo
        local ce="$d/sweep_ext/cells" sd args3=()
        echo "### Larger α, covariance form (\`alpha=${ALPHA_EXT// /,}\`, \`uncertainty=covariance\`)"
        echo
        for sd in $(seq "$SEED" $((SEED + SEEDS2))); do
            for a in $ALPHA_EXT; do
                args3+=("α = $a, u = covariance, seed $sd::$ce/alpha=${a}__uncertainty=covariance__seed=$sd")
            done
        done
        table "${args3[@]}"
        echo
        for a in $ALPHA_EXT; do
            if [ "$SEEDS2" = 1 ]; then
                echo "- α = $a, covariance − α = 0, seeds $SEED and $((SEED + 1)) pooled: $(paired "$ce/alpha=${a}__uncertainty=covariance__seed=$SEED,$ce/alpha=${a}__uncertainty=covariance__seed=$((SEED + 1))" "$c/alpha=0__uncertainty=covariance__seed=$SEED,$d/sweep_s2/cells/alpha=0__uncertainty=covariance__seed=$((SEED + 1))")"
                echo "- α = $a − α = 4, covariance, seeds pooled: $(paired "$ce/alpha=${a}__uncertainty=covariance__seed=$SEED,$ce/alpha=${a}__uncertainty=covariance__seed=$((SEED + 1))" "$c/alpha=4__uncertainty=covariance__seed=$SEED,$d/sweep_s2/cells/alpha=4__uncertainty=covariance__seed=$((SEED + 1))")"
            else
                echo "- α = $a, covariance − α = 0: $(paired "$ce/alpha=${a}__uncertainty=covariance__seed=$SEED" "$c/alpha=0__uncertainty=covariance__seed=$SEED")"
                echo "- α = $a − α = 4, covariance: $(paired "$ce/alpha=${a}__uncertainty=covariance__seed=$SEED" "$c/alpha=4__uncertainty=covariance__seed=$SEED")"
            fi
        done
        echo
        # cov_runs A: the covariance runs at α = A (seed SEED, and SEED+1 with SEEDS2), comma-joined.
        cov_runs() {
            local base=$c base2=$d/sweep_s2/cells
            case " $ALPHA_EXT " in *" $1 "*) base=$ce base2=$ce ;; esac
            local r="$base/alpha=$1__uncertainty=covariance__seed=$SEED"
            [ "$SEEDS2" = 1 ] && r="$r,$base2/alpha=$1__uncertainty=covariance__seed=$((SEED + 1))"
            echo "$r"
        }
        echo "Against the current default (\`agent.alpha\` = 0.5, covariance), seed $SEED$([ "$SEEDS2" = 1 ] && echo " and $((SEED + 1)) pooled"):"
        echo
        for a in 1 2 4 $ALPHA_EXT; do
            echo "- α = $a − α = 0.5, covariance: $(paired "$(cov_runs "$a")" "$(cov_runs 0.5)")"
        done
        echo
        if [ "$SEEDS2" = 1 ]; then
            local c2="$d/sweep_s2/cells" args2=()
            echo "### Second seed ($s2)"
            echo
            for u in information covariance; do
                for a in 0 0.25 0.5 1 2 4; do
                    args2+=("α = $a, u = $u, seed $s2::$c2/alpha=${a}__uncertainty=${u}__seed=$s2")
                done
            done
            table "${args2[@]}"
            echo
            echo "Paired differences pooled over seeds $SEED and $s2 (pairs: episode × seed):"
            echo
            ab() { echo "$c/alpha=$1__uncertainty=$2__seed=$SEED,$c2/alpha=$1__uncertainty=$2__seed=$s2"; }
            for u in information covariance; do
                for a in 0.25 0.5 1 4; do
                    echo "- α = $a, $u − α = 0: $(paired "$(ab "$a" "$u")" "$(ab 0 "$u")")"
                done
            done
            echo "- α = 1: information − covariance: $(paired "$(ab 1 information)" "$(ab 1 covariance)")"
            echo "- α = 4: information − covariance: $(paired "$(ab 4 information)" "$(ab 4 covariance)")"
            echo
        fi
        echo "Plots (pooled over the other key, seed $SEED): [SR/SPL/nDTW against α](alpha/sweep_alpha.svg),"
        echo "[against u](alpha/sweep_uncertainty.svg); per-cell CSV: [alpha/sweep.csv](alpha/sweep.csv)."
        reading "$RESULTS/alpha.md"
    } | write "$RESULTS/alpha.md"
}

# The defaults of the noise keys, read from a one-step run's recorded config.
noise_defaults() {
    local d=$RUNS/noise/defaults
    rm -rf "$d"
    head -n 1 "$EPISODES" >"$RUNS/noise/one.jsonl"
    "$NLSLAM" eval --episodes "$RUNS/noise/one.jsonl" --worlds "$WORLDS" --method planner --seed "$SEED" \
        --threads 1 --out "$d" --set max_steps=1 >/dev/null 2>&1
    jq -c '.config.sim | {a1: .odometry.alpha1, a2: .odometry.alpha2, a3: .odometry.alpha3, a4: .odometry.alpha4,
        r: .detector.range_sigma_m, rp: .detector.range_sigma_per_m, b: .detector.bearing_sigma_deg,
        bp: .detector.bearing_sigma_deg_per_m, pn: .detector.p_near, pf: .detector.p_far,
        fp: .detector.false_positives_per_step, mc: .detector.misclassification_prob}' "$d/run.json"
}

# The noise kinds and the scales s of each (s = 1 is the default run, shared by every kind).
NOISE_KINDS=(odometry detector miss false_positives misclassification)
declare -A NOISE_SCALES=(
    [odometry]="0.5 1 2"
    [detector]="0.5 1 2"
    [miss]="0.5 1 2"
    [false_positives]="0 1 4 10"
    [misclassification]="0 1 3"
)

# noise_sets DEFAULTS_JSON KIND S: the --set overrides of KIND scaled by S (empty for S = 1).
# odometry: α1..α4 are variance coefficients (× s²); detector: the range/bearing σ terms (× s);
# miss: the miss probabilities 1 − p_near and 1 − p_far (× s); false_positives and
# misclassification: the rate / probability (× s). Values rounded to 1e-9.
noise_sets() {
    [ "$3" = 1 ] && return 0
    jq -r --argjson s "$3" --arg k "$2" 'def r: (. * 1e9 | round) / 1e9;
        if $k == "odometry" then "--set odometry_alpha1=\(.a1*$s*$s|r) --set odometry_alpha2=\(.a2*$s*$s|r) --set odometry_alpha3=\(.a3*$s*$s|r) --set odometry_alpha4=\(.a4*$s*$s|r)"
        elif $k == "detector" then "--set sim.detector.range_sigma_m=\(.r*$s|r) --set sim.detector.range_sigma_per_m=\(.rp*$s|r) --set sim.detector.bearing_sigma_deg=\(.b*$s|r) --set sim.detector.bearing_sigma_deg_per_m=\(.bp*$s|r)"
        elif $k == "miss" then "--set sim.detector.p_near=\(1-(1-.pn)*$s|r) --set sim.detector.p_far=\(1-(1-.pf)*$s|r)"
        elif $k == "false_positives" then "--set sim.detector.false_positives_per_step=\(.fp*$s|r)"
        else "--set sim.detector.misclassification_prob=\(.mc*$s|r)" end' <<<"$1"
}

# noise_dir KIND S: the run directory of KIND at scale S.
noise_dir() {
    if [ "$3" = 1 ]; then echo "$RUNS/noise/${1}_default"; else echo "$RUNS/noise/${1}_${2}_x$3"; fi
}

study_noise() {
    local d=$RUNS/noise
    mkdir -p "$d"
    first "$N_NOISE" "$d/all.jsonl"
    local def
    def=$(noise_defaults)
    local m s kind rows=() f sets
    for m in nlslam objectnav planner; do
        for kind in "${NOISE_KINDS[@]}"; do
            for s in ${NOISE_SCALES[$kind]}; do
                [ "$s" = 1 ] && [ "$kind" != odometry ] && continue # the default run, made once
                sets=$(noise_sets "$def" "$kind" "$s")
                f=$d/$(basename "$(noise_dir "$m" "$kind" "$s")").jsonl
                # shellcheck disable=SC2086
                screen "$m" "$d/all.jsonl" "$f" $sets
                # shellcheck disable=SC2086
                run_eval "$m" "$f" "$(noise_dir "$m" "$kind" "$s")" $sets
            done
        done
    done
    {
        echo "# Degradation with odometry and detector noise"
        echo
        provenance noise "N_NOISE=$N_NOISE"
        echo
        echo "First $N_NOISE episodes of \`oc2d.jsonl\`; each method at its default config except one group of"
        echo "the simulator's noise keys, scaled by s (s = 1: the default run, the same in every table):"
        echo "- odometry: \`sim.odometry.alpha1..alpha4\` (Thrun's model; variance coefficients) × s², i.e. σ × s;"
        echo "- detector: \`sim.detector.range_sigma_m\`, \`range_sigma_per_m\`, \`bearing_sigma_deg\`,"
        echo "  \`bearing_sigma_deg_per_m\` (standard deviations) × s;"
        echo "- miss: the miss probabilities \`1 − sim.detector.p_near\` and \`1 − p_far\` × s;"
        echo "- false_positives: \`sim.detector.false_positives_per_step\` (Poisson mean) × s;"
        echo "- misclassification: \`sim.detector.misclassification_prob\` × s."
        echo
        echo "Defaults at this commit: \`$def\`. The agent's *assumed* noise (\`agent.odometry_noise\`,"
        echo "\`agent.landmark_noise\`) is left at its default, as a deployed robot would not know its sensors degraded."
        echo "95 % intervals; paired differences on the same episodes (bootstrap over episodes)."
        echo
        for kind in "${NOISE_KINDS[@]}"; do
            echo "## $kind"
            echo
            local scales=(${NOISE_SCALES[$kind]}) lo hi
            lo=${scales[0]}
            hi=${scales[${#scales[@]} - 1]}
            echo "Overrides: $(for s in "${scales[@]}"; do [ "$s" = 1 ] && continue; printf 's = %s: `%s`; ' "$s" "$(noise_sets "$def" "$kind" "$s" | sed 's/--set //g')"; done)"
            echo
            rows=()
            for m in nlslam objectnav planner; do
                for s in "${scales[@]}"; do
                    rows+=("$m, s = $s::$(noise_dir "$m" "$kind" "$s")")
                done
            done
            table "${rows[@]}"
            echo
            for m in nlslam objectnav planner; do
                echo "- $m, s = $hi − s = $lo: $(paired "$(noise_dir "$m" "$kind" "$hi")" "$(noise_dir "$m" "$kind" "$lo")")"
            done
            echo
        done
        echo "Dropped (stop at step 0) per run: $(for f in "$d"/*.jsonl.excluded; do printf '%s %s; ' "$(basename "$f" .jsonl.excluded)" "$(wc -l <"$f")"; done)"
        reading "$RESULTS/noise.md"
    } | write "$RESULTS/noise.md"
}

study_failure_modes() {
    local d=$RUNS/failure_modes fm=$RESULTS/failure_modes
    mkdir -p "$d" "$fm"
    # Slices by the goal object's tags (the sharper ones: most instructions name several landmarks,
    # so nearly every episode carries multi_instance/lookalike somewhere).
    local -A sel=(
        [goal_multi_instance]='(.tags | index("goal_multi_instance")) and ((.tags | index("goal_lookalike")) | not)'
        [goal_lookalike]='(.tags | index("goal_lookalike")) and ((.tags | index("goal_multi_instance")) | not)'
        [goal_both]='(.tags | index("goal_multi_instance")) and (.tags | index("goal_lookalike"))'
        [goal_neither]='((.tags | index("goal_multi_instance")) | not) and ((.tags | index("goal_lookalike")) | not)'
    )
    local s
    for s in goal_multi_instance goal_lookalike goal_both goal_neither; do
        jq -c -n "[inputs | select(${sel[$s]})] | .[:$N_FAIL][]" "$EPISODES" | write "$fm/$s.jsonl"
        screen nlslam "$fm/$s.jsonl" "$d/$s.jsonl"
        say "sweep failure_modes $s"
        "$NLSLAM" sweep --episodes "$d/$s.jsonl" --worlds "$WORLDS" --method nlslam \
            --grid association=pairwise,joint --seeds 1 --seed "$SEED" --threads "$THREADS" \
            --out "$d/$s" >"$LOG/fm_$s.out" 2>"$LOG/fm_$s.err"
    done
    {
        echo "# Failure modes: several instances of a category, look-alike misclassification"
        echo
        provenance failure_modes "N_FAIL=$N_FAIL"
        echo
        echo "Slices of \`oc2d.jsonl\` by the tags of the *goal* object (the generator's \`goal_multi_instance\`:"
        echo "other objects of the goal's category in the world; \`goal_lookalike\`: objects the noisy detector"
        echo "can confuse with it), first $N_FAIL episodes of each, in [failure_modes/](failure_modes/)"
        echo "(\`jq -c 'select(...)' instructions/oc2d.jsonl | head -n $N_FAIL\`, the selects are in"
        echo "\`tools/studies.sh\`). Nearly every episode is tagged \`multi_instance\`/\`lookalike\` for *some*"
        echo "landmark (1217 and 1214 of 1400), so the goal tags are the sharper slice. nlslam, default"
        echo "config, \`association\` = \`pairwise\` (the paper: best text match above the threshold) or"
        echo "\`joint\` (ours: text + Mahalanobis gate on the spatial prior, one-to-one, Huber). 95 % intervals."
        echo
        local rows=()
        for s in goal_multi_instance goal_lookalike goal_both goal_neither; do
            rows+=("$s, pairwise::$d/$s/cells/association=pairwise__seed=$SEED" "$s, joint::$d/$s/cells/association=joint__seed=$SEED")
        done
        table "${rows[@]}"
        echo
        echo "Paired joint − pairwise on each slice:"
        echo
        for s in goal_multi_instance goal_lookalike goal_both goal_neither; do
            echo "- $s: $(paired "$d/$s/cells/association=joint__seed=$SEED" "$d/$s/cells/association=pairwise__seed=$SEED")"
        done
        echo
        echo "Excluded (nlslam stops at step 0): $(for s in goal_multi_instance goal_lookalike goal_both goal_neither; do printf '%s %s; ' "$s" "$(wc -l <"$d/$s.jsonl.excluded")"; done)"
        reading "$RESULTS/failure_modes.md"
    } | write "$RESULTS/failure_modes.md"
}

main() {
    [ -x "$NLSLAM" ] || { echo "no nlslam binary at $NLSLAM (set NLSLAM=...)" >&2; exit 2; }
    local s
    [ $# -gt 0 ] || set -- all
    for s in "$@"; do
        case $s in
        table2 | table3 | alpha | noise | failure_modes) STUDY_T0=$(date +%s) && "study_$s" ;;
        all) for t in table2 table3 alpha failure_modes noise; do STUDY_T0=$(date +%s) && "study_$t"; done ;;
        *) echo "unknown study $s (table2 table3 alpha noise failure_modes all)" >&2; exit 2 ;;
        esac
    done
}

main "$@"
