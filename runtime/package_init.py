"""tiltmrac: adaptive flight control of tilt-rotor multirotors.

``tiltmrac.kernels`` holds the CasADi-generated C of the derivation (double);
``tiltmrac.kernels_f32`` the same C built with ``casadi_real = float``.
The runtime never imports sympy or casadi: those live in ``tiltmrac.derive``,
which only ``make derive`` needs.
"""
# absolute: this file is tiltmrac/__init__.py once installed, and is also read (by make lint) as runtime/'s
from tiltmrac.kernels import Command, Controller, Measurement, Reference

# the two extensions are submodules: `from tiltmrac import *` imports them, `import tiltmrac` does not
__all__ = ["Command", "Controller", "Measurement", "Reference", "kernels", "kernels_f32"]  # noqa: F822
__version__ = "0.1.0"
