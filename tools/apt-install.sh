#!/usr/bin/env bash
# tools/apt-install.sh WHO PKG... - install Debian packages for the project's ensure-* scripts.
#
# WHO names the caller in messages (e.g. ensure-toolchain). As root, or through password-less
# sudo; `apt-get update` first. Exits non-zero with one line on stderr when it cannot install
# (no apt-get, not root and no sudo, or apt failed).
set -euo pipefail

who=$1
shift
if ! command -v apt-get >/dev/null 2>&1; then
  echo "$who: ERROR: no apt-get on this machine; install $* (or equivalents) by hand" >&2
  exit 1
fi
if [[ $(id -u) -eq 0 ]]; then
  SUDO=()
elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
  SUDO=(sudo -n)
else
  echo "$who: ERROR: not root and no password-less sudo; as root: apt-get update && apt-get install -y --no-install-recommends $*" >&2
  exit 1
fi
echo "$who: installing $*" >&2
export DEBIAN_FRONTEND=noninteractive
if ! "${SUDO[@]+"${SUDO[@]}"}" apt-get update -q >&2; then
  echo "$who: ERROR: apt-get update failed" >&2
  exit 1
fi
if ! "${SUDO[@]+"${SUDO[@]}"}" apt-get install -y -q --no-install-recommends "$@" >&2; then
  echo "$who: ERROR: apt-get install $* failed" >&2
  exit 1
fi
