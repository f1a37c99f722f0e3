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

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from ..errors import ModelError, ParameterError
from ..util.fastcall import fast
from .params import ParameterSet
from . import train_period as _train_period
from .elements import ND, gear_tooth_counts
from .train_period import TrainPeriod, lcm_of_periods
from . import kinematics
from .kinematics import loop_mismatch, speed_ratios, tooth_ratios
from .calls import CompiledCalls
from .modes import ModeLogic

if TYPE_CHECKING:
    from .builder import ModelBuilder


def mesh_law(m, ph, n_tooth, pos):
    """The stiffness (N/m) of mesh ``m`` in phase ``ph`` of tooth cycle
    ``n_tooth`` at position ``pos`` (fraction of the pitch), and its gear
    error over the cycle with the error's derivative in ``pos``:
    ``(k, (e, de/dpos))``, SX.  The phases' laws (linear or a curve), plus
    the per-tooth terms of the mesh's :class:`ToothPattern` in the cycles
    they belong to."""
    q = ca.SX.sym("q")  # the position, differentiated for the error's rate
    ks, es = ca.SX(0.0), ca.SX(0.0)
    local = []
    for i, phs in enumerate(m.phases):
        sl = (q - phs.start) / (phs.end - phs.start)
        local.append(sl)
        if phs.curve is None:  # linear, written as it always was (the same round-off)
            k_i = phs.k_start + (phs.k_end - phs.k_start) * (q - phs.start) / (phs.end - phs.start)
        else:
            k_i = phs.curve(sl)
        ks = ca.if_else(ph == i, k_i, ks)
        if phs.error_curve is not None:
            es = ca.if_else(ph == i, phs.error_curve(sl), es)
    if m.pattern is not None and m.pattern.terms:
        P = float(m.pattern.period)
        cyc = n_tooth - P * ca.floor(n_tooth / P)
        for cycle, i, dk, de in m.pattern.terms:
            here = ca.logic_and(ph == i, cyc == cycle)
            if dk is not None:
                ks = ks + ca.if_else(here, dk(local[i]), 0.0)
            if de is not None:
                es = es + ca.if_else(here, de(local[i]), 0.0)
    des = ca.jacobian(es, q)
    out = ca.substitute([ks, es, des], [q], [pos])
    return out[0], (out[1], out[2])


#: relative mismatch of the speed ratios around a closed loop above which
#: the train cannot turn (round-off of the radii's products: ~1e-16)
LOOP_RATIO_TOL = 1e-9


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


def check_call(model, p, what: str) -> None:
    """Refuse, before any work, a ``model`` that is not a built model or a
    ``p`` that is not its parameter set (``what`` names the function)."""
    if not isinstance(model, HybridModel):
        raise ParameterError(f"{what}: model must be a built model (mgtool.load_model(NAME) or a "
                             f"ModelBuilder's build()), got {type(model).__name__} {model!r:.60}")
    model._param_vector(p)


class HybridModel(CompiledCalls, ModeLogic):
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
        self._p_sym = b._p
        self._stage_senses()
        self._ratios()
        free = [bd for bd in self.bodies if not (bd.kinematic or bd.fixed)]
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
        self._orient_meshes()
        self._equations()
        self._compile()

    # -- kinematics
    def _ratios(self):
        # every body's speed ratio (mgtool.model.kinematics); a closed loop (two
        # paths between two bodies: a split torque path, an idler's two meshes
        # into one shaft line) and a planetary stage's Willis equation must give
        # every body one speed: each condition's relative residual is checked per
        # parameter set (check_params): a shaft twist is phi_a - phi_b, so a
        # mismatch would wind it up without limit and be silently dropped
        g = speed_ratios(self)
        self.ratio_expr = g
        self._loop_names, self._loop_ends, self._loop_expr = loop_mismatch(self, g)

    def _stage_senses(self):
        """Every body's angle counts in its own sense: a shaft keeps it, an
        external mesh reverses it (``r_a phi_a - r_b phi_b``), while a
        planetary stage's equations count all its members in one sense.
        Where a member reaches the rest of the train with the other sense
        than the stage's sun (a ring driven through an external pair: a power
        split), its terms in the stage's meshes change sign."""
        stage_meshes = [m for m in self.meshes if m.stage]
        if not stage_meshes:
            return
        from dataclasses import replace
        sense = kinematics.body_senses(self)
        for name, st in self.builder.stages.items():
            ref = next((sense[x] for x in (st.sun, st.carrier, st.ring) if x in sense), 1)
            flip = {x for x in (st.sun, st.ring, st.carrier) if sense.get(x, ref) != ref}
            if not flip:
                continue
            for j, m in enumerate(self.meshes):
                if m.stage != name:
                    continue
                self.meshes[j] = replace(
                    m, deflection=tuple((b, -c if b in flip else c) for b, c in m.deflection),
                    angle=tuple((b, -w if b in flip else w) for b, w in m.angle),
                    tooth_terms=tuple((b, -z if b in flip else z) for b, z in m.tooth_terms))

    def _orient_meshes(self):
        """A stage mesh counts its cycles forwards in operation: where its
        angle (the sun's or ring's relative to the carrier) turns backwards
        at the default parameters, its weights and offset change sign."""
        if not any(m.stage for m in self.meshes):
            return
        from dataclasses import replace
        pv = ParameterSet(self.parameters).vector()
        g = dict(zip(self.ratio_expr, [float(v) for v in ca.evalf(ca.substitute(
            ca.vertcat(*self.ratio_expr.values()), self._p, ca.DM(pv))).full().ravel()]))
        for j, m in enumerate(self.meshes):
            if not m.stage:
                continue
            rate = sum(float(w) * g[b] for b, w in m.angle_terms())
            if rate == 0.0:
                raise ModelError(f"model {self.name!r}: mesh {m.name!r} of stage {m.stage!r} does not turn "
                                 f"(its members are at rest relative to the carrier)")
            if rate < 0:
                self.meshes[j] = replace(m, angle=tuple((b, -w) for b, w in m.angle_terms()),
                                         angle_offset=-m.angle_offset)

    def _equations(self):
        t, x, d, w = self._t, self._x, self._d, self._w
        n = len(self.free_bodies)
        phi, phid, theta, omega = {}, {}, {}, {}
        for bd in self.bodies:
            g = self.ratio_expr[bd.name]
            if bd.kinematic or bd.fixed:
                phi[bd.name] = ca.SX(0.0); phid[bd.name] = ca.SX(0.0)
            else:
                i = self.free_bodies.index(bd.name)
                phi[bd.name] = x[i]; phid[bd.name] = x[n + i]
            theta[bd.name] = phi[bd.name] + g * w * t
            omega[bd.name] = phid[bd.name] + g * w
        torque = {bd.name: ca.SX(0.0) for bd in self.bodies}
        out = {}
        diss, param, energy, p_ext, excite = [], [], [], [], []
        self._mesh_errors = []  # the gear error of every mesh (SX of t, x, d, p)
        self._mesh_angles = []  # the angle whose tooth passes are each mesh's cycles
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
            angle = sum((w_k * theta[b_k] for b_k, w_k in m.angle_terms()), ca.SX(m.angle_offset))
            angle_rate = sum((w_k * omega[b_k] for b_k, w_k in m.angle_terms()), ca.SX(0.0))
            self._mesh_angles.append(angle)
            pos = angle / pitch - n_tooth  # mesh position in [0, 1)
            ks, err_q = mesh_law(m, ph, n_tooth, pos)
            start = ca.SX(0.0); end = ca.SX(0.0)
            for i, phs in enumerate(m.phases):
                start = ca.if_else(ph == i, phs.start, start)
                end = ca.if_else(ph == i, phs.end, end)
            ks = ca.if_else(k_fix > 0, k_fix, ks)
            # the gear error: constant, or a law over the mesh cycle (a static
            # transmission error), whose rate enters the damper: F = k delta
            # + c d(delta)/dt with delta = r_a theta_a - r_b theta_b - e -+ b/2
            err, err_rate = err_q
            err = m.error + err
            err_rate = err_rate * angle_rate / pitch
            self._mesh_errors.append(err)
            # Eq. (2): dead zone of half-width b/2 around the gear error
            terms = m.deflection_terms()
            if m.deflection:
                dr = sum((c * phi[b_k] for b_k, c in terms), ca.SX(0.0)) - err  # frame-free
                drdot = sum((c * phid[b_k] for b_k, c in terms), ca.SX(0.0)) - err_rate
            else:  # an external pair, written as it always was
                dr = m.r_a * phi[m.a] - m.r_b * phi[m.b] - err
                drdot = m.r_a * phid[m.a] - m.r_b * phid[m.b] - err_rate
            defl = ca.if_else(ct > 0, dr - m.backlash / 2,
                              ca.if_else(ct < 0, dr + m.backlash / 2, 0.0))
            defl_dot = ca.if_else(ct == 0, 0.0, drdot)
            F = ks * defl + m.damping * defl_dot
            if m.deflection:  # each body of the deflection takes -c_k F
                for b_k, c in terms:
                    torque[b_k] -= c * F
            else:
                torque[m.a] -= m.r_a * F
                torque[m.b] += m.r_b * F
            out[f"{m.name}_force"] = F
            out[f"{m.name}_force_squared"] = F * F
            diss.append(m.damping * defl_dot ** 2)
            param.append((ks, defl))
            excite.append(-ca.if_else(ct == 0, 0.0, F) * err_rate)
            energy.append(0.5 * ks * defl ** 2)
            out[f"{m.name}_elastic_force"] = ks * defl
            out[f"{m.name}_stiffness"] = ks
            out[f"{m.name}_deflection"] = defl
            out[f"{m.name}_transmission_error"] = dr
            out[f"{m.name}_position"] = pos
            out[f"{m.name}_angle"] = angle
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
        # a speed-prescribed body is held by the torque that cancels the
        # others on it (its acceleration is zero); that torque does work
        p_con = ca.SX(0.0)
        for bd in self.bodies:
            if bd.kinematic or bd.fixed:  # a held body's reaction (it does no work)
                T_c = -torque[bd.name]
                out[f"{bd.name}_constraint_torque"] = T_c
                p_con += T_c * omega[bd.name]
        # equations of motion in the co-rotating frame (w_ref constant)
        acc = [torque[nm] / bd.inertia for nm, bd in
               ((bd.name, bd) for bd in self.bodies if not (bd.kinematic or bd.fixed))]
        self._ode = ca.vertcat(*[phid[nm] for nm in self.free_bodies], *acc)
        alpha = {bd.name: ca.SX(0.0) for bd in self.bodies}
        for i, nm in enumerate(self.free_bodies):
            alpha[nm] = acc[i]
        # energy balance: d(energy)/dt = power_external - power_dissipated
        # + power_parametric, the last from the time-varying mesh stiffness
        # (Eq. 1 has no torque from dk/dtheta, so k'(t) delta^2 / 2 is injected)
        # and from a gear error that varies over the cycle (-F de/dt)
        # power_external: the torque laws plus the constraint torque of a
        # speed-prescribed body (power_applied + power_constraint)
        out["power_applied"] = sum(p_ext, ca.SX(0.0))
        out["power_constraint"] = p_con
        out["power_external"] = out["power_applied"] + p_con
        out["power_dissipated"] = sum(diss, ca.SX(0.0))
        out["power_parametric"] = sum((0.5 * self.total_derivative(k) * dl ** 2 for k, dl in param),
                                      ca.SX(0.0)) + sum(excite, ca.SX(0.0))
        out["energy"] = sum(energy, ca.SX(0.0)) + sum(
            (0.5 * bd.inertia * omega[bd.name] ** 2 for bd in self.bodies if not (bd.kinematic or bd.fixed)), ca.SX(0.0))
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
        return ca.Function(name, args, [ca.cse(exprs)], ["t", "x", "p", "d", "w_ref"], ["out"])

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
        self._checks = tuple(self.builder.checks)
        self.f_checks = ca.Function("checks", [self._p], [ca.vertcat(*[c.expr for c in self._checks])
                                                           if self._checks else ca.SX(0, 1)])
        gear = [e for m in self.meshes
                for e in (m.r_a, m.r_b, m.teeth, ca.SX(-1.0) if m.teeth_b is None else m.teeth_b)]
        self.f_gear = ca.Function("gear_data", [self._p], [ca.vertcat(*gear) if gear else ca.SX(0, 1)])
        self.f_loops = ca.Function("loop_ratio_mismatch", [self._p], [self._loop_expr])

    # -- public helpers
    def default_params(self) -> ParameterSet:
        """The default parameter set, checked with :meth:`check_params`."""
        p = ParameterSet(self.parameters)
        self.check_params(p)
        return p

    def params(self, values=None, /, **changes) -> ParameterSet:
        """A parameter set from the defaults, ``values`` and ``changes`` on top.

        ``values`` is a mapping name -> value (SI numbers or quantity
        strings) or a :class:`ParameterSet` of this model, checked as by
        :func:`mgtool.model.param_input.as_params` (unknown names, ranges, constraints,
        a set made for another model; a name no equation uses warns);
        ``changes`` are keyword values.  Checked with :meth:`check_params`.
        """
        if values is None:
            p = ParameterSet(self.parameters, changes)
        else:
            from .param_input import as_params
            p = as_params(self, values, **changes)
        self.check_params(p)
        return p

    def _param_vector(self, p: ParameterSet) -> np.ndarray:
        if not isinstance(p, ParameterSet):
            raise ParameterError(f"model {self.name!r}: parameters must be a ParameterSet "
                                 f"(model.params(...)), got {type(p).__name__}")
        v = np.asarray(p.vector(), float)
        if v.size != len(self.parameters) or list(p) != [s.name for s in self.parameters]:
            raise ParameterError(f"model {self.name!r}: the parameter set holds {sorted(p)}, "
                                 f"not this model's parameters; use model.params(...)")
        return v

    def check_params(self, p: ParameterSet) -> None:
        """Check the element values that depend on parameters.

        Literal values are checked when the model is built; this checks the
        others for the values in ``p``: inertias, stiffness, damping,
        backlash and the stiffness laws' arguments (e.g. ``1 < epsilon <
        2 - 2 ramp``), and the gear data of every mesh (whole tooth counts
        >= 1, base-radius ratio = tooth ratio, see :func:`gear_tooth_counts`).
        Called by :meth:`train_period`, :meth:`default_params`,
        :meth:`params` and the modal analysis.

        Raises
        ------
        ModelError
            Naming the element, the value and the allowed range.
        ParameterError
            ``p`` is not a parameter set of this model.
        """
        pv = self._param_vector(p)
        if self._checks:
            vals = fast(self.f_checks, self)(pv).ravel()
            for c, v in zip(self._checks, vals):
                c.test(float(v), self.name)
        loops = np.array(fast(self.f_loops, self)(pv)).ravel()
        bad = np.flatnonzero(~(np.abs(loops) <= LOOP_RATIO_TOL))
        if bad.size:
            j = int(bad[np.argmax(np.abs(np.nan_to_num(loops[bad], nan=np.inf)))])
            a, b = self._loop_ends[j]
            g = self.ratios(p)
            raise ModelError(
                f"model {self.name!r}: the speed ratios around a closed loop disagree at "
                f"{self._loop_names[j]} ({a!r} to {b!r}): by the other path {b!r} turns at {g[b]:.12g} "
                f"times the reference speed, by this element at {g[b] * (1.0 - loops[j]):.12g} (relative "
                f"mismatch {loops[j]:.3g}); every path between two bodies must give the same ratio (tooth "
                f"counts / base radii), else the train cannot turn")
        self.tooth_counts(p)

    def tooth_counts(self, p: ParameterSet, check: bool = True) -> list[tuple]:
        """Tooth counts ``(z_a, z_b)`` of every mesh (ints), see :func:`gear_tooth_counts`.

        With ``check=False`` nothing is raised: the counts are the values as
        given (floats, ``z_b = teeth * r_b / r_a`` when not given)."""
        g = fast(self.f_gear, self)(self._param_vector(p)).ravel().reshape(-1, 4) if self.meshes else []
        out = []
        for m, (r_a, r_b, z_a, z_b) in zip(self.meshes, g):
            z_b = None if m.teeth_b is None else float(z_b)
            if check:
                out.append(gear_tooth_counts(m.name, float(r_a), float(r_b), float(z_a), z_b, self.name))
            else:
                out.append((float(z_a), float(z_a * r_b / r_a) if z_b is None else z_b))
        return out

    def tooth_ratios(self, p: ParameterSet) -> dict[str, Fraction]:
        """Kinematic ratio of every body from the tooth counts (exact
        ``Fraction``; 1 for the reference body): the counterpart of
        :meth:`ratios`, which follows the base radii."""
        return tooth_ratios(self, self.tooth_counts(p))

    def train_period(self, p: ParameterSet, w_ref: float, section_mesh: int = 0,
                     check: bool = True) -> TrainPeriod:
        """The fundamental period of the whole train, exact from the tooth counts.

        Every mesh ``j`` makes ``q_j = z_j g_j`` tooth passes per revolution
        of the reference body (``z_j`` the teeth of its driving gear, ``g_j``
        that gear's kinematic ratio from the tooth counts, a fraction).  The
        motion of the train repeats after ``R`` reference revolutions, the
        least ``R`` for which every ``R q_j`` is whole (the least common
        multiple of the mesh periods, :func:`lcm_of_periods`); for a mesh
        whose law varies from tooth to tooth (a :class:`ToothPattern` of
        period ``P_j`` cycles: a faulty tooth, pitch errors), every
        ``R q_j / P_j``: one pair of 17:41 teeth with a fault on both gears
        repeats after 697 cycles, its hunting period.  Example:
        20:30 then 23:46 gives 30 cycles of mesh 1 = 23 cycles of mesh 2 =
        one revolution of the intermediate shaft.  A single mesh gives 1
        cycle.

        Parameters
        ----------
        p : ParameterSet
            Parameter values; checked first (:meth:`check_params`) unless
            ``check=False``.
        w_ref : float
            Reference speed (rad/s), nonzero (the operating speed).
        section_mesh : int
            Mesh whose tooth passes are the Poincare section (default the
            first, as :meth:`mgtool.solve.simulate.Simulator.run` counts sections).
        check : bool
            ``False`` skips the checks: tooth counts that are not whole then
            give ``rational=False`` (one cycle of the section mesh).

        Returns
        -------
        TrainPeriod
            ``too_long`` (and a note with the numbers) when the fastest mesh
            makes more than :data:`LONG_TRAIN_CYCLES` cycles per period.

        Raises
        ------
        ModelError
            No mesh, bad gear data (with ``check``).
        ParameterError
            ``w_ref`` not a finite nonzero speed, ``section_mesh`` out of range.
        """
        if not self.meshes:
            raise ModelError(f"model {self.name!r} has no gear mesh: no train period")
        if not (isinstance(section_mesh, (int, np.integer)) and 0 <= section_mesh < len(self.meshes)):
            raise ParameterError(f"section_mesh = {section_mesh!r} must be a mesh index "
                                 f"0..{len(self.meshes) - 1} of model {self.name!r}")
        w_ref = float(w_ref)
        if not (math.isfinite(w_ref) and w_ref != 0):
            raise ParameterError(f"w_ref = {w_ref:g} rad/s must be a finite, nonzero speed")
        if check:
            self.check_params(p)
        names = [m.name for m in self.meshes]
        f = [abs(self.mesh_frequency(p, w_ref, j)) for j in range(len(self.meshes))]
        sec = names[section_mesh]
        try:
            z = self.tooth_counts(p)
        except ModelError:
            if check:
                raise
            z = None
        if z is None:
            z = self.tooth_counts(p, check=False)
            cyc = {n: f[j] / f[section_mesh] for j, n in enumerate(names)}
            r_rad = self.ratios(p)
            t_sec = 1.0 / f[section_mesh]
            revs = {b: abs(g * w_ref) * t_sec / (2 * math.pi) for b, g in r_rad.items()}
            note = f"tooth counts {z} are not whole numbers in tooth ratio: the train has no common period"
            return TrainPeriod(cyc, t_sec, section_mesh, 1, revs, rational=False, note=note)
        g = self.tooth_ratios(p)
        q = [Fraction(z[j][0]) * abs(sum((Fraction(w_k) * g[b_k] for b_k, w_k in m.angle_terms()), Fraction(0)))
             for j, m in enumerate(self.meshes)]
        # a mesh whose law differs from tooth to tooth repeats only after its
        # pattern's period (a gear pair's hunting period): R q_j / P_j whole
        per = [m.pattern.period if m.pattern is not None else 1 for m in self.meshes]
        R = lcm_of_periods([qj / P for qj, P in zip(q, per)])
        cycles = {n: int(R * q[j]) for j, n in enumerate(names)}
        n_sec = cycles[sec]
        seconds = n_sec / f[section_mesh]
        drift = max(abs(cycles[n] - seconds * f[j]) for j, n in enumerate(names))
        revs = {b: R * abs(gb) for b, gb in g.items()}
        fastest = max(names, key=lambda n: cycles[n])
        too_long = cycles[fastest] > _train_period.LONG_TRAIN_CYCLES
        notes = []
        if too_long:
            notes.append(f"the train period is {cycles[fastest]} cycles of mesh {fastest!r} "
                         f"({seconds:.6g} s), more than {_train_period.LONG_TRAIN_CYCLES} (on the command line "
                         f"--max-train-cycles {cycles[fastest]} runs it: each Newton map integrates one "
                         f"period)")
        if drift > 1e-9:
            notes.append(f"the base radii are in tooth ratio only to {drift:.3g} cycles per "
                         f"period: the motion is not exactly periodic over {seconds:.6g} s")
        return TrainPeriod(cycles, seconds, section_mesh, n_sec, revs, True, too_long,
                           float(drift), "; ".join(notes))

    def phase_table(self, p: ParameterSet):
        """Numeric tooth count and phases of every mesh: ``[(teeth, [(start,
        end, k_start, k_end), ...]), ...]`` (one compiled call, compiled once)."""
        f = self.__dict__.get("_phase_table_fn")
        if f is None:
            ex = []
            for m in self.meshes:
                ex.append(ca.SX(m.teeth))
                for ph in m.phases:
                    ex += [ca.SX(ph.start), ca.SX(ph.end), ca.SX(ph.k_start), ca.SX(ph.k_end)]
            f = self.__dict__["_phase_table_fn"] = ca.Function("phase_table", [self._p],
                                                               [ca.vertcat(*ex) if ex else ca.SX(0, 1)])
        v = fast(f, self)(p.vector()).ravel()
        out, i = [], 0
        for m in self.meshes:
            n = len(m.phases)
            out.append((v[i], v[i + 1:i + 1 + 4 * n].reshape(n, 4)))
            i += 1 + 4 * n
        return out

    def mesh_frequency(self, p: ParameterSet, w_ref: float, mesh: int = 0) -> float:
        """Tooth-pass frequency (Hz) of a mesh at reference speed ``w_ref``."""
        m = self.meshes[mesh]
        g = self.ratios(p)
        return self.value(m.teeth, p) * sum(w_k * g[b_k] for b_k, w_k in m.angle_terms()) * w_ref / (2 * np.pi)

    def ratios(self, p: ParameterSet) -> dict[str, float]:
        v = fast(self.f_ratio, self)(p.vector()).ravel()
        return {bd.name: float(v[i]) for i, bd in enumerate(self.bodies)}

    def inertias(self, p: ParameterSet) -> dict[str, float]:
        v = fast(self.f_inertia, self)(p.vector()).ravel()
        return {bd.name: float(v[i]) for i, bd in enumerate(self.bodies)}

    def far_parameters(self, p: ParameterSet, factor: float = 1e6) -> str:
        """The parameters of ``p`` more than ``factor`` away from their
        defaults (for the message of a computation that overflowed), as
        ``"NAME = VALUE UNIT (default D)"``, or ``""``."""
        out = []
        for spec in self.parameters:
            v, d0 = p[spec.name], spec.default
            if d0 and v and not (abs(d0) / factor <= abs(v) <= abs(d0) * factor):
                out.append(f"{spec.name} = {v:g} {spec.unit} (default {d0:g})")
        return ", ".join(out)





