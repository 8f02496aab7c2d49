#!/usr/bin/env bash
# RUSTC_WRAPPER for tools/build-cost.sh: runs rustc and appends one line per compiled crate to
# $WRAP_LOG: "package version crate_name crate_types[test] user_s sys_s wall_s" (GNU time).
set -u
rustc="$1"; shift
name=""; prev=""; ctype=""; test_flag=""
for a in "$@"; do
  [[ "$prev" == "--crate-name" ]] && name="$a"
  [[ "$prev" == "--crate-type" ]] && ctype="$ctype$a,"
  [[ "$a" == "--test" ]] && test_flag="test"
  prev="$a"
done
# cargo's own probes (no crate name) and everything when no log is asked for run unmeasured.
if [[ -z "$name" || -z "${WRAP_LOG:-}" ]]; then exec "$rustc" "$@"; fi
exec /usr/bin/time -f "${CARGO_PKG_NAME:-?} ${CARGO_PKG_VERSION:-?} $name ${ctype}${test_flag} %U %S %e" \
    -a -o "$WRAP_LOG" "$rustc" "$@"
