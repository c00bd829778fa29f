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
if ! command -v apt-get >/dev/null 2>&1; then
  echo "ensure-stress-ng: ERROR: no stress-ng and no apt-get on this machine; install stress-ng by hand" >&2
  exit 1
fi
if [[ $(id -u) -eq 0 ]]; then
  SUDO=()
elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
  SUDO=(sudo -n)
else
  echo "ensure-stress-ng: ERROR: not root and no password-less sudo; as root: apt-get install -y stress-ng" >&2
  exit 1
fi

export DEBIAN_FRONTEND=noninteractive
if ! apt-cache show stress-ng >/dev/null 2>&1; then
  "${SUDO[@]+"${SUDO[@]}"}" apt-get update -q >&2 || { echo "ensure-stress-ng: ERROR: apt-get update failed" >&2; exit 1; }
fi
if ! "${SUDO[@]+"${SUDO[@]}"}" apt-get install -y -q --no-install-recommends stress-ng >&2; then
  echo "ensure-stress-ng: ERROR: apt-get install stress-ng failed" >&2
  exit 1
fi
command -v stress-ng >/dev/null 2>&1 || { echo "ensure-stress-ng: ERROR: stress-ng still missing after install" >&2; exit 1; }
command -v stress-ng
