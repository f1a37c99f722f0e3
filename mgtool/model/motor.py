"""Induction-motor torque-slip law (Eq. 4) and the operating point.

Eq. (4) of the paper,

    T_m = m_1/omega_s * U^2 (R_2/s) / ((R_1 + R_2/s)^2 + (X_1 + X_2)^2),

is singular at synchronous speed (s = 0).  Multiplied through by ``s^2`` it
reads

    T_m = m_1/omega_s * U^2 R_2 s / ((R_1 s + R_2)^2 + (X_1 + X_2)^2 s^2),

smooth at s = 0 and valid for s < 0 (generator side).  The stable motor branch
is 0 < s < s_b with the breakdown slip s_b = R_2 / sqrt(R_1^2 + (X_1+X_2)^2).

For a model of your own, :data:`MOTOR_PARAMETERS` is the motor's parameter
table (the paper's Table 1 values) to extend a model's table with, and
:func:`induction_motor` (or :func:`add_induction_motor`) the torque law on a
model's parameter symbols; ``names=`` maps the law's seven parameters to
other names of the model (or to fixed numbers).

Examples
--------
A rotor driving a load through a shaft:

>>> from mgtool.model import ModelBuilder
>>> from mgtool.model.params import Parameter, derive
>>> table = derive(MOTOR_PARAMETERS, extend=[
...     Parameter("J_m", "kg m^2", 0.0214, lower=0.0, lower_open=True),
...     Parameter("T_l", "N m", 10.0)])
>>> b = ModelBuilder("motor_and_load", table)
>>> _ = b.body("motor", b.p["J_m"]); _ = b.body("load", 1e-3)
>>> _ = b.shaft("shaft", "motor", "load", 1e5, 10.0)
>>> _ = add_induction_motor(b, "motor")
>>> _ = b.torque("load", "load", lambda omega: -b.p["T_l"])
>>> model = b.build()
>>> w = operating_speed(model, {"T_l": 10.0})   # rad/s; the motor carries 10 N m there
>>> round(float(induction_torque(w, *(s.default for s in MOTOR_PARAMETERS))), 9)
10.0
>>> MOTOR_PARAMETERS.spec("omega_s").default * (1 - 0.08576) < w < 157.08
True

References
----------
Eq. (4) of the seed paper; Table 1 for the default values.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Mapping

import casadi as ca
import numpy as np

from ..errors import ModelError, OperatingPointError
from ..util.fastcall import fast
from .params import Parameter, ParameterTable
from .param_input import as_params

__all__ = ["MOTOR_PARAMETERS", "MotorLaw", "induction_motor", "add_induction_motor",
           "induction_torque", "breakdown_slip", "operating_speed", "motor_law"]

_POS = dict(lower=0.0, lower_open=True)
#: The parameters of Eq. (4) with the values of Table 1 of the seed paper.
MOTOR_PARAMETERS = ParameterTable((
    Parameter("m_1", "1", 3.0, lower=1.0, integer=True, description="motor phase number"),
    Parameter("omega_s", "rad/s", 157.08, **_POS, description="synchronous speed"),
    Parameter("U_phase", "V", 220.0, **_POS, description="phase voltage"),
    Parameter("R_1", "ohm", 0.76942, lower=0.0, description="stator resistance"),
    Parameter("R_2", "ohm", 0.39568, **_POS, description="rotor resistance (stator side)"),
    Parameter("X_1", "ohm", 2.2745, lower=0.0, description="stator leakage reactance"),
    Parameter("X_2", "ohm", 2.2745, lower=0.0, description="rotor leakage reactance (stator side)"),
))


def induction_torque(omega, m_1, omega_s, U, R_1, R_2, X_1, X_2):
    """Electromagnetic torque (N m) at rotor speed ``omega`` (rad/s), Eq. (4).

    Parameters
    ----------
    omega : float or casadi.SX
        Rotor speed (rad/s).
    m_1 : float
        Phase number.
    omega_s : float
        Synchronous speed (rad/s).
    U : float
        Phase voltage (V).
    R_1, R_2 : float
        Stator and (stator-side) rotor resistance (ohm).
    X_1, X_2 : float
        Stator and rotor leakage reactance (ohm).

    Examples
    --------
    At the paper's mesh frequency 620.3 Hz (25 teeth) the motor torque is
    16.947 N m (docs/model.md):

    >>> w = 2 * math.pi * 620.3 / 25
    >>> round(induction_torque(w, 3, 157.08, 220.0, 0.76942, 0.39568, 2.2745, 2.2745), 3)
    16.947
    """
    s = (omega_s - omega) / omega_s
    X = X_1 + X_2
    return m_1 / omega_s * U**2 * R_2 * s / ((R_1 * s + R_2) ** 2 + X**2 * s**2)


def breakdown_slip(R_1, R_2, X_1, X_2):
    """Slip of the maximum torque (the end of the stable branch), ``R_2 /
    sqrt(R_1^2 + (X_1 + X_2)^2)``.

    Examples
    --------
    >>> round(breakdown_slip(0.76942, 0.39568, 2.2745, 2.2745), 5)
    0.08576
    """
    return R_2 / math.sqrt(R_1**2 + (X_1 + X_2) ** 2)


def operating_speed(model, p) -> float:
    """Reference speed ``w_ref`` (rad/s) at which the drive torques balance.

    For a kinematic (speed-prescribed) body it is that speed.  Otherwise the
    speed-reflected torque sum ``R(w) = sum_k g_k T_k(g_k w)`` is solved for a
    root inside the stable speed ranges declared by the torque laws.

    Parameters
    ----------
    model : HybridModel
    p : ParameterSet or mapping
        Parameters of ``model`` (:func:`~mgtool.model.params.as_params`).

    Returns
    -------
    float
        ``w_ref`` (rad/s).

    Raises
    ------
    OperatingPointError
        No stable operating point; names the load parameters and their
        admissible ranges where they enter linearly.
    """
    p = as_params(model, p)
    b = model.builder
    pv = np.asarray(p.vector(), float)
    if b.reference_speed is not None:
        return model.value(b.reference_speed, p)
    w, R, Rd, ranges = _torque_balance(model)
    lo, hi = -math.inf, math.inf
    if ranges is not None:
        v = fast(ranges, model)(pv).ravel()
        for a, c in zip(v[0::2], v[1::2]):
            lo, hi = max(lo, min(a, c)), min(hi, max(a, c))
    if not math.isfinite(lo) or not math.isfinite(hi):
        raise OperatingPointError(
            f"model {model.name!r} declares no stable drive speed range, so no operating point can be "
            f"found: give the driving torque law one (ModelBuilder.torque(name, body, law, "
            f"stable_speed=lambda: (lo, hi)), the speeds in rad/s where the driver is stable; an induction "
            f"motor's add_induction_motor does so), or prescribe a body's speed (body(..., kinematic_speed=))")
    Rb = fast(Rd, model)

    def r(v):
        """The balance (N m) and its slope at the reference speed ``v``."""
        a, da = Rb(v, pv).ravel()
        return float(a), float(da)

    r_lo, r_hi = r(lo)[0], r(hi)[0]
    if r_lo * r_hi > 0:
        # report the load against what the drive can deliver on its stable branch
        induction = "U_phase" in p
        ends = (f"the breakdown speed {lo:.6g} rad/s and {r_hi:.4g} N m at {hi:.6g} rad/s" if induction else
                f"{lo:.6g} rad/s and {r_hi:.4g} N m at {hi:.6g} rad/s, the ends of the drive's stable speed "
                f"range (its stable_speed)")
        why = ("the load exceeds the motor's breakdown torque (reduce T_l or raise U_phase), or it drives the "
               "motor (T_l < 0)" if induction else
               "the load exceeds what the drive delivers on its stable range, or it drives the drive")
        raise OperatingPointError(
            f"no stable operating point: the reflected torque balance is {r_lo:.4g} N m at {ends}; {why}"
            + _load_ranges(model, w, R, lo, hi, p))
    return float(bracketed_root(r, float(lo), float(hi), r_lo, r_hi))


def bracketed_root(f, lo: float, hi: float, f_lo: float, f_hi: float, xtol: float = 1e-14,
                   rtol: float = 1e-15, maxiter: int = 200) -> float:
    """The root of ``f`` in ``[lo, hi]`` (``f_lo``, ``f_hi`` its values at the
    ends, of opposite signs or zero): ``f(v)`` returns the value and the
    derivative.  Newton from the secant point, kept inside the shrinking
    bracket; a bisection where a step leaves it or ``|f|`` does not halve.
    Ends when the step is below ``xtol + rtol |v|`` (the criterion of
    scipy's brentq; scipy.optimize is not imported for it: ~0.35 s per
    process, for a smooth monotone torque balance)."""
    if f_lo == 0:
        return lo
    if f_hi == 0:
        return hi
    if f_lo * f_hi > 0:
        raise ValueError("bracketed_root: f(lo) and f(hi) have the same sign")
    a, b, fa = lo, hi, f_lo
    v = a - fa * (b - a) / (f_hi - fa)
    last = math.inf
    for _ in range(maxiter):
        fv, dv = f(v)
        if fv == 0:
            return v
        if (fv < 0) == (fa < 0):
            a, fa = v, fv
        else:
            b = v
        step = -fv / dv if dv != 0 else math.inf
        new = v + step
        if abs(step) <= xtol + rtol * abs(v) and min(a, b) <= new <= max(a, b):
            # converged: a Newton step below the tolerance inside the bracket
            # (tested before the halving rule, which the rounding noise of
            # |f| at the root trips: it bisected ~40 more times from the far
            # end of the bracket, 47 evaluations against 6 on paper_4dof)
            return new
        if not (min(a, b) < new < max(a, b)) or abs(fv) > 0.5 * last:
            new = 0.5 * (a + b)
            step = new - v
        last = abs(fv)
        v = new
        if abs(step) <= xtol + rtol * abs(v) or abs(b - a) <= xtol + rtol * abs(v):
            return v
    return v


def _torque_balance(model):
    """The speed-reflected torque balance ``R(w, p)`` and the stable speed
    ranges of the drive laws, compiled once per model: ``(w, R, Rd, ranges)``
    with ``Rd(w, p)`` the balance and its derivative in ``w``, ``ranges(p)``
    the ends ``(a, c)`` of every declared range (rad/s of the reference), or
    ``None`` when no law declares one."""
    hit = model.__dict__.get("_torque_balance")
    if hit is None:
        b = model.builder
        w = ca.SX.sym("w")
        R = ca.SX(0.0)
        ends = []
        for tq in model.torques:
            g = model.ratio_expr[tq.body]
            R += g * tq.torque(g * w)
            if tq.stable_speed is not None:
                a, c = tq.stable_speed()
                ends += [a / g, c / g]
        ranges = ca.Function("stable_ranges", [b._p], [ca.vertcat(*ends)]) if ends else None
        Rd = ca.Function("R_dR", [w, b._p], [ca.vertcat(R, ca.jacobian(R, w))])
        hit = model.__dict__["_torque_balance"] = (w, R, Rd, ranges)
    return hit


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
        p0 = ca.DM(pv)
        p0[i] = 0.0  # linear in it: the root from the balance at 0, not p - R / R' (which cancels at 1e30)
        for ww, want in ((lo, +1), (hi, -1)):
            rv, dv = (float(v) for v in F(ww, p0))
            ends.append((-rv / dv, want * dv) if dv != 0 else None)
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


@dataclass(frozen=True)
class MotorLaw:
    """A drive torque law for :meth:`ModelBuilder.torque`.

    Unpacks as ``torque, stable_speed, outputs``.

    Attributes
    ----------
    torque : callable
        ``torque(omega) -> SX``, N m at body speed ``omega`` (rad/s).
    stable_speed : callable
        ``stable_speed() -> (lo, hi)``, the stable motor branch (rad/s):
        from the breakdown speed to the synchronous speed.
    outputs : callable
        ``outputs(omega) -> {name: SX}``; here the slip (1).
    """

    torque: Callable[[ca.SX], ca.SX]
    stable_speed: Callable[[], tuple[ca.SX, ca.SX]]
    outputs: Callable[[ca.SX], dict[str, ca.SX]]

    def __iter__(self):
        return iter((self.torque, self.stable_speed, self.outputs))


def induction_motor(P: Mapping[str, ca.SX], names: Mapping[str, str | float] | None = None,
                    slip_output: str = "slip") -> MotorLaw:
    """The induction motor of Eq. (4) on a model's parameter symbols.

    Parameters
    ----------
    P : mapping
        ``name -> symbol``, the ``p`` of a :class:`~mgtool.model.ModelBuilder`.
    names : mapping, optional
        For each of the law's parameters (the names of
        :data:`MOTOR_PARAMETERS`: ``m_1, omega_s, U_phase, R_1, R_2, X_1,
        X_2``) the model's parameter name, or a number (SI) to fix it.
        Default: the same names.
    slip_output : str
        Name of the slip output.

    Returns
    -------
    MotorLaw

    Raises
    ------
    ModelError
        A law parameter that is neither in ``P`` nor mapped by ``names``,
        or a ``names`` key that is not a law parameter.
    """
    names = dict(names or {})
    law = MOTOR_PARAMETERS.names
    bad = [k for k in names if k not in law]
    if bad:
        raise ModelError(f"induction_motor: names= maps {', '.join(bad)}, not parameters of the "
                         f"motor law ({', '.join(law)})")
    sym = {}
    missing = []
    for n in law:
        target = names.get(n, n)
        if isinstance(target, str):
            if target in P:
                sym[n] = P[target]
            else:
                missing.append(n if target == n else f"{n} (as {target!r})")
        else:
            sym[n] = ca.SX(float(target))
    if missing:
        raise ModelError(
            f"induction_motor: the model has no parameter for {', '.join(missing)}; extend its table "
            f"with MOTOR_PARAMETERS (derive(table, extend=MOTOR_PARAMETERS)) or map them with "
            f"names={{law name: model name or value}}")
    args = tuple(sym[n] for n in law)
    omega_s = sym["omega_s"]

    def torque(omega):
        return induction_torque(omega, *args)

    def stable():
        s_b = sym["R_2"] / ca.sqrt(sym["R_1"] ** 2 + (sym["X_1"] + sym["X_2"]) ** 2)
        return omega_s * (1 - s_b), omega_s

    def outputs(omega):
        return {slip_output: (omega_s - omega) / omega_s}

    return MotorLaw(torque, stable, outputs)


def add_induction_motor(builder, body: str, name: str = "motor",
                        names: Mapping[str, str | float] | None = None) -> str:
    """Add the motor of :func:`induction_motor` as torque law ``name`` on ``body``.

    Returns the name of the torque law (its torque is the output
    ``{name}_torque``, N m; the slip the output ``slip``)."""
    law = induction_motor(builder.p, names)
    return builder.torque(name, body, law.torque, law.stable_speed, law.outputs)


def motor_law(P):
    """``(torque, stable_speed, outputs)`` of :func:`induction_motor` with
    the default names (kept for model files written before it)."""
    return tuple(induction_motor(P))
