#!/usr/bin/env bash
# tools/ensure-toolchain.sh - make sure the Cortex-M firmware toolchain is present.
#
# Needs: arm-none-eabi-gcc (+ binutils: size, nm, objcopy), newlib's headers and
# the Cortex-M4F hard-float libraries, and qemu-system-arm. Idempotent: when all
# of them are there it does nothing (no network). Otherwise, on Debian/Ubuntu,
#   apt-get update && apt-get install -y --no-install-recommends \
#       gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm
# as root, or through sudo when not root. Exits non-zero with a clear message
# when it cannot install (no apt-get, not root and no sudo, or apt failed).
set -euo pipefail

PKGS=(gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm)
FLAGS=(-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16)

missing() {
  local what=()
  for tool in arm-none-eabi-gcc arm-none-eabi-size arm-none-eabi-nm arm-none-eabi-objcopy; do
    command -v "$tool" >/dev/null 2>&1 || what+=("$tool")
  done
  if command -v arm-none-eabi-gcc >/dev/null 2>&1; then
    # newlib headers: <math.h> must preprocess for the target
    if ! printf '#include <math.h>\n#include <string.h>\n#include <stdint.h>\n' |
        arm-none-eabi-gcc "${FLAGS[@]}" -E -x c - -o /dev/null >/dev/null 2>&1; then
      what+=("newlib headers")
    fi
    # newlib libraries for this multilib: gcc prints a bare name when the file is absent
    for lib in libc.a libm.a; do
      local p
      p=$(arm-none-eabi-gcc "${FLAGS[@]}" -print-file-name="$lib" 2>/dev/null || true)
      [[ "$p" == /* && -f "$p" ]] || what+=("newlib $lib")
    done
  fi
  command -v qemu-system-arm >/dev/null 2>&1 || what+=("qemu-system-arm")
  printf '%s\n' "${what[@]+"${what[@]}"}"
}

need=$(missing)
if [[ -z "$need" ]]; then
  exit 0
fi

echo "ensure-toolchain: missing: $(echo "$need" | paste -sd, -)" >&2
"$(dirname "$0")/apt-install.sh" ensure-toolchain "${PKGS[@]}"

need=$(missing)
if [[ -n "$need" ]]; then
  echo "ensure-toolchain: ERROR: still missing after install: $(echo "$need" | paste -sd, -)" >&2
  exit 1
fi
echo "ensure-toolchain: ok ($(arm-none-eabi-gcc -dumpfullversion), $(qemu-system-arm --version | head -n1))" >&2
