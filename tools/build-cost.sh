#!/usr/bin/env bash
# What a package adds to a cold build of the test suite on an idle 2-core machine (the CI budget
# of issue 14 for nlslam-encoder): one cold `cargo test --workspace --locked --no-run` into a
# fresh target dir with every rustc run's CPU time logged (tools/rustc-cpu-time.sh), cargo's unit
# graph of the same command, and tools/build_cost.py scheduling both with and without the
# package's exclusive units. CPU times barely move with the load of a shared machine; the wall
# time of the build itself is printed too but is not the figure.
#
#   tools/build-cost.sh [PACKAGE] [OUT]      # defaults: nlslam-encoder, target/build-cost
#
# The unit graph is an unstable cargo output: it is read with cargo's channel override
# (__CARGO_TEST_CHANNEL_OVERRIDE_DO_NOT_USE_THIS=nightly) on the stable toolchain; nothing is
# built with unstable features.
set -euo pipefail
cd "$(dirname "$0")/.."
pkg="${1:-nlslam-encoder}"
out="${2:-target/build-cost}"
rm -rf "$out"
mkdir -p "$out"
out="$(cd "$out" && pwd)"
__CARGO_TEST_CHANNEL_OVERRIDE_DO_NOT_USE_THIS=nightly CARGO_TARGET_DIR="$out/target" \
    cargo test --workspace --locked --no-run -Z unstable-options --unit-graph > "$out/unit-graph.json"
SECONDS=0
WRAP_LOG="$out/rustc-cpu.log" RUSTC_WRAPPER="$PWD/tools/rustc-cpu-time.sh" CARGO_TARGET_DIR="$out/target" \
    cargo test --workspace --locked --no-run 2> "$out/cargo.log"
echo "cold build: ${SECONDS} s wall on this machine (load average $(cut -d' ' -f1-3 /proc/loadavg) at the end)"
python3 tools/build_cost.py --unit-graph "$out/unit-graph.json" --cpu-log "$out/rustc-cpu.log" \
    --without "$pkg" --cores 2 | tee "$out/summary.txt"
rm -rf "$out/target"
