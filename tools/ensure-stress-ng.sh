#!/usr/bin/env bash
# tools/ensure-stress-ng.sh - make sure stress-ng (Debian's package) is present; print its path.
#
# The flights under CPU load (tests/test_flying_e2e.py, benchmarks/flight_load_study.py) load
# the machine with `stress-ng --cpu N`. Idempotent: when stress-ng is on PATH it prints the path
# and does nothing else (no network). Otherwise, on Debian/Ubuntu,
#   apt-get install -y --no-install-recommends stress-ng
# (after apt-get update when the package lists do not know it yet), as root or through
# password-less sudo. Exits non-zero with one line on stderr when it cannot install.
set -euo pipefail

if command -v stress-ng >/dev/null 2>&1; then
  command -v stress-ng
  exit 0
fi
"$(dirname "$0")/apt-install.sh" ensure-stress-ng stress-ng
command -v stress-ng >/dev/null 2>&1 || { echo "ensure-stress-ng: ERROR: stress-ng still missing after install" >&2; exit 1; }
command -v stress-ng
