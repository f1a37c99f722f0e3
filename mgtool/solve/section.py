"""The Poincare section of the steady state and its map.

A state on the section (the start of a cycle of the section mesh, every
``section_cycles`` of its cycles) in frame-free coordinates
(:class:`SectionCoordinates`: the twists of the free bodies relative to the
section mesh's driving body, and the absolute speeds); the *mode-free*
section map (:class:`SectionMap`: the discrete state computed inside the
right-hand side, integrated with the driving body's angle as the independent
variable from one section to the next in one CVODES call); and the map's
Jacobian from the linearised phases (:func:`linearised_jacobian`: the
product of ``expm(A_k tau_k)`` over the stiffness phases, the ramps' first-
order term, the saltations of every mode change).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..util.fastcall import fast
from ..errors import ModelError, SolverError
from ..model.elements import DRIVE, BACK, SEPARATED, ND
from ..model.params import ParameterSet
from .simulate import Simulator
from .options import SolverOptions
from .expm import _expm_batch, _ramp_terms


# ------------------------------------------------------------------ coordinates
def _shape(model, ratios, x):
    """Frame-free coordinates (twists relative to the reference body, and
    rates) of a state ``x`` of shape ``(nx,)`` or ``(nt, nx)``."""
    x = np.asarray(x, float)
    n = model.nx // 2
    free = model.free_bodies
    ref = model.builder.reference
    q = x[..., :n]
    if ref in free:
        g = np.array([ratios[nm] for nm in free])
        q = q - g * x[..., free.index(ref), None]
    return np.concatenate([q, x[..., n:]], axis=-1)


@dataclass(frozen=True)
class SectionState:
    """A state at a Poincare section, free of the frame: twists relative to
    the first mesh's driving body (its angle set to 0) and absolute speeds;
    with the Newton Jacobian of the section map there when it came from a
    steady state (a warm start then reuses both)."""
    twist: np.ndarray
    speed: np.ndarray
    jacobian: np.ndarray | None = field(default=None, repr=False, compare=False)

    @classmethod
    def from_state(cls, model, ratios, x, w_ref):
        n = model.nx // 2
        free = model.free_bodies
        g = np.array([ratios[nm] for nm in free])
        anchor = model.meshes[0].a
        q = x[:n] - (g / ratios[anchor]) * x[free.index(anchor)] if anchor in free else x[:n]
        return cls(np.array(q), x[n:] + g * w_ref)

    def state(self, model, ratios, w_ref):
        g = np.array([ratios[nm] for nm in model.free_bodies])
        return np.r_[self.twist, self.speed - g * w_ref]


class SectionCoordinates:
    """Frame-free section coordinates ``y`` of one model and parameter set.

    ``y`` holds the twists relative to the driving body of the first mesh
    (that body's own entry dropped when it is free: it is 0 on the section)
    and the absolute speeds (rad, rad/s).  ``to_state`` gives the co-rotating
    state at ``t = 0`` with the driving body at angle 0; ``to_section`` maps a
    state on any later section back."""

    def __init__(self, model, p: ParameterSet):
        self.model = model
        nx = model.nx
        self.n = n = nx // 2
        free = model.free_bodies
        self.anchor = section_anchor(model)
        # a speed-prescribed body makes the flow non-autonomous: the section
        # is then at whole train periods of time and every coordinate counts
        self.autonomous = self.anchor in free and model.builder.reference_speed is None
        g = model.ratios(p)
        self.ratios = g
        self.gv = gv = np.array([g[nm] for nm in free])
        self.keep = [i for i in range(nx) if not (self.autonomous and i == free.index(self.anchor))]
        R = np.eye(nx)
        if self.autonomous:
            a = free.index(self.anchor)
            R[:n, a] -= gv / g[self.anchor]
        self.E = np.eye(nx)[:, self.keep]
        self.R = R[self.keep, :]
        self.names = tuple(f"twist_{free[i]}" if i < n else f"omega_{free[i - n]}" for i in self.keep)

    def to_state(self, y, w):
        return self.E @ np.asarray(y, float) - np.r_[np.zeros(self.n), self.gv * w]

    def to_section(self, x, w):
        return self.R @ np.asarray(x, float) + (np.r_[np.zeros(self.n), self.gv * w])[self.keep]

    def section_state(self, y, w) -> SectionState:
        return SectionState.from_state(self.model, self.ratios, self.to_state(y, w), w)

    def floor(self, options: SolverOptions):
        """Smallest scale of each coordinate (1e-3 of the state scales)."""
        return np.array([options.angle_scale * 1e-3 if i < self.n else options.rate_scale * 1e-3
                         for i in self.keep])


def section_anchor(model) -> str:
    """The body whose angle counts the first mesh's cycles (the section).

    Raises
    ------
    ModelError
        The first mesh counts a relative angle (a sun-planet mesh of a stage
        without a held carrier or sun): the section needs one body's angle."""
    m = model.meshes[0]
    terms = m.angle_terms()
    if len(terms) != 1 or float(terms[0][1]) != 1.0 or m.angle_offset != 0.0:
        raise ModelError(f"model {model.name!r}: the first mesh {m.name!r} counts its cycles on the angle "
                         f"{' + '.join(f'{float(w):g} theta_{b}' for b, w in terms)}, not on one body's: the steady "
                         f"state's section needs a first mesh whose cycles one body's angle counts (declare an "
                         f"external mesh first, or hold the ring, carrier or sun of the stage)")
    return terms[0][0]


# ------------------------------------------------------------------ mode-free map
def mode_from_state(model):
    """Symbolic discrete state ``d(t, x)`` of the model: for each mesh the
    tooth index, the stiffness phase and the contact state that the state
    itself implies (Eq. 2 and Eq. 3 are functions of the state)."""
    teeth_phase = []
    for m, angle in zip(model.meshes, model._mesh_angles):
        u = angle / (2 * ca.pi / m.teeth)
        n_tooth = ca.floor(u)
        pos = u - n_tooth
        phase = ca.SX(0.0)
        for ph in m.phases[:-1]:
            phase = phase + (pos >= ph.end)
        teeth_phase.append((n_tooth, phase))
    if not teeth_phase:
        return ca.SX(0, 1)
    # the gear error of each mesh in the tooth cycle and phase the state implies
    # (it may vary over the cycle and from tooth to tooth; the contact does not enter it)
    d_tp = ca.vertcat(*[e for n_tooth, phase in teeth_phase for e in (n_tooth, phase, 0.0, 0.0)])
    errors = ca.substitute(model._mesh_errors, [model._d], [d_tp]) if model._mesh_errors else []
    d = []
    for j, m in enumerate(model.meshes):
        dr = sum((c * model.sym.phi[b] for b, c in m.deflection_terms()), ca.SX(0.0)) - errors[j]
        contact = ca.if_else(dr > m.backlash / 2, DRIVE, ca.if_else(dr < -m.backlash / 2, BACK, SEPARATED))
        d += [teeth_phase[j][0], teeth_phase[j][1], contact, ca.SX(0.0)]
    return ca.vertcat(*d)


#: the most CVODES steps of the section map in one sample interval (1/64 of a
#: mesh cycle): a normal one takes ~60 on the paper model
MAP_MAX_STEPS = 20000


class SectionMap:
    """The mode-free flow from one section to the next in one CVODES call.

    The independent variable is the angle ``s`` of the first mesh's driving
    body (rad; its speed stays positive in any running drive): the section
    after ``cycles`` mesh cycles is then the fixed end ``s = cycles * pitch``.
    When that body is free its co-rotating angle is replaced by the time
    ``t`` as a state; when it is speed-prescribed, ``t`` is appended.
    ``samples`` states per cycle are returned too (for the scales of the
    convergence test).
    """

    def __init__(self, model, options: SolverOptions, cycles: int = 1, samples: int = 64):
        self.model, self.opts, self.cycles = model, options, int(cycles)
        nx, n = model.nx, model.nx // 2
        free = model.free_bodies
        kin = model.builder.reference_speed is not None
        # the independent variable: the angle of the first mesh's driving body,
        # or of the speed-prescribed body (then s is the time times its speed)
        a = model.builder.reference if kin else model.meshes[0].a
        self.angle_body = a
        self.free_anchor = a in free
        self.ia = free.index(a) if self.free_anchor else nx
        scale = np.r_[np.full(n, options.angle_scale), np.full(n, options.rate_scale)]
        s = ca.SX.sym("s")
        tscale = ca.SX.sym("tscale")  # time unit of the t state (s): one mesh period
        nz = nx if self.free_anchor else nx + 1
        z = ca.SX.sym("z", nz)
        ga = model.ratio_expr[a]
        w = model._w
        ia = self.ia
        if self.free_anchor:
            zs = z * ca.DM(np.r_[scale[:ia], 1.0, scale[ia + 1:]])
            t = zs[ia] * tscale
            x = ca.vertcat(zs[:ia], s - ga * w * t, zs[ia + 1:])
        else:
            x = z[:nx] * ca.DM(scale)
            t = z[nx] * tscale
        f = model.f_ode(t, x, model._p, ca.substitute(mode_from_state(model), ca.vertcat(model._t, model._x),
                                                       ca.vertcat(t, x)), w)
        omega_a = model.sym.omega[a]
        omega_a = ca.substitute(omega_a, ca.vertcat(model._t, model._x), ca.vertcat(t, x))
        if self.free_anchor:
            dz = ca.vertcat(f[:ia] / scale[:ia], 1.0 / tscale, f[ia + 1:] / scale[ia + 1:]) / omega_a
        else:
            dz = ca.vertcat(f / ca.DM(scale), 1.0 / tscale) / omega_a
        self.scale = scale
        # the mode-free flow's Jacobian (co-rotating frame), for the Newton matrix
        fx = model.f_ode(model._t, model._x, model._p, mode_from_state(model), w)
        self.f_jac = ca.Function("jac_mode_free", [model._t, model._x, model._p, w],
                                 [ca.cse(ca.jacobian(fx, model._x))])
        self.f_mode = ca.Function("mode_free_d", [model._t, model._x, model._p, w], [mode_from_state(model)])
        pp = ca.vertcat(model._p, w, tscale, ca.SX.sym("span"))
        span = pp[-1]
        # s runs over [0, span] as span * sigma, sigma in [0, 1]
        sigma = ca.SX.sym("sigma")
        dz_sig = ca.substitute(dz, s, span * sigma) * span
        N = max(int(samples) * self.cycles, 2)
        self.grid = np.linspace(0.0, 1.0, N + 1)
        self._dae = {"x": z, "p": pp, "t": sigma, "ode": ca.cse(dz_sig)}
        self._Fs = {}
        self._F = self._integrator(options.rtol)
        self.calls = 0
        self.steps = 0

    def _integrator(self, rtol):
        """The map's integrator at relative tolerance ``rtol`` (and the
        options' ``atol`` scaled alike), compiled once per tolerance.  A step
        never spans more than one sample interval: at a loose tolerance the
        error test could otherwise step over the mesh's kinks unseen.  At
        most ``MAP_MAX_STEPS`` steps per sample interval (~60 on the paper
        model): a Newton iterate far from the orbit can chatter on a flank
        (the mode-free flow switching at every step) and is better refused
        (the line search then halves the step) than integrated for seconds;
        SUNDIALS' own warnings are off (the failure is handled, not shown)."""
        if rtol not in self._Fs:
            o = self.opts
            iopts = {"abstol": o.atol * rtol / o.rtol, "reltol": rtol, "max_num_steps": MAP_MAX_STEPS,
                     "max_step_size": 1.0 / (len(self.grid) - 1), "disable_internal_warnings": True}
            self._Fs[rtol] = ca.integrator("section_map", o.method, self._dae, 0.0, list(self.grid[1:]), iopts)
        return self._Fs[rtol]

    def __call__(self, p: ParameterSet, w: float, coords: SectionCoordinates, y, rtol=None):
        """``(P(y), T, X)``: the next section's coordinates, the time taken (s)
        and the states at the samples (rows; co-rotating frame).  ``rtol``: a
        looser tolerance for an early Newton iterate (default the options')."""
        m = self.model
        g = coords.ratios
        # one cycle of the first mesh: its driving body turns one pitch, the
        # angle body turns that times the ratio of their speeds
        pitch = 2 * math.pi / m.phase_table(p)[0][0] * g[self.angle_body] / g[m.meshes[0].a]
        ga = g[self.angle_body]
        tscale = pitch / abs(ga * w)
        x0 = coords.to_state(y, w)
        z0 = x0 / self.scale
        if self.free_anchor:
            z0[self.ia] = 0.0
        else:
            z0 = np.concatenate((z0, (0.0,)))
        span = self.cycles * pitch
        self.calls += 1
        try:
            F = fast(self._F if rtol is None or rtol <= self.opts.rtol else self._integrator(rtol), self)
            r = F.call(x0=z0, p=np.concatenate((p.vector(), (w, tscale, span))))
        except RuntimeError as e:
            raise SolverError(f"{self.opts.method.upper()} failed on the mode-free section map "
                              f"({str(e).splitlines()[-1][:160]})", t=0.0, mode="mode-free",
                              state=x0) from e
        self.steps += int(F.stats().get("nsteps", 0))
        Z = np.column_stack([z0, r["xf"]]).T
        nx = m.nx
        if self.free_anchor:
            T = Z[:, self.ia] * tscale
            X = Z * self.scale
            X[:, self.ia] = self.grid * span - ga * w * T
        else:
            T = Z[:, nx] * tscale
            X = Z[:, :nx] * self.scale
        self.last = (T, X)
        return coords.to_section(X[-1], w), float(T[-1]), X

    def _modes(self, p, w):
        """The discrete state (from the state) at the last orbit's samples, ``(nd, N)``."""
        T, X = self.last
        if getattr(self, "_modes_of", None) is not self.last:
            self._D = self.model.eval_mapped(self.f_mode, T, X.T, p.vector(), w)
            self._modes_of = self.last
        return self._D

    def changes_contact(self, p, w) -> bool:
        """Whether a mesh changes contact along the last evaluated orbit."""
        D = self._modes(p, w)
        return bool(np.any(D[2::ND, 1:] != D[2::ND, :-1]))

    def jacobian(self, p: ParameterSet, w: float, coords: SectionCoordinates) -> np.ndarray:
        """Jacobian of the map from the linearised flow along the last
        evaluated orbit.

        The orbit's sample intervals are cut where the mode changes (tooth,
        stiffness phase or contact of one mesh, from the state) at the
        crossing of that change's guard (interpolated between the samples),
        and the saltation matrix ``I + (f+ - f-) n^T / (dg/dt)`` of the guard
        ``g`` enters there (the damper force jumps at a contact change; a
        continuous change gives the identity): so tooth separation enters
        with the durations and jumps it has on that orbit.  A piece
        contributes ``expm(A_m h)``, ``A_m`` the exact Jacobian of the flow
        at its middle, plus, where ``A`` changes along it (a stiffness
        ramp), the first-order term of the change ``A_b - A_a`` between its
        ends (:func:`_ramp_terms`; the frozen middle alone is only first
        order in the sample interval for the stiff, fast-decaying modes of
        a drive train).  On a section at a fixed angle of a
        free body, a perturbation also moves the time the section is
        reached; the projection ``I - f e_a^T / omega_a`` at the end takes
        that in (``e_a`` the body's angle, ``omega_a`` its speed).  Against
        central differences of the map on the paper model: 1e-4..6e-4
        relative (J_l = 3e-4, 7.5e-3 with separation, 2e-2); the frozen
        middle without the projection was off by 2.6e-3, 8.9e-2, 4.1e-2."""
        m = self.model
        T, X = self.last
        pv = p.vector()
        D = self._modes(p, w)
        nx = m.nx
        ta, tb, xa, xb, dq = [], [], [], [], []
        seq = []  # in time order: a piece (its index in the batch) or a saltation matrix

        def piece(t0, x0, t1, x1, d):
            if t1 > t0:
                seq.append(len(ta))
                ta.append(t0); tb.append(t1); xa.append(x0); xb.append(x1); dq.append(d)

        changes = np.flatnonzero(np.any(D[:, 1:] != D[:, :-1], axis=0))
        cross = dict(zip(changes, self._crossings(p, w, T, X, D, changes)))
        for i in range(len(T) - 1):
            d0, d1 = D[:, i], D[:, i + 1]
            if i not in cross:
                piece(T[i], X[i], T[i + 1], X[i + 1], d0)
                continue
            tc, xc, jump = cross[i]
            piece(T[i], X[i], tc, xc, d0)
            if jump is not None:
                seq.append(jump)
            piece(tc, xc, T[i + 1], X[i + 1], d1)
        M = np.eye(nx)
        if ta:
            K = len(ta)
            ta, tb, xa, xb, dq = map(np.array, (ta, tb, xa, xb, dq))
            h = tb - ta
            # the Jacobian at the pieces' middles and ends, in one call
            A = m.eval_mapped(m.f_jac, np.r_[0.5 * (ta + tb), ta, tb], np.r_[0.5 * (xa + xb), xa, xb].T, pv,
                              np.tile(dq.T, 3), w).reshape(nx, 3 * K, nx).transpose(1, 0, 2) * np.tile(h, 3)[:, None, None]
            Ex = _ramp_terms(A[:K], A[2 * K:] - A[K:2 * K])
            for op in seq:
                M = (Ex[op] if isinstance(op, int) else op) @ M
        if self.free_anchor:
            # the section is reached when the angle body has turned the span
            f = fast(m.f_ode, m)(T[-1], X[-1], pv, D[:, -1], w).ravel()
            omega = f[self.ia] + coords.ratios[self.angle_body] * w
            M = M - np.outer(f / omega, M[self.ia])
        return coords.R @ M @ coords.E

    def _crossings(self, p, w, T, X, D, idx):
        """Where the mode changes from sample ``i`` to ``i + 1``, for each
        ``i`` in ``idx``: a list of ``(t, x, saltation matrix or None)``.  A
        change of one mesh's tooth/stiffness phase or contact is placed at
        the root of its guard's cubic Hermite between the samples (phase end
        or start, drive or back flank; the state there from the flow's cubic
        Hermite); changes of several meshes at once at the later sample,
        unsalted.  All of them in six mapped calls."""
        m = self.model
        pv = p.vector()
        out = [(T[i + 1], X[i + 1], None) for i in idx]
        one, gis = [], []
        for c, i in enumerate(idx):
            d0, d1 = D[:, i], D[:, i + 1]
            meshes = set(int(k) // ND for k in np.flatnonzero(d0 != d1))
            if len(meshes) != 1:
                continue
            j = meshes.pop()
            c0, c1 = d0[ND * j + 2], d1[ND * j + 2]
            if c0 != c1:
                gi = 4 * j + (2 if DRIVE in (c0, c1) else 3)
            else:  # tooth or phase: forward across the phase end, backward across its start
                fwd = (d1[ND * j], d1[ND * j + 1]) > (d0[ND * j], d0[ND * j + 1])
                gi = 4 * j + (0 if fwd else 1)
            one.append(c); gis.append(gi)
        if not one:
            return out
        i = np.asarray(idx)[one]
        k = len(i)
        gis = np.array(gis)
        D0, D1 = D[:, i], D[:, i + 1]
        tt, XX, DD = np.r_[T[i], T[i + 1]], np.column_stack([X[i].T, X[i + 1].T]), np.tile(D0, 2)
        # the guards' cubic Hermite between the samples (values and rates)
        G = m.eval_mapped(m.f_guard, tt, XX, pv, DD, w)
        ng = G.shape[0] // 2
        h = T[i + 1] - T[i]
        frac = np.array([_cubic_root(G[g, c], G[g, k + c], G[ng + g, c] * h[c], G[ng + g, k + c] * h[c])
                         for c, g in enumerate(gis)])
        F = m.eval_mapped(m.f_ode, tt, XX, pv, DD, w) * np.r_[h, h]
        b = (1 - 3 * frac ** 2 + 2 * frac ** 3, frac - 2 * frac ** 2 + frac ** 3,
             3 * frac ** 2 - 2 * frac ** 3, -frac ** 2 + frac ** 3)
        tc = T[i] + frac * h
        xc = b[0] * X[i].T + b[1] * F[:, :k] + b[2] * X[i + 1].T + b[3] * F[:, k:]
        fm = m.eval_mapped(m.f_ode, tc, xc, pv, D0, w)
        fp = m.eval_mapped(m.f_ode, tc, xc, pv, D1, w)
        Gc = m.eval_mapped(m.f_guard, tc, xc, pv, D0, w)
        nx = m.nx
        Jg = m.eval_mapped(m.f_guard_jac, tc, xc, pv, D0, w).reshape(-1, k, nx)
        for c, g in enumerate(gis):
            jump = None
            gdot = Gc[ng + g, c]
            if not np.array_equal(fm[:, c], fp[:, c]) and abs(gdot) > 0:
                jump = np.eye(nx) + np.outer(fp[:, c] - fm[:, c], Jg[g, c]) / gdot
            out[one[c]] = (tc[c], xc[:, c], jump)
        return out


def _cubic_root(g0, g1, r0, r1) -> float:
    """The root in [0, 1] of the cubic Hermite with values ``g0, g1`` and
    slopes ``r0, r1`` (per unit interval) at its ends, nearest to the linear
    interpolation's (Newton from it; that one where Newton fails)."""
    lin = min(max(g0 / (g0 - g1) if g0 != g1 else 0.5, 0.0), 1.0)
    c = (g0, r0, -3 * g0 - 2 * r0 + 3 * g1 - r1, 2 * g0 + r0 - 2 * g1 + r1)
    s = lin
    for _ in range(20):
        v = c[0] + s * (c[1] + s * (c[2] + s * c[3]))
        dv = c[1] + s * (2 * c[2] + s * 3 * c[3])
        if dv == 0:
            return lin
        step = v / dv
        s -= step
        if not 0.0 <= s <= 1.0:
            return lin
        if abs(step) < 1e-14:
            return s
    return lin


def _section_map(sim: Simulator, cycles: int) -> SectionMap:
    """The section map of a simulator's model and options, compiled once."""
    cache = sim.__dict__.setdefault("_section_maps", {})
    if cycles not in cache:
        cache[cycles] = SectionMap(sim.model, sim.opts, cycles)
    return cache[cycles]


#: pieces a stiffness phase with a curve is frozen in for the starting Jacobian
CURVE_PIECES = 4


def linearised_jacobian(model, p: ParameterSet, w: float, coords: SectionCoordinates,
                        cycles: int = 1) -> np.ndarray:
    """Jacobian of the section map from the linearised stiffness phases.

    Over one cycle of the first mesh, the product of ``expm(A_k tau_k)``:
    ``A_k`` the exact Jacobian of the flow in drive contact with the first
    mesh's stiffness frozen at the phase's value (a ramp in three pieces, the
    other meshes at their mean stiffness), ``tau_k`` the phase's duration at
    the operating speed; raised to the power ``cycles`` and written in
    section coordinates.  Tooth separation is not in it (Broyden updates add
    what the iterates show)."""
    nx = model.nx
    pv = p.vector()
    table = model.phase_table(p)
    ga = coords.ratios[coords.anchor]
    period = 2 * math.pi / table[0][0] / abs(ga * w)
    d = np.zeros(max(model.nd, 1))
    d[2::ND] = DRIVE
    means = model.phase_mean_stiffness(p)
    for j, (_, ph) in enumerate(table[1:], start=1):
        d[ND * j + 3] = float(np.sum(means[j] * (ph[:, 1] - ph[:, 0])))
    x = np.zeros(nx)
    ds, hs = [], []
    curved = [ph.curve is not None for ph in model.meshes[0].phases]
    mids = model.phase_stiffness(p, (np.arange(CURVE_PIECES) + 0.5) / CURVE_PIECES)[0]
    for i, (start, end, k0, k1) in enumerate(table[0][1]):
        dur = (end - start) * period
        pieces = CURVE_PIECES if curved[i] else (1 if k0 == k1 else 3)
        for q in range(pieces):
            d[3] = mids[i, q] if curved[i] else k0 + (k1 - k0) * (q + 0.5) / pieces
            ds.append(d.copy()); hs.append(dur / pieces)
    K = len(ds)
    A = fast(model.mapped(model.f_jac, K), model)(0.0, x, pv, np.array(ds).T, w).reshape(nx, K, nx).transpose(1, 0, 2)
    M = np.eye(nx)
    for e in _expm_batch(A, np.array(hs)):
        M = e @ M
    M = np.linalg.matrix_power(M, int(cycles))
    return coords.R @ M @ coords.E


def _mesh_period(model, p, w, coords):
    """Period (s) of one cycle of the first mesh at the reference speed."""
    return 2 * math.pi / model.phase_table(p)[0][0] / abs(coords.ratios[model.meshes[0].a] * w)


def _rigid_shift(coords, x0, x_end):
    """The rigid rotation of the co-rotating frame over the period: the
    change of every angle implied by the first mesh's driving body (free
    drive), zero under a prescribed speed; rates unchanged."""
    shift = np.zeros_like(x0)
    if coords.autonomous:
        a = coords.model.free_bodies.index(coords.anchor)
        shift[:coords.n] = coords.gv / coords.ratios[coords.anchor] * (x_end[a] - x0[a])
    return shift


def _mode_entering(model, p, w, t, x, dt):
    """The discrete state of a run at a section ``(t, x)``: the contact from
    the state, each mesh's tooth and stiffness phase from the point ``dt``
    later along the flow.  A section sits on the first mesh's phase
    boundary, where the position rounded a hair short of it gives the phase
    before (parametric_duffing at Omega = 4514: the next "section" a
    rounding error away, the same state, reported as period 1)."""
    d = model.initial_mode(x, p, t, w)
    f = fast(model.f_ode, model)(t, x, p.vector(), d, w).ravel()
    ahead = model.initial_mode(x + f * dt, p, t + dt, w)
    d[0::ND], d[1::ND] = ahead[0::ND], ahead[1::ND]
    return d
