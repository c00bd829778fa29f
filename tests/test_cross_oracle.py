"""The generated C agrees with the independent NumPy transcription of the paper.

1000 random points per kernel over the whole domain (tests/sampling.py): 1e-10
relative in the double build, 1e-4 in the float build (float32-rounded inputs
given to both sides).
"""
import zlib

import pytest
from crosscheck import worst_error
from sampling import KERNEL_NAMES

from tiltmrac import kernels, kernels_f32

N_POINTS = 1000


@pytest.mark.parametrize("name", KERNEL_NAMES)
def test_double_build_matches_oracle(name):
    err, where = worst_error(kernels, name, N_POINTS, seed=zlib.crc32(name.encode()))
    assert err < 1e-10, f"{name}: relative error {err:.3e} at {where}"


@pytest.mark.parametrize("name", KERNEL_NAMES)
def test_float_build_matches_oracle(name):
    err, where = worst_error(kernels_f32, name, N_POINTS, seed=1 + zlib.crc32(name.encode()), float_inputs=True)
    assert err < 1e-4, f"{name}: relative error {err:.3e} at {where}"
