"""The cross-check self-test of `make all`: every generated kernel against the oracle.

Prints, per kernel, the worst relative error over random points of the whole
domain in the double and the float build, and exits non-zero if any exceeds
its tolerance (1e-10 double, 1e-4 float).
Usage: python tests/selftest.py [points per kernel, default 1000]
"""
import sys
import time
import zlib
from pathlib import Path

sys.path[:0] = [str(Path(__file__).resolve().parent), str(Path(__file__).resolve().parents[1])]

from crosscheck import worst_error  # noqa: E402
from sampling import KERNEL_NAMES  # noqa: E402

from tiltmrac import kernels, kernels_f32  # noqa: E402

TOL = {"double": 1e-10, "float": 1e-4}


def main(n: int) -> int:
    print(f"{'kernel':<24} {'double':>10} {'float':>10}   ({n} random points each)")
    failed, t0 = [], time.perf_counter()
    for name in KERNEL_NAMES:
        seed = zlib.crc32(name.encode())
        errs = {"double": worst_error(kernels, name, n, seed)[0],
                "float": worst_error(kernels_f32, name, n, seed + 1, float_inputs=True)[0]}
        flag = [k for k, v in errs.items() if not v < TOL[k]]
        failed += [f"{name} ({k})" for k in flag]
        print(f"{name:<24} {errs['double']:>10.2e} {errs['float']:>10.2e}   {'FAIL' if flag else 'ok'}", flush=True)
    print(f"{len(KERNEL_NAMES)} kernels in {time.perf_counter() - t0:.1f} s: "
          + ("all agree with the oracle" if not failed else "FAILED: " + ", ".join(failed)))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1]) if len(sys.argv) > 1 else 1000))
