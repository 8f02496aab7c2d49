#!/usr/bin/env bash
# Setup step: Debian's `wamerican` word list, which crates/language/tests/dictionary_words.rs
# checks spelling correction against (no English word may be "corrected" into another).
#
#   tools/fetch-wordlist.sh
#
# Uses /usr/share/dict/american-english when it is there. Otherwise, as root, installs the
# package (apt-get install wamerican); without root, unpacks the package (apt-get download, no
# installation) into ~/.cache/nlslam/wamerican/, where the test also looks. $NLSLAM_WORDLIST,
# when set, names the list and this script does nothing.
set -euo pipefail

SYSTEM=/usr/share/dict/american-english
CACHE="${HOME}/.cache/nlslam/wamerican"
if [[ -n "${NLSLAM_WORDLIST:-}" ]]; then
    echo "fetch-wordlist: NLSLAM_WORDLIST=$NLSLAM_WORDLIST"
    exit 0
fi
if [[ -f "$SYSTEM" ]]; then
    echo "fetch-wordlist: $SYSTEM is there"
    exit 0
fi
if [[ -f "$CACHE/usr/share/dict/american-english" ]]; then
    echo "fetch-wordlist: $CACHE/usr/share/dict/american-english is there"
    exit 0
fi
if [[ "$(id -u)" = 0 ]]; then
    apt-get install -y wamerican || { apt-get update && apt-get install -y wamerican; }
    exit 0
fi
mkdir -p "$CACHE"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
(cd "$work" && apt-get download wamerican) || {
    echo "fetch-wordlist: cannot download wamerican (no root, no apt lists?): install it (sudo apt-get install wamerican) or set NLSLAM_WORDLIST to a copy" >&2
    exit 1
}
dpkg-deb -x "$work"/wamerican_*.deb "$CACHE"
echo "fetch-wordlist: wamerican unpacked into $CACHE"
