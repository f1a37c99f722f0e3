"""An independent plain-numpy implementation of the paper model for scipy.

Written from Eqs. (1)-(4) directly (absolute angles, ``mod`` for the mesh
position, the dead zone of Eq. 2 as ``if``s), sharing no code with the CasADi
model but the parameter values.  Used by the tests (``solve_ivp`` at tight
tolerance) and by the benchmark as the baseline.
"""
from __future__ import annotations

import math



def paper_rhs(p):
    """``f(t, y)`` for ``y = [theta_m, theta_1, theta_2, theta_l, w_m, w_1, w_2, w_l]``."""
    Jm, J1, J2, Jl = p["J_m"], p["J_1"], p["J_2"], p["J_l"]
    km1, cm1, k21, c21, cm = p["k_m1"], p["c_m1"], p["k_21"], p["c_21"], p["c_m"]
    kmin, kmax, eps, z = p["k_min"], p["k_max"], p["epsilon"], p["z_1"]
    rb1, rb2, b, e, Tl = p["r_b1"], p["r_b2"], p["backlash"], p["gear_error"], p["T_l"]
    m1, ws, U, R1, R2, X = p["m_1"], p["omega_s"], p["U_phase"], p["R_1"], p["R_2"], p["X_1"] + p["X_2"]
    pitch = 2 * math.pi / z

    def stiffness(th1):
        x = (th1 % pitch) / pitch
        if x < 1.88 - eps:
            return kmin
        if x < 1.94 - eps:
            return kmin + (kmax - kmin) / 0.06 * (x - (1.88 - eps))
        if x < 0.94:
            return kmax
        return kmax - (kmax - kmin) / 0.06 * (x - 0.94)

    def f(t, y):
        thm, th1, th2, thl, wm, w1, w2, wl = y
        s = (ws - wm) / ws
        Tm = m1 / ws * U * U * R2 * s / ((R1 * s + R2) ** 2 + X * X * s * s)
        dr = rb1 * th1 - rb2 * th2 - e
        if dr > b / 2:
            dl, dld = dr - b / 2, rb1 * w1 - rb2 * w2
        elif dr < -b / 2:
            dl, dld = dr + b / 2, rb1 * w1 - rb2 * w2
        else:
            dl, dld = 0.0, 0.0
        F = stiffness(th1) * dl + cm * dld
        Ts1 = km1 * (thm - th1) + cm1 * (wm - w1)
        Ts2 = k21 * (th2 - thl) + c21 * (w2 - wl)
        return [wm, w1, w2, wl, (Tm - Ts1) / Jm, (Ts1 - rb1 * F) / J1,
                (rb2 * F - Ts2) / J2, (Ts2 - Tl) / Jl]

    def mesh_force(y):
        thm, th1, th2, thl, wm, w1, w2, wl = y
        dr = rb1 * th1 - rb2 * th2 - e
        if dr > b / 2:
            return stiffness(th1) * (dr - b / 2) + cm * (rb1 * w1 - rb2 * w2)
        if dr < -b / 2:
            return stiffness(th1) * (dr + b / 2) + cm * (rb1 * w1 - rb2 * w2)
        return 0.0

    return f, mesh_force
