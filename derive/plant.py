"""The plant's rigid-body equations: frame and four tilting, spinning propellers by Kane's method.

This is the simulator's model of the true vehicle. It is built from first
principles with ``sympy.physics.mechanics`` only and imports nothing else of
``derive``: it shares no code with the controller's derivation (kinematics,
dynamics, propellers), so the plant is not the controller's model, and the same
equations cross-check that derivation (tests/test_multibody.py).

How each quantity is formed
---------------------------
* Frames.  ``N`` is inertial (Z up).  ``B`` (the body frame J) is oriented from
  ``N`` by a 3-2-1 body rotation ``orient_body_fixed(N, (psi, theta, phi), 'ZYX')``
  so that ``N.dcm(B) = Rz(psi) Ry(theta) Rx(phi) = R(q)``.
* Coordinates and speeds.  ``q = [x, y, z, phi, theta, psi]``; ``u1..u3`` are the
  components of the inertial velocity of A along ``N.x, N.y, N.z``; ``u4..u6`` the
  body angular velocity of B in N along ``B.x, B.y, B.z``.  The kinematic
  differential equations are ``[x', y', z'] = [u1, u2, u3]`` and
  ``[phi', theta', psi'] = Gamma(q) [u4, u5, u6]`` with Gamma of (1).
* Frame body.  ``RigidBody`` of mass ``m_f`` at ``Cf = A + r_f`` (B components),
  central inertia ``I_f`` (full symmetric, B axes).
* Propeller i.  Frame ``Ti`` rotated from B by ``alpha_i(t)`` about ``B.y``;
  ``Pi`` rotated from ``Ti`` by ``Omega_i(t)`` about ``Ti.z`` (so
  ``B.dcm(Pi) = Ry(alpha_i) Rz(Omega_i)``).  ``alpha_i``, ``Omega_i`` are
  prescribed (the servo and motor states of the simulator, not degrees of
  freedom).  Centre of mass at ``A + r_i``, ``r_1 = [Lx, Ly, Lz]``,
  ``r_2 = [-Lx, Ly, Lz]``, ``r_3 = [-Lx, -Ly, Lz]``, ``r_4 = [Lx, -Ly, Lz]``;
  mass ``m_p``; central inertia ``diag(Jx, Jy, Jz)`` in Pi (a two-blade
  propeller has Jx << Jy: its inertia about B turns with the blade angle).
* Loads.  Gravity ``-m_j g N.z`` at every centre of mass; thrust ``T_i Pi.z`` at
  ``A + r_i``; drag moment ``d_i k_T T_i Pi.z`` (``d = [+1, -1, +1, -1]``) on B
  (``drag_on='propeller'`` puts it on Pi: identical generalized forces because
  alpha and Omega are prescribed); an external force ``F_ext`` (N components) at
  ``E = A + r_ext`` (B components): the rope.
* Kane's equations.  ``KanesMethod(N, q, u, kd_eqs)`` then ``kanes_equations``;
  ``M_k u' = F_k`` with ``M_k`` (6, 6) and ``F_k`` (6,).  The prescribed time
  functions are replaced by plain symbols, highest derivative first.  No
  ``simplify`` is called.
"""

from __future__ import annotations

import functools

import sympy as sp
from sympy.physics.mechanics import (
    KanesMethod,
    Point,
    ReferenceFrame,
    RigidBody,
    dynamicsymbols,
    inertia,
)

D_SIGN = (1, -1, 1, -1)  # drag-moment signs d_i = -s_i (28)
CORNERS = ((1, 1), (-1, 1), (-1, -1), (1, -1))  # (sign of Lx, sign of Ly) for r_1..r_4


def _gamma(phi, theta):
    """Gamma(q) of (1): [phi', theta', psi'] = Gamma omega."""
    s, c, t = sp.sin, sp.cos, sp.tan
    return sp.Matrix([
        [1, s(phi) * t(theta), c(phi) * t(theta)],
        [0, c(phi), -s(phi)],
        [0, s(phi) / c(theta), c(phi) / c(theta)],
    ])


@functools.lru_cache(maxsize=None)
def build_symbolic(drag_on: str = "frame"):
    """Form Kane's equations symbolically.

    Returns a dict with the KanesMethod object, the mass matrix and forcing with
    the prescribed functions replaced by symbols, and the argument symbol lists.
    """
    if drag_on not in ("frame", "propeller"):
        raise ValueError("drag_on must be 'frame' or 'propeller'")
    t = dynamicsymbols._t

    # --- coordinates, speeds
    x, y, z, phi, theta, psi = q = dynamicsymbols("x y z phi theta psi")
    u = dynamicsymbols("u1:7")
    qd = [qi.diff(t) for qi in q]

    # --- parameters
    m_f, rfx, rfy, rfz = sp.symbols("m_f r_fx r_fy r_fz")
    Ixx, Iyy, Izz, Ixy, Iyz, Ixz = sp.symbols("I_xx I_yy I_zz I_xy I_yz I_xz")
    m_p, Jx, Jy, Jz = sp.symbols("m_p J_x J_y J_z")
    Lx, Ly, Lz, k_T, g = sp.symbols("L_x L_y L_z k_T g")
    params = [m_f, rfx, rfy, rfz, Ixx, Iyy, Izz, Ixy, Iyz, Ixz, m_p, Jx, Jy, Jz, Lx, Ly, Lz, k_T, g]
    T = sp.symbols("T1:5")
    F_ext = sp.symbols("F_ex F_ey F_ez")      # N, inertial components (the rope)
    r_ext = sp.symbols("r_ex r_ey r_ez")      # m, its point of application from A, body frame

    # --- prescribed propeller angles
    alpha = dynamicsymbols("alpha1:5")
    Om = dynamicsymbols("Omega1:5")

    # --- frames and kinematics
    N = ReferenceFrame("N")
    B = ReferenceFrame("B")
    B.orient_body_fixed(N, (psi, theta, phi), "ZYX")
    B.set_ang_vel(N, u[3] * B.x + u[4] * B.y + u[5] * B.z)

    O = Point("O")
    O.set_vel(N, 0)
    A = O.locatenew("A", x * N.x + y * N.y + z * N.z)
    A.set_vel(N, u[0] * N.x + u[1] * N.y + u[2] * N.z)

    G = _gamma(phi, theta)
    eul_rates = G * sp.Matrix(u[3:6])
    kd = [qd[0] - u[0], qd[1] - u[1], qd[2] - u[2],
          qd[3] - eul_rates[0], qd[4] - eul_rates[1], qd[5] - eul_rates[2]]

    # --- frame body
    Cf = A.locatenew("Cf", rfx * B.x + rfy * B.y + rfz * B.z)
    Cf.v2pt_theory(A, N, B)
    I_frame = inertia(B, Ixx, Iyy, Izz, ixy=Ixy, iyz=Iyz, izx=Ixz)
    frame = RigidBody("frame", Cf, B, m_f, (I_frame, Cf))

    bodies = [frame]
    loads = [(Cf, -m_f * g * N.z)]
    prop_frames = []
    for i in range(4):
        sx, sy = CORNERS[i]
        Ti = B.orientnew(f"T{i+1}", "Axis", (alpha[i], B.y))
        Pi = Ti.orientnew(f"P{i+1}", "Axis", (Om[i], Ti.z))
        prop_frames.append(Pi)
        Ci = A.locatenew(f"C{i+1}", sx * Lx * B.x + sy * Ly * B.y + Lz * B.z)
        Ci.v2pt_theory(A, N, B)
        Ip = inertia(Pi, Jx, Jy, Jz)
        bodies.append(RigidBody(f"prop{i+1}", Ci, Pi, m_p, (Ip, Ci)))
        loads.append((Ci, -m_p * g * N.z))
        loads.append((Ci, T[i] * Pi.z))
        drag = D_SIGN[i] * k_T * T[i] * Pi.z
        loads.append((B if drag_on == "frame" else Pi, drag))

    E = A.locatenew("E", r_ext[0] * B.x + r_ext[1] * B.y + r_ext[2] * B.z)
    E.v2pt_theory(A, N, B)
    loads.append((E, F_ext[0] * N.x + F_ext[1] * N.y + F_ext[2] * N.z))

    kane = KanesMethod(N, q_ind=q, u_ind=u, kd_eqs=kd)
    fr, frstar = kane.kanes_equations(bodies, loads)
    M = kane.mass_matrix
    F = kane.forcing

    # --- replace the prescribed functions, highest derivative first
    prop_syms = []
    for i in range(4):
        prop_syms.extend(sp.symbols(f"a{i+1} ad{i+1} add{i+1} W{i+1} Wd{i+1} Wdd{i+1}"))
    q_syms = sp.symbols("q1:7")
    u_syms = sp.symbols("v1:7")
    stages: list[dict] = [{}, {}, {}]
    for i in range(4):
        a, ad, add, W, Wd, Wdd = prop_syms[6 * i: 6 * i + 6]
        stages[0][alpha[i].diff(t, 2)] = add
        stages[0][Om[i].diff(t, 2)] = Wdd
        stages[1][alpha[i].diff(t)] = ad
        stages[1][Om[i].diff(t)] = Wd
        stages[2][alpha[i]] = a
        stages[2][Om[i]] = W
    # the speeds and coordinates last (their derivatives must not survive)
    stages.append(dict(zip(u, u_syms)))
    stages.append(dict(zip(q, q_syms)))

    def subs_all(expr):
        for st in stages:
            expr = expr.xreplace(st)
        return expr

    M_s = subs_all(M)
    F_s = subs_all(F)
    leftover = (M_s.atoms(sp.Derivative) | F_s.atoms(sp.Derivative)
                | {f for f in (M_s.atoms(sp.Function) | F_s.atoms(sp.Function))
                   if f.args == (t,)})
    if leftover:
        raise RuntimeError(f"time functions left after substitution: {leftover}")

    return dict(kane=kane, fr=fr, frstar=frstar, M=M_s, F=F_s,
                q=q_syms, u=u_syms, params=params, prop=prop_syms, T=T,
                F_ext=F_ext, r_ext=r_ext,
                N=N, B=B, prop_frames=prop_frames, q_dyn=q, u_dyn=u,
                alpha=alpha, Omega=Om)


def plant_equations(q, u, m_f, r_f, I_f, m_p, J, Lx, Ly, Lz, kT, g, prop, T, F_ext, r_ext):
    """``[M_k (6, 6), F_k (6, 1)]`` of ``M_k u' = F_k`` in the caller's symbols.

    q (6,) [x, y, z (m, inertial), phi, theta, psi (rad)]; u (6,) [v_A (m/s, N
    axes); omega (rad/s, B axes)]; m_f (kg), r_f (3,) m and I_f (3, 3) kg m^2 the
    frame without propellers (centre of mass from A, central inertia, B axes);
    m_p (kg), J (3,) kg m^2 each propeller; Lx, Ly, Lz (m), kT (m), g (m/s^2);
    prop (6, 4) rows [alpha, alpha', alpha'', Omega, Omega', Omega''] per
    propeller column; T (4,) N; F_ext (3,) N, N axes, at r_ext (3,) m, B axes.
    Only the upper triangle of I_f is read (it is symmetric).
    """
    s = build_symbolic()
    mine = list(s["q"]) + list(s["u"]) + list(s["params"]) + list(s["prop"]) + list(s["T"]) \
        + list(s["F_ext"]) + list(s["r_ext"])
    params = [m_f, r_f[0], r_f[1], r_f[2], I_f[0, 0], I_f[1, 1], I_f[2, 2], I_f[0, 1], I_f[1, 2], I_f[0, 2],
              m_p, J[0], J[1], J[2], Lx, Ly, Lz, kT, g]
    props = [prop[r, i] for i in range(4) for r in range(6)]
    theirs = list(q) + list(u) + params + props + list(T) + list(F_ext) + list(r_ext)
    table = dict(zip(mine, theirs))
    return [s["M"].xreplace(table), s["F"].xreplace(table)]
