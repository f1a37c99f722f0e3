"""Induction-motor torque-slip law (Eq. 4) and the operating point.

Eq. (4) of the paper,

    T_m = m_1/omega_s * U^2 (R_2/s) / ((R_1 + R_2/s)^2 + (X_1 + X_2)^2),

is singular at synchronous speed (s = 0).  Multiplied through by ``s^2`` it
reads

    T_m = m_1/omega_s * U^2 R_2 s / ((R_1 s + R_2)^2 + (X_1 + X_2)^2 s^2),

smooth at s = 0 and valid for s < 0 (generator side).  The stable motor branch
is 0 < s < s_b with the breakdown slip s_b = R_2 / sqrt(R_1^2 + (X_1+X_2)^2).
"""
from __future__ import annotations

import math

import casadi as ca
from scipy.optimize import brentq

from .errors import OperatingPointError


def induction_torque(omega, m_1, omega_s, U, R_1, R_2, X_1, X_2):
    """Electromagnetic torque (N m) at rotor speed ``omega`` (rad/s), Eq. (4)."""
    s = (omega_s - omega) / omega_s
    X = X_1 + X_2
    return m_1 / omega_s * U**2 * R_2 * s / ((R_1 * s + R_2) ** 2 + X**2 * s**2)


def breakdown_slip(R_1, R_2, X_1, X_2):
    """Slip of the maximum torque (the end of the stable branch)."""
    return R_2 / math.sqrt(R_1**2 + (X_1 + X_2) ** 2)


def operating_speed(model, p) -> float:
    """Reference speed ``w_ref`` (rad/s) at which the drive torques balance.

    For a kinematic (speed-prescribed) body it is that speed.  Otherwise the
    speed-reflected torque sum ``R(w) = sum_k g_k T_k(g_k w)`` is solved for a
    root inside the stable speed ranges declared by the torque laws.
    """
    b = model.builder
    pv = ca.DM(p.vector())
    if b.reference_speed is not None:
        return float(ca.evalf(ca.substitute(b.reference_speed, b._p, pv)))
    w = ca.SX.sym("w")
    R = ca.SX(0.0)
    lo, hi = -math.inf, math.inf
    for tq in model.torques:
        g = model.ratio_expr[tq.body]
        R += g * tq.torque(g * w)
        if tq.stable_speed is not None:
            a, c = tq.stable_speed()
            a = float(ca.evalf(ca.substitute(a, b._p, pv))) / float(ca.evalf(ca.substitute(g, b._p, pv)))
            c = float(ca.evalf(ca.substitute(c, b._p, pv))) / float(ca.evalf(ca.substitute(g, b._p, pv)))
            lo, hi = max(lo, min(a, c)), min(hi, max(a, c))
    if not math.isfinite(lo) or not math.isfinite(hi):
        raise OperatingPointError(
            f"model {model.name!r} declares no stable drive speed range; cannot find an operating point")
    Rf = ca.Function("R", [w, b._p], [R])
    r = lambda v: float(Rf(v, pv))
    r_lo, r_hi = r(lo), r(hi)
    if r_lo * r_hi > 0:
        # report the load against what the drive can deliver on its stable branch
        raise OperatingPointError(
            f"no stable operating point: the reflected torque balance is {r_lo:.4g} N m at "
            f"the breakdown speed {lo:.6g} rad/s and {r_hi:.4g} N m at {hi:.6g} rad/s; "
            f"the load exceeds the motor's breakdown torque (reduce T_l or raise U_phase), "
            f"or it drives the motor (T_l < 0)" + _load_ranges(model, w, R, lo, hi, p))
    return brentq(r, lo, hi, xtol=1e-14, rtol=1e-15, maxiter=200)


def _load_ranges(model, w, R, lo, hi, p) -> str:
    """For each parameter of the load laws themselves (torque laws without a
    stable range; not the ratios) on which the torque balance depends
    linearly: its value and the range in which a stable operating point
    exists (for the error message)."""
    b = model.builder
    pv = ca.DM(p.vector())
    loads = [tq for tq in model.torques if tq.stable_speed is None]
    parts = []
    for i, spec in enumerate(model.parameters):
        Pi = b._p[i]
        if not any(ca.depends_on(tq.torque(w), Pi) for tq in loads):
            continue
        dR = ca.jacobian(R, Pi)
        if ca.depends_on(dR, Pi):
            continue  # nonlinear in the parameter: no closed-form range
        F = ca.Function("Rd", [w, b._p], [R, dR])
        # a stable operating point needs R(lo) >= 0 >= R(hi) (torque falls with speed)
        ends = []
        for ww, want in ((lo, +1), (hi, -1)):
            rv, dv = (float(v) for v in F(ww, pv))
            ends.append((p[spec.name] - rv / dv, want * dv) if dv != 0 else None)
        if None in ends:
            continue
        big = max(abs(v) for v, _ in ends)
        ends = [(0.0 if abs(v) < 1e-12 * big else v, s) for v, s in ends]
        lower = [v for v, s in ends if s > 0]
        upper = [v for v, s in ends if s < 0]
        lo_t = f"{max(lower):.6g}" if lower else "-inf"
        hi_t = f"{min(upper):.6g}" if upper else "inf"
        parts.append(f"{spec.name} = {p[spec.name]:g} {spec.unit} (a stable operating point "
                     f"needs {spec.name} in [{lo_t}, {hi_t}] {spec.unit})")
    return ("; " + "; ".join(parts)) if parts else ""


def motor_law(P):
    """Torque law, stable range and outputs for a model's parameter symbols ``P``."""
    args = (P["m_1"], P["omega_s"], P["U_phase"], P["R_1"], P["R_2"], P["X_1"], P["X_2"])

    def torque(omega):
        return induction_torque(omega, *args)

    def stable():
        s_b = P["R_2"] / ca.sqrt(P["R_1"] ** 2 + (P["X_1"] + P["X_2"]) ** 2)
        return P["omega_s"] * (1 - s_b), P["omega_s"]

    def outputs(omega):
        return {"slip": (P["omega_s"] - omega) / P["omega_s"]}

    return torque, stable, outputs
