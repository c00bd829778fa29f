# GENERATED FILE - DO NOT EDIT BY HAND. Regenerate: make derive
# Template: derive/codegen/templates/interface.py.jinja
# Inputs:   derivation sha256 8e9ddf923d89a340 over derive/interface.py, derive/symbols.py,
#           derive/codegen/render_interface.py, derive/codegen/generate.py; sympy 1.14.0, casadi
#           3.8.2, jinja2 3.1.6
"""The C interface of the control step as Python data: tiltmrac.interface.

The fields (shapes, units) of tr_params, tr_meas, tr_ref and tr_cmd, the choices of
the enumerated parameters and the status bits, as declared in derive/interface.py
(generated/tr_interface.h holds the same for C). Shapes: () a scalar, (n,) a
vector, (r, c) a row-major matrix. Plain data: nothing here imports NumPy.
"""

#: Dimensions of derive/symbols.py.
N_Q = 6
N_E = 12
N_U = 5
N_PROP = 4
N_PROP_STATE = 6
N_PHI = 39
N_PHI_TRAN = 9
N_THETA_COLS = 6
N_THETA = 234

#: The fields of tr_params, in the struct's order.
PARAM_FIELDS = ("Lx", "Ly", "Lz", "k", "kT", "m", "g", "r_C", "I", "J", "KP", "KD", "P", "Q1", "M", "gamma",
    "theta_bar", "theta0", "h_max", "sigma", "p", "kappa", "dt", "T_max", "alpha_max", "theta_max",
    "phi_filter_hz", "law", "alloc", "adapt")

#: Field -> shape (() for a scalar and for an enumerated field).
PARAM_SHAPES = {
    "Lx": (),
    "Ly": (),
    "Lz": (),
    "k": (),
    "kT": (),
    "m": (),
    "g": (),
    "r_C": (3,),
    "I": (3, 3),
    "J": (3,),
    "KP": (6, 6),
    "KD": (6, 6),
    "P": (12, 12),
    "Q1": (12, 12),
    "M": (12, 12),
    "gamma": (39,),
    "theta_bar": (39, 6),
    "theta0": (39, 6),
    "h_max": (),
    "sigma": (),
    "p": (),
    "kappa": (),
    "dt": (),
    "T_max": (),
    "alpha_max": (),
    "theta_max": (),
    "phi_filter_hz": (),
    "law": (),
    "alloc": (),
    "adapt": (),
}

#: Field -> SI unit ("" for none).
PARAM_UNITS = {
    "Lx": "m",
    "Ly": "m",
    "Lz": "m",
    "k": "N s^2",
    "kT": "m",
    "m": "kg",
    "g": "m/s^2",
    "r_C": "m",
    "I": "kg m^2",
    "J": "kg m^2",
    "KP": "1/s^2",
    "KD": "1/s",
    "P": "",
    "Q1": "",
    "M": "",
    "gamma": "",
    "theta_bar": "",
    "theta0": "",
    "h_max": "",
    "sigma": "",
    "p": "",
    "kappa": "N",
    "dt": "s",
    "T_max": "N",
    "alpha_max": "rad",
    "theta_max": "rad",
    "phi_filter_hz": "Hz",
    "law": "",
    "alloc": "",
    "adapt": "",
}

#: Enumerated field -> its names, in the C enum's order.
PARAM_CHOICES = {
    "law": ("none", "mrac", "emod"),
    "alloc": ("independent", "equal", "bounded", "locked"),
    "adapt": ("blocks", "full"),
}

#: Fields the binding accepts missing.
PARAM_OPTIONAL = ("P",)

#: The fields of tr_meas (Measurement): name -> shape.
MEAS_FIELDS = {
    "q": (6,),
    "qdot": (6,),
    "alpha": (4,),
    "alpha_dot": (4,),
    "Omega": (4,),
    "Omega_dot": (4,),
}

#: The fields of tr_ref (Reference): name -> shape.
REF_FIELDS = {
    "r": (3,),
    "r_dot": (3,),
    "r_ddot": (3,),
    "theta": (),
    "theta_dot": (),
    "theta_ddot": (),
    "psi": (),
    "psi_dot": (),
    "psi_ddot": (),
}

#: The fields of tr_cmd (Command): name -> shape.
CMD_FIELDS = {
    "T": (4,),
    "alpha": (4,),
    "u": (5,),
    "v": (6,),
    "e": (12,),
    "phi_ref": (),
    "h": (),
    "V": (),
    "dtheta_norm": (),
    "status": (),
}

#: Status bits of tr_cmd.status: flag (Command.flags()) -> bit.
STATUS_BITS = {
    "THRUST_SATURATED": 1,
    "TILT_SATURATED": 2,
    "UNREALIZED": 4,
    "LOW_THRUST": 8,
    "BARRIER_STEP": 16,
    "BARRIER_SUBSTEP": 32,
    "OUTSIDE_BARRIER": 64,
    "ERR_INPUT": 256,
    "ERR_ATTITUDE": 512,
    "ERR_ADAPT_STEP": 1024,
    "ERR_NUMERIC": 2048,
}
STATUS_ERROR_MASK = 0xFF00
