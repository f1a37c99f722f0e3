"""Building torsional drive-train models as explicit hybrid systems.

A model is a set of rigid rotating bodies joined by shafts (spring-dampers)
and gear meshes (time-varying stiffness, backlash, gear error), driven by
torque laws (an induction motor, a constant load).  :class:`ModelBuilder`
collects these elements and :meth:`ModelBuilder.build` turns them into a
:class:`HybridModel`: CasADi SX equations with *explicit modes* (mesh phase and
contact state of every mesh), guard functions with directions, and named
outputs.

Coordinates.  Every body ``k`` turns, in steady operation, at ``g_k * w_ref``
where ``g_k`` is its kinematic ratio (1 for the reference side, ``r_1/r_2``
behind a mesh) and ``w_ref`` the reference speed (the operating point).  The
states are the angles *in that co-rotating frame*, ``phi_k = theta_k -
g_k w_ref t``, and their rates.  They stay small, so absolute tolerances mean
something, while ``theta_k`` itself (which sets the mesh phase) is recovered
exactly as ``phi_k + g_k w_ref t``.  Twists, mesh deflections and the
reduced coordinates of the TSPDR method do not depend on the frame.

References
----------
The paper model is Eqs. (1)-(4) of the seed paper, with the mesh force
multiplied by the base radii in the torque equations (see docs/model.md).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import casadi as ca
import numpy as np

from .errors import ModelError
from .params import Parameter, ParameterSet

DRIVE, SEPARATED, BACK = 1, 0, -1
#: entries of the discrete state per mesh: tooth index, phase, contact, and a
#: stiffness override (N/m; 0 = use the phase law) used by linearisation
ND = 4
CONTACT_NAMES = {DRIVE: "drive", SEPARATED: "separated", BACK: "back"}


# ---------------------------------------------------------------- elements
@dataclass(frozen=True)
class Body:
    name: str
    inertia: ca.SX
    kinematic: bool = False  # speed prescribed (= g * w_ref), no state


@dataclass(frozen=True)
class Shaft:
    name: str
    a: str
    b: str
    stiffness: ca.SX
    damping: ca.SX
    cubic: ca.SX = ca.SX(0.0)  # hardening coefficient (N m/rad^3)


@dataclass(frozen=True)
class MeshPhase:
    """One piece of a periodic piecewise-linear mesh stiffness.

    ``start``/``end`` are fractions of the mesh pitch (symbolic), ``k_start``
    and ``k_end`` the stiffness at those ends (N/m)."""
    name: str
    start: ca.SX
    end: ca.SX
    k_start: ca.SX
    k_end: ca.SX


@dataclass(frozen=True)
class Marker:
    """A named point of the mesh cycle logged as an event (e.g. K, L)."""
    kind: str
    position: ca.SX  # fraction of the pitch


@dataclass(frozen=True)
class Mesh:
    name: str
    a: str  # driving body
    b: str  # driven body
    r_a: ca.SX
    r_b: ca.SX
    teeth: ca.SX  # tooth number of body a (sets the pitch 2 pi / teeth)
    phases: tuple[MeshPhase, ...]
    damping: ca.SX
    backlash: ca.SX
    error: ca.SX
    markers: tuple[Marker, ...] = ()


@dataclass(frozen=True)
class TorqueLaw:
    """External torque on a body: ``torque(omega_body) -> SX``.

    ``stable_speed`` gives the speed range (rad/s, in the body's own speed)
    where the law is a stable driver, used to pick the operating point."""
    name: str
    body: str
    torque: Callable[[ca.SX], ca.SX]
    stable_speed: Callable[[], tuple[ca.SX, ca.SX]] | None = None
    outputs: Callable[[ca.SX], dict[str, ca.SX]] | None = None


def trapezoidal_stiffness(k_min, k_max, epsilon, ramp=0.06, marker_position=0.5):
    """Eq. (3) of the paper: single/ramp-up/double/ramp-down phases.

    With ``x`` the mesh position in [0, 1): ``k_min`` on [0, 1.88-eps),
    ramp up on [1.88-eps, 1.94-eps), ``k_max`` on [1.94-eps, 1-ramp), ramp
    down on [1-ramp, 1).  Markers ``K`` (single-to-double alteration) and
    ``L`` (double-to-single) sit at ``marker_position`` of each ramp (0.5: the
    mid-point; see docs/margins.md for why).
    """
    up0 = 2.0 - 2.0 * ramp - epsilon  # = 1.88 - eps for the paper's ramp 0.06
    up1 = up0 + ramp
    dn0 = 1.0 - ramp
    phases = (
        MeshPhase("single", 0.0, up0, k_min, k_min),
        MeshPhase("ramp_up", up0, up1, k_min, k_max),
        MeshPhase("double", up1, dn0, k_max, k_max),
        MeshPhase("ramp_down", dn0, 1.0, k_max, k_min),
    )
    markers = (Marker("K", up0 + marker_position * ramp),
               Marker("L", dn0 + marker_position * ramp))
    return phases, markers


def constant_stiffness(k):
    """A single phase of constant stiffness (for tests and linear models)."""
    return (MeshPhase("constant", 0.0, 1.0, k, k),), ()


# ---------------------------------------------------------------- builder
class ModelBuilder:
    """Collects bodies, shafts, meshes and torque laws of a model.

    Examples
    --------
    >>> b = ModelBuilder("two_mass", [Parameter("J", "kg m^2", 1.0, 0, lower_open=True)])
    >>> p = b.p
    >>> _ = b.body("a", p["J"]); _ = b.body("b", p["J"])
    >>> _ = b.shaft("s", "a", "b", 100.0, 0.1)
    """

    def __init__(self, name: str, parameters: Sequence[Parameter], description: str = ""):
        self.name = name
        self.description = description
        self.parameters = tuple(parameters)
        names = [s.name for s in self.parameters]
        if len(set(names)) != len(names):
            raise ModelError(f"model {name!r}: duplicate parameter names")
        self._p = ca.SX.sym("p", len(names))
        self.p = {n: self._p[i] for i, n in enumerate(names)}
        self.bodies: list[Body] = []
        self.shafts: list[Shaft] = []
        self.meshes: list[Mesh] = []
        self.torques: list[TorqueLaw] = []
        self.extra_outputs: dict[str, Callable] = {}
        self.reference: str | None = None
        self.reference_speed: ca.SX | None = None  # for kinematic drives

    def _check_body(self, name):
        if name not in {b.name for b in self.bodies}:
            raise ModelError(f"model {self.name!r}: unknown body {name!r}")

    def body(self, name: str, inertia, kinematic_speed=None) -> str:
        """Add a rigid body of ``inertia`` (kg m^2).  With ``kinematic_speed``
        (rad/s) its speed is prescribed and it carries no state."""
        if name in {b.name for b in self.bodies}:
            raise ModelError(f"model {self.name!r}: body {name!r} defined twice")
        kin = kinematic_speed is not None
        self.bodies.append(Body(name, ca.SX(inertia), kin))
        if self.reference is None or kin:
            if kin and self.reference_speed is not None:
                raise ModelError("only one kinematic (speed-prescribed) body is supported")
            self.reference = name
            if kin:
                self.reference_speed = ca.SX(kinematic_speed)
        return name

    def shaft(self, name, a, b, stiffness, damping, cubic=0.0) -> str:
        """Torsional spring-damper between bodies ``a`` and ``b``: torque
        ``k tw + k3 tw^3 + c tw'`` (k in N m/rad, c in N m s/rad, the optional
        hardening ``cubic`` k3 in N m/rad^3)."""
        self._check_body(a), self._check_body(b)
        self.shafts.append(Shaft(name, a, b, ca.SX(stiffness), ca.SX(damping), ca.SX(cubic)))
        return name

    def mesh(self, name, a, b, r_a, r_b, teeth, stiffness, damping,
             backlash=0.0, error=0.0) -> str:
        """Gear mesh: driving body ``a`` (base radius ``r_a`` m, ``teeth``),
        driven body ``b`` (``r_b`` m).  ``stiffness`` is ``(phases, markers)``
        from :func:`trapezoidal_stiffness` or :func:`constant_stiffness`;
        ``damping`` in N s/m, ``backlash`` (total, m) and ``error`` (m) enter
        Eq. (2)."""
        self._check_body(a), self._check_body(b)
        phases, markers = stiffness
        self.meshes.append(Mesh(name, a, b, ca.SX(r_a), ca.SX(r_b), ca.SX(teeth),
                                tuple(phases), ca.SX(damping), ca.SX(backlash),
                                ca.SX(error), tuple(markers)))
        return name

    def torque(self, name, body, law, stable_speed=None, outputs=None) -> str:
        """External torque ``law(omega_body)`` (N m) on ``body``."""
        self._check_body(body)
        self.torques.append(TorqueLaw(name, body, law, stable_speed, outputs))
        return name

    def output(self, name: str, fn: Callable[["Symbols"], ca.SX]) -> None:
        """Register an output ``fn(symbols) -> SX`` evaluated after the solve."""
        self.extra_outputs[name] = fn

    def build(self) -> "HybridModel":
        return HybridModel(self)


# ---------------------------------------------------------------- compiled model
@dataclass
class Symbols:
    """Symbolic handles passed to output functions."""
    t: ca.SX
    x: ca.SX
    p: dict
    d: ca.SX
    w_ref: ca.SX
    theta: dict
    omega: dict
    alpha: dict  # angular accelerations (from the equations of motion)
    phi: dict
    phidot: dict
    ratio: dict  # kinematic ratios g_k
    inertia: dict
    values: dict  # the outputs built so far


class HybridModel:
    """A built model: CasADi equations, modes, guards and outputs.

    Discrete state ``d`` (a float vector): for each mesh ``[tooth, phase,
    contact, k_fix]`` with ``tooth`` the tooth-pass index n (the mesh position is
    ``theta_a / pitch - n``), ``phase`` the index into the mesh's phases and
    ``contact`` +1 (drive side), 0 (separated), -1 (back side); ``k_fix`` > 0
    replaces the mesh stiffness law by that constant (N/m), for linearisation.
    """

    def __init__(self, b: ModelBuilder):
        self.name = b.name
        self.description = b.description
        self.parameters = b.parameters
        self.builder = b
        self.bodies = list(b.bodies)
        self.meshes = list(b.meshes)
        self.shafts = list(b.shafts)
        self.torques = list(b.torques)
        if not self.bodies:
            raise ModelError(f"model {self.name!r} has no bodies")
        self._ratios()
        free = [bd for bd in self.bodies if not bd.kinematic]
        self.free_bodies = [bd.name for bd in free]
        n = len(free)
        self.state_names = [f"phi_{nm}" for nm in self.free_bodies] + \
                           [f"phidot_{nm}" for nm in self.free_bodies]
        self.nx = 2 * n
        self.nd = ND * len(self.meshes)
        self._t = ca.SX.sym("t")
        self._x = ca.SX.sym("x", self.nx)
        self._d = ca.SX.sym("d", max(self.nd, 1))
        self._w = ca.SX.sym("w_ref")
        self._p = b._p
        self._equations()
        self._compile()

    # -- kinematics
    def _ratios(self):
        g = {self.builder.reference: ca.SX(1.0)}
        edges = [(s.a, s.b, None) for s in self.shafts] + [(m.a, m.b, m) for m in self.meshes]
        changed = True
        while changed:
            changed = False
            for a, bb, m in edges:
                ra = 1.0 if m is None else m.r_a / m.r_b
                if a in g and bb not in g:
                    g[bb] = g[a] * ra; changed = True
                elif bb in g and a not in g:
                    g[a] = g[bb] / ra; changed = True
        missing = [bd.name for bd in self.bodies if bd.name not in g]
        if missing:
            raise ModelError(f"model {self.name!r}: bodies {missing} are not connected "
                             f"to the reference body {self.builder.reference!r}")
        self.ratio_expr = g

    def _equations(self):
        t, x, d, w = self._t, self._x, self._d, self._w
        n = len(self.free_bodies)
        phi, phid, theta, omega = {}, {}, {}, {}
        for bd in self.bodies:
            g = self.ratio_expr[bd.name]
            if bd.kinematic:
                phi[bd.name] = ca.SX(0.0); phid[bd.name] = ca.SX(0.0)
            else:
                i = self.free_bodies.index(bd.name)
                phi[bd.name] = x[i]; phid[bd.name] = x[n + i]
            theta[bd.name] = phi[bd.name] + g * w * t
            omega[bd.name] = phid[bd.name] + g * w
        torque = {bd.name: ca.SX(0.0) for bd in self.bodies}
        out = {}
        diss, param, energy, p_ext = [], [], [], []
        for s in self.shafts:
            tw = phi[s.a] - phi[s.b]  # = theta_a - theta_b (same kinematic ratio)
            T = s.stiffness * tw + s.cubic * tw ** 3 + s.damping * (phid[s.a] - phid[s.b])
            torque[s.a] -= T; torque[s.b] += T
            out[f"{s.name}_twist"] = phi[s.a] - phi[s.b]
            out[f"{s.name}_torque"] = T
            diss.append(s.damping * (phid[s.a] - phid[s.b]) ** 2)
            energy.append(0.5 * s.stiffness * tw ** 2 + 0.25 * s.cubic * tw ** 4)
        self.guard_info = []  # (mesh index, kind of guard) per guard entry
        guards, markers = [], []
        for j, m in enumerate(self.meshes):
            n_tooth, ph, ct, k_fix = d[ND * j], d[ND * j + 1], d[ND * j + 2], d[ND * j + 3]
            pitch = 2 * ca.pi / m.teeth
            pos = theta[m.a] / pitch - n_tooth  # mesh position in [0, 1)
            ks = ca.SX(0.0); start = ca.SX(0.0); end = ca.SX(0.0)
            for i, phs in enumerate(m.phases):
                lin = phs.k_start + (phs.k_end - phs.k_start) * (pos - phs.start) / (phs.end - phs.start)
                ks = ca.if_else(ph == i, lin, ks)
                start = ca.if_else(ph == i, phs.start, start)
                end = ca.if_else(ph == i, phs.end, end)
            ks = ca.if_else(k_fix > 0, k_fix, ks)
            # Eq. (2): dead zone of half-width b/2 around the gear error
            dr = m.r_a * phi[m.a] - m.r_b * phi[m.b] - m.error  # frame-free
            drdot = m.r_a * phid[m.a] - m.r_b * phid[m.b]
            defl = ca.if_else(ct > 0, dr - m.backlash / 2,
                              ca.if_else(ct < 0, dr + m.backlash / 2, 0.0))
            defl_dot = ca.if_else(ct == 0, 0.0, drdot)
            F = ks * defl + m.damping * defl_dot
            torque[m.a] -= m.r_a * F
            torque[m.b] += m.r_b * F
            out[f"{m.name}_force"] = F
            out[f"{m.name}_force_squared"] = F * F
            diss.append(m.damping * defl_dot ** 2)
            param.append((ks, defl))
            energy.append(0.5 * ks * defl ** 2)
            out[f"{m.name}_elastic_force"] = ks * defl
            out[f"{m.name}_stiffness"] = ks
            out[f"{m.name}_deflection"] = defl
            out[f"{m.name}_transmission_error"] = dr
            out[f"{m.name}_position"] = pos
            # guards: phase end (crossing up), phase start (crossing down),
            # drive-side flank (dr - b/2), back-side flank (dr + b/2)
            guards += [pos - end, pos - start, dr - m.backlash / 2, dr + m.backlash / 2]
            self.guard_info += [(j, "phase_end"), (j, "phase_start"),
                                (j, "flank_drive"), (j, "flank_back")]
            for mk in m.markers:
                markers.append((mk.kind, pos - mk.position, m.name))
        for tq in self.torques:
            T = tq.torque(omega[tq.body])
            torque[tq.body] += T
            out[f"{tq.name}_torque"] = T
            p_ext.append(T * omega[tq.body])
            if tq.outputs is not None:
                out.update(tq.outputs(omega[tq.body]))
        # equations of motion in the co-rotating frame (w_ref constant)
        acc = [torque[nm] / bd.inertia for nm, bd in
               ((bd.name, bd) for bd in self.bodies if not bd.kinematic)]
        self._ode = ca.vertcat(*[phid[nm] for nm in self.free_bodies], *acc)
        alpha = {bd.name: ca.SX(0.0) for bd in self.bodies}
        for i, nm in enumerate(self.free_bodies):
            alpha[nm] = acc[i]
        # energy balance: d(energy)/dt = power_external - power_dissipated
        # + power_parametric, the last from the time-varying mesh stiffness
        # (Eq. 1 has no torque from dk/dtheta, so k'(t) delta^2 / 2 is injected)
        out["power_external"] = sum(p_ext, ca.SX(0.0))
        out["power_dissipated"] = sum(diss, ca.SX(0.0))
        out["power_parametric"] = sum((0.5 * self.total_derivative(k) * dl ** 2 for k, dl in param),
                                      ca.SX(0.0))
        out["energy"] = sum(energy, ca.SX(0.0)) + sum(
            (0.5 * bd.inertia * omega[bd.name] ** 2 for bd in self.bodies if not bd.kinematic), ca.SX(0.0))
        for bd in self.bodies:
            out[f"theta_{bd.name}"] = theta[bd.name]
            out[f"omega_{bd.name}"] = omega[bd.name]
            out[f"alpha_{bd.name}"] = alpha[bd.name]
        self.sym = Symbols(t, x, self.builder.p, d, w, theta, omega, alpha, phi, phid,
                           dict(self.ratio_expr), {bd.name: bd.inertia for bd in self.bodies}, out)
        for name, fn in self.builder.extra_outputs.items():
            out[name] = fn(self.sym)
        self._guards = ca.vertcat(*guards) if guards else ca.SX(0, 1)
        self._markers = markers
        self.output_exprs = dict(out)

    def _fn(self, name, exprs):
        args = [self._t, self._x, self._p, self._d, self._w]
        return ca.Function(name, args, [exprs], ["t", "x", "p", "d", "w_ref"], ["out"])

    def total_derivative(self, e):
        """d e / d t along the flow (for guards and output events)."""
        return ca.jtimes(e, self._x, self._ode) + ca.jacobian(e, self._t)

    def _compile(self):
        self.f_ode = self._fn("ode", self._ode)
        self.f_jac = self._fn("jac_x", ca.jacobian(self._ode, self._x))
        self.output_names = list(self.output_exprs)
        self.f_out = self._fn("outputs", ca.vertcat(*self.output_exprs.values()))
        self.f_guard = self._fn("guards", ca.vertcat(self._guards, self.total_derivative(self._guards)))
        #: d(guards)/dx, for saltation matrices
        self.f_guard_jac = self._fn("guards_jac_x", ca.jacobian(self._guards, self._x))
        self.marker_kinds = [k for k, _, _ in self._markers]
        self.marker_exprs = [e for _, e, _ in self._markers]
        ratios = ca.vertcat(*[self.ratio_expr[bd.name] for bd in self.bodies])
        self.f_ratio = ca.Function("ratios", [self._p], [ratios])
        self.f_inertia = ca.Function("inertias", [self._p],
                                     [ca.vertcat(*[bd.inertia for bd in self.bodies])])

    # -- public helpers
    def default_params(self) -> ParameterSet:
        return ParameterSet(self.parameters)

    def params(self, **values) -> ParameterSet:
        return ParameterSet(self.parameters, values)

    def output_function(self, exprs: dict[str, ca.SX]) -> ca.Function:
        """Compile extra output expressions of the model's symbols."""
        return self._fn("extra", ca.vertcat(*exprs.values()))

    def value(self, expr, p: ParameterSet) -> float:
        """Numeric value of a parameter expression (e.g. a mesh's tooth number)."""
        return float(ca.evalf(ca.substitute(ca.SX(expr), self._p, ca.DM(p.vector()))))

    def mesh_frequency(self, p: ParameterSet, w_ref: float, mesh: int = 0) -> float:
        """Tooth-pass frequency (Hz) of a mesh at reference speed ``w_ref``."""
        m = self.meshes[mesh]
        return self.value(m.teeth, p) * self.ratios(p)[m.a] * w_ref / (2 * np.pi)

    def ratios(self, p: ParameterSet) -> dict[str, float]:
        v = np.array(self.f_ratio(p.vector())).ravel()
        return {bd.name: float(v[i]) for i, bd in enumerate(self.bodies)}

    def inertias(self, p: ParameterSet) -> dict[str, float]:
        v = np.array(self.f_inertia(p.vector())).ravel()
        return {bd.name: float(v[i]) for i, bd in enumerate(self.bodies)}

    def mode_name(self, d) -> str:
        parts = []
        for j, m in enumerate(self.meshes):
            parts.append(f"{m.name}:{m.phases[int(d[ND*j+1])].name}/"
                         f"{CONTACT_NAMES[int(d[ND*j+2])]}")
        return ",".join(parts) or "single-mode"

    def active_guards(self, d):
        """Guards of mode ``d``: list of ``(index, direction, kinds, new_d)``.

        ``direction`` is +1 for a crossing from - to +, -1 for + to -."""
        act = []
        for j, m in enumerate(self.meshes):
            n_t, ph, ct = int(d[ND * j]), int(d[ND * j + 1]), int(d[ND * j + 2])
            nph = len(m.phases)
            nd = list(d)
            if ph + 1 < nph:
                nd[ND * j + 1] = ph + 1
            else:
                nd[ND * j], nd[ND * j + 1] = n_t + 1, 0
            act.append((4 * j, +1, self._phase_kind(m, ph, +1), nd))
            nd = list(d)
            if ph > 0:
                nd[ND * j + 1] = ph - 1
            else:
                nd[ND * j], nd[ND * j + 1] = n_t - 1, nph - 1
            act.append((4 * j + 1, -1, self._phase_kind(m, ph, -1), nd))
            def with_contact(c):
                e = list(d); e[ND * j + 2] = c; return e
            if ct == DRIVE:
                act.append((4 * j + 2, -1, f"{m.name}:separation", with_contact(SEPARATED)))
            elif ct == SEPARATED:
                act.append((4 * j + 2, +1, f"{m.name}:contact", with_contact(DRIVE)))
                act.append((4 * j + 3, -1, f"{m.name}:back_contact", with_contact(BACK)))
            else:
                act.append((4 * j + 3, +1, f"{m.name}:back_separation", with_contact(SEPARATED)))
        return act

    @staticmethod
    def _phase_kind(m, ph, direction):
        names = [p.name for p in m.phases]
        if direction > 0:
            nxt = names[(ph + 1) % len(names)]
            cur = names[ph]
        else:
            nxt = names[(ph - 1) % len(names)]
            cur = names[ph]
        if nxt.startswith("ramp"):
            return "ramp_start"
        if cur.startswith("ramp"):
            return "ramp_end"
        return f"{cur}->{nxt}"

    def initial_mode(self, x0, p: ParameterSet, t0=0.0, w_ref=0.0):
        """The discrete state consistent with the continuous state ``x0``."""
        d = np.zeros(max(self.nd, 1))
        for j, m in enumerate(self.meshes):
            d[ND * j + 2] = DRIVE
        if not self.meshes:
            return d
        # tooth and phase from the mesh position; contact from the flank guards
        for _ in range(2):
            y = self.eval_outputs(t0, x0, p, d, w_ref)
            for j, m in enumerate(self.meshes):
                pos = y[f"{m.name}_position"]
                d[ND * j] += np.floor(pos)
                pos -= np.floor(pos)
                ends = [float(ca.DM(ca.evalf(ca.substitute(ph.end, self._p, ca.DM(p.vector())))))
                        for ph in m.phases]
                d[ND * j + 1] = int(np.searchsorted(ends, pos, side="right"))
                g = self.eval_guards(t0, x0, p, d, w_ref)[0]
                if g[4 * j + 2] > 0:
                    d[ND * j + 2] = DRIVE
                elif g[4 * j + 3] < 0:
                    d[ND * j + 2] = BACK
                else:
                    d[ND * j + 2] = SEPARATED
        return d

    def eval_outputs(self, t, x, p, d, w_ref) -> dict[str, float]:
        v = np.array(self.f_out(t, x, p.vector(), d, w_ref)).ravel()
        return dict(zip(self.output_names, v))

    def eval_guards(self, t, x, p, d, w_ref):
        v = np.array(self.f_guard(t, x, p.vector(), d, w_ref)).ravel()
        ng = v.size // 2
        return v[:ng], v[ng:]
