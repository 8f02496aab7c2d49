#!/usr/bin/env bash
# Fuzz one target with afl, politely: one fuzzer on one core under `nice -n 19`, in chunks of
# at most 120 s, each chunk waiting first while /tmp/nlslam-timing.lock exists (a timing
# benchmark is running). Resumes the target's previous session in fuzz/out/TARGET.
#
#   fuzz/run.sh TARGET SECONDS [EXECS]   fuzz TARGET for SECONDS of fuzzing time in all, or
#                                  until the session has done EXECS executions
#   fuzz/run.sh --cmin TARGET      minimise corpus + queue into fuzz/corpus/TARGET (cargo afl cmin)
#   fuzz/run.sh --stats TARGET     executions, crashes and hangs so far
#
# Needs `cargo install cargo-afl` (and `cargo afl config --build` once). Seeds come from
# fuzz/corpus/TARGET, or from fuzz/seeds/TARGET (python3 fuzz/seed_corpus.py) when empty.
# Every chunk appends "target chunk_s execs_done crashes hangs" to fuzz/out/log.txt.
set -euo pipefail
cd "$(dirname "$0")"
LOCK=/tmp/nlslam-timing.lock

build() {
  nice -n 19 cargo afl build --release --bin "$1" -j 2 >&2
}

stat_of() { # stat_of TARGET FIELD
  local f="out/$1/default/fuzzer_stats"
  local v=""
  [ -f "$f" ] && v=$(awk -F' *: *' -v k="$2" '$1==k {print $2}' "$f")
  echo "${v:-0}"
}

# Resuming moves earlier findings to crashes.<date>/ and hangs.<date>/: count them all.
count() { cat <(ls out/"$1"/default/"$2"* 2>/dev/null) | grep -c '^id:' || true; }

if [ "${1:-}" = "--stats" ]; then
  t=$2
  echo "$t execs_done=$(stat_of "$t" execs_done) crashes=$(count "$t" crashes) hangs=$(count "$t" hangs)"
  exit 0
fi

if [ "${1:-}" = "--cmin" ]; then
  t=$2
  build "$t"
  all=$(mktemp -d)
  cp corpus/"$t"/* "$all"/ 2>/dev/null || true
  cp seeds/"$t"/* "$all"/ 2>/dev/null || true
  cp out/"$t"/default/queue/id* "$all"/ 2>/dev/null || true
  rm -rf "corpus/$t.new"
  # `cargo afl cmin` (afl-cmin.py of AFL++ 4.40c) kept 0 files of 797 here; the bash version works.
  bin=${AFL_BIN:-$(ls -d "$HOME"/.local/share/afl.rs/rustc-*/afl.rs-*/afl/bin | tail -1)}
  AFL_SKIP_CPUFREQ=1 nice -n 19 "$bin/afl-cmin.bash" -i "$all" -o "corpus/$t.new" -t 2000 -m 2048 \
    -- "target/release/$t" > /dev/null
  rm -rf "$all"
  if [ -z "$(ls -A "corpus/$t.new" 2>/dev/null)" ]; then echo "cmin kept nothing; corpus/$t unchanged" >&2; exit 1; fi
  rm -rf "corpus/$t"
  mv "corpus/$t.new" "corpus/$t"
  echo "corpus/$t: $(ls "corpus/$t" | wc -l) files, $(du -sh "corpus/$t" | cut -f1)"
  exit 0
fi

t=${1:?usage: fuzz/run.sh TARGET SECONDS}
total=${2:?usage: fuzz/run.sh TARGET SECONDS}
want=${3:-0}
build "$t"
mkdir -p "out/$t"
if [ -n "$(ls -A "corpus/$t" 2>/dev/null)" ]; then in="corpus/$t"; else in="seeds/$t"; fi
left=$total
while [ "$left" -gt 0 ]; do
  if [ "$want" -gt 0 ] && [ "$(stat_of "$t" execs_done)" -ge "$want" ]; then break; fi
  while [ -e "$LOCK" ]; do sleep 10; done
  chunk=$(( left < 120 ? left : 120 ))
  # -i - resumes the previous session (its queue) once there is one.
  src=$in; [ -d "out/$t/default/queue" ] && src=-
  AFL_NO_UI=1 AFL_SKIP_CPUFREQ=1 AFL_I_DONT_CARE_ABOUT_MISSING_CRASHES=1 AFL_NO_AFFINITY=1 \
    nice -n 19 cargo afl fuzz -V "$chunk" -t 2000 -m 2048 -i "$src" -o "out/$t" \
    -- "target/release/$t" > "out/$t/last.log" 2>&1 || { tail -20 "out/$t/last.log"; exit 1; }
  left=$(( left - chunk ))
  echo "$t $chunk $(stat_of "$t" execs_done) $(count "$t" crashes) $(count "$t" hangs)" | tee -a out/log.txt
done
