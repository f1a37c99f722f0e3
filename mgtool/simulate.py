"""Event-located integration of a hybrid model (CVODES / IDAS via CasADi).

Scheme.  The motion is integrated in *windows* inside one mode (mesh phase
x contact state), with one CasADi integrator whose time is scaled,
``t = t0 + h*tau``, so the same compiled object serves every window; a window
ends just past the predicted next phase change.  On the window's grid the
active guards and the output events are evaluated with their exact time
derivatives; a cubic Hermite interpolant on each grid interval brackets every
crossing in the guard's direction (including two crossings between two grid
points).  The crossing is then located by Newton's method (Brent as
fallback) on the *quintic* Hermite interpolant of the state, built from the
integrator's grid values and the exact first and second derivatives of the
flow (evaluated by the compiled model at the interval's ends), to
``event_tol``.  At a guard crossing the mode changes and integration restarts
from the located state; guards already crossed in the new mode fire at once;
output events (K, L, velocity zeros and extrema, ...) are only logged.  The
grid only brackets; every logged time is a root of the guard along the
integrated motion.

The Poincare section of the steady-state test is the start of a mesh cycle of
the first mesh (mesh position crossing 1), which is itself a guard.
"""
from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from typing import Sequence

import casadi as ca
import numpy as np

from scipy.optimize import brentq

from .errors import SolverError, MgtoolError
from .model import BACK, DRIVE, ND
from .motor import operating_speed
from .params import ParameterSet


@dataclass(frozen=True)
class SolverOptions:
    """Integrator and event-location settings.

    ``atol`` applies to the scaled states: angles in units of ``angle_scale``
    (rad), rates in units of ``rate_scale`` (rad/s).
    """
    method: str = "cvodes"
    rtol: float = 1e-10
    atol: float = 1e-10
    angle_scale: float = 1e-6
    rate_scale: float = 1e-3
    points_per_period: int = 256
    points_per_oscillation: int = 24
    window_points: int = 128
    event_tol: float = 1e-13
    max_newton: int = 12
    max_events_per_period: int = 200

    def __post_init__(self):
        if self.method not in ("cvodes", "idas"):
            raise ValueError(f"method {self.method!r} unknown; use 'cvodes' or 'idas'")
        for k in ("rtol", "atol", "angle_scale", "rate_scale", "event_tol"):
            if not getattr(self, k) > 0:
                raise ValueError(f"solver option {k} = {getattr(self, k)} must be > 0")
        if self.points_per_period < 8 or self.window_points < 2:
            raise ValueError("points_per_period must be >= 8 and window_points >= 2")


@dataclass(frozen=True)
class OutputEvent:
    """Log the zeros of a named output (``direction`` +1 up, -1 down, 0 both).

    With ``extremum=True`` the zeros of the output's time derivative are
    logged instead (its extrema: direction -1 maxima, +1 minima)."""
    kind: str
    output: str
    direction: int = 0
    extremum: bool = False


@dataclass(frozen=True)
class Event:
    """A located event: time (s), kind, state, mode text, crossing direction;
    for a mode change also the guard index and the discrete state after it
    (``guard = -1``, ``d_after = ()`` for output events)."""
    t: float
    kind: str
    x: np.ndarray
    mode: str
    direction: int = 0
    guard: int = -1
    d_after: tuple = ()

    def as_dict(self):
        return {"t": self.t, "kind": self.kind, "mode": self.mode}


@dataclass(frozen=True)
class Solution:
    """An immutable solution: samples, event log, outputs, status, settings.

    ``x`` has shape ``(nt, nx)``, columns named by ``state_names``; the
    samples include every event time (both sides of a mode change).
    """
    model_name: str
    t: np.ndarray
    x: np.ndarray
    d: np.ndarray
    state_names: tuple
    events: tuple
    params: ParameterSet
    options: SolverOptions
    w_ref: float
    status: str
    message: str
    stats: dict
    _model: object = field(repr=False, compare=False, default=None)
    _extra: object = field(repr=False, compare=False, default=None)

    def __post_init__(self):
        for a in (self.t, self.x, self.d):
            a.setflags(write=False)

    def __getitem__(self, name: str) -> np.ndarray:
        """A named output over the samples, from the compiled functions."""
        return self.outputs([name])[name]

    def outputs(self, names: Sequence[str] | None = None) -> dict[str, np.ndarray]:
        m = self._model
        names = list(names) if names is not None else list(m.output_names)
        fns = [(m.f_out, m.output_names)]
        if self._extra is not None:
            fns.append(self._extra)
        res = {}
        for f, fnames in fns:
            want = [n for n in names if n in fnames]
            if not want:
                continue
            F = f.map(len(self.t))
            Y = np.array(F(self.t[None, :], self.x.T, self.params.vector(), self.d.T, self.w_ref))
            for n in want:
                res[n] = Y[fnames.index(n)]
        missing = [n for n in names if n not in res]
        if missing:
            raise KeyError(f"unknown output(s) {missing}; available: {m.output_names}")
        return res

    def events_of(self, kind: str) -> list[Event]:
        return [e for e in self.events if e.kind == kind]

    @classmethod
    def from_run(cls, sim: "Simulator", p: ParameterSet, w_ref: float, run, status: str = "ok",
                 message: str = "", stats: dict | None = None) -> "Solution":
        """A Solution from the output ``run`` of :meth:`Simulator.run`."""
        ts, xs, ds, ev, _ = run
        m = sim.model
        return cls(m.name, ts, xs, ds, tuple(m.state_names), tuple(ev), p, sim.opts, w_ref,
                   status, message, dict(stats or {}), m, sim.extra)


def _quintic_basis(s):
    """Quintic Hermite basis on [0, 1] (value, slope, curvature at both ends)."""
    s2, s3 = s * s, s * s * s
    s4, s5 = s3 * s, s3 * s2
    return (1 - 10 * s3 + 15 * s4 - 6 * s5, s - 6 * s3 + 8 * s4 - 3 * s5,
            0.5 * (s2 - 3 * s3 + 3 * s4 - s5), 10 * s3 - 15 * s4 + 6 * s5,
            -4 * s3 + 7 * s4 - 3 * s5, 0.5 * (s3 - 2 * s4 + s5))


class Simulator:
    """Compiled integrator and event machinery for one model and event list.

    Build once per model and event list; reuse for any parameter set.
    """

    def __init__(self, model, options: SolverOptions = SolverOptions(),
                 output_events: Sequence[OutputEvent] = (), extra_outputs: dict | None = None,
                 quadratures: Sequence[str] = ()):
        self.model = model
        self.opts = options
        self.output_events = tuple(output_events)
        nx = model.nx
        n = nx // 2
        self.scale = np.r_[np.full(n, options.angle_scale), np.full(n, options.rate_scale)]
        z = ca.SX.sym("z", nx)
        tau = ca.SX.sym("tau")
        t0, h = ca.SX.sym("t0"), ca.SX.sym("h")
        S = ca.DM(self.scale)
        args = (model._t, model._x, model._p, model._d, model._w)
        f = model.f_ode(t0 + h * tau, z * S, model._p, model._d, model._w)
        pp = ca.vertcat(model._p, model._d, model._w, t0, h)
        dae = {"x": z, "p": pp, "t": tau, "ode": h * f / S}
        extra = dict(extra_outputs or {})
        allout = dict(model.output_exprs); allout.update(extra)
        self.quad_names = list(quadratures)
        missing = [q for q in self.quad_names if q not in allout]
        if missing:
            raise MgtoolError(f"quadrature of unknown output(s) {missing}")
        Qe = ca.vertcat(*[allout[q] for q in self.quad_names]) if self.quad_names else ca.SX(0, 1)
        if self.quad_names:
            Qf = model._fn("quad", Qe)
            dae["quad"] = h * Qf(t0 + h * tau, z * S, model._p, model._d, model._w)
        iopts = {"abstol": options.atol, "reltol": options.rtol, "max_num_steps": 200000}
        N = options.window_points
        self._F_grid = ca.integrator("win", options.method, dae, 0.0,
                                     list(np.linspace(0, 1, N + 1)[1:]), iopts)
        self._tau = np.linspace(0, 1, N + 1)
        # output events: markers of the meshes plus user events on named outputs
        exprs, kinds, dirs = [], [], []
        for kind, e in zip(model.marker_kinds, model.marker_exprs):
            exprs.append(e); kinds.append(kind); dirs.append(+1)
        for ev in self.output_events:
            if ev.output not in allout:
                raise MgtoolError(f"output event {ev.kind!r}: unknown output {ev.output!r}; "
                                  f"available: {sorted(allout)}")
            e = allout[ev.output]
            exprs.append(model.total_derivative(e) if ev.extremum else e)
            kinds.append(ev.kind); dirs.append(ev.direction)
        self.ev_kinds, self.ev_dirs = kinds, np.array(dirs)
        E = ca.vertcat(*exprs) if exprs else ca.SX(0, 1)
        self.n_ev = len(exprs)
        self.f_ev = model._fn("events", ca.vertcat(E, model.total_derivative(E)))
        G = model._guards
        self.ng = G.shape[0]
        # everything needed on the grid, in one mapped call: guards, events,
        # their rates, and first/second derivatives of states and quadratures
        td = model.total_derivative
        # on the grid only what brackets crossings; the flow derivatives for
        # the interpolant are evaluated on demand, at the ends of an interval
        self._f_grid = ca.Function("on_grid", list(args), [ca.vertcat(G, td(G), E, td(E))]).map(N + 1)
        self._f_flow = ca.Function("flow", list(args),
                                   [ca.vertcat(model._ode, Qe, td(model._ode), td(Qe))]).map(2)
        self.extra = (model.output_function(extra), list(extra)) if extra else None
        self.calls = 0
        self.steps = 0

    # -------------------------------------------------------------- basics
    def _integrate(self, x, t0, h, d, p, w):
        self.calls += 1
        try:
            r = self._F_grid(x0=x / self.scale, p=np.r_[p, d, w, t0, h])
        except RuntimeError as e:
            raise SolverError(
                f"{self.opts.method.upper()} failed integrating from t = {t0:.9g} s over {h:.3g} s "
                f"({str(e).splitlines()[-1][:200]}); state {np.array2string(x, precision=4)}. "
                f"Try a looser rtol/atol, a smaller angle_scale/rate_scale, or check the parameters",
                t=t0, mode=self.model.mode_name(d), state=x) from e
        self.steps += int(self._F_grid.stats().get("nsteps", 0))
        X = np.column_stack([x, np.array(r["xf"]) * self.scale[:, None]])
        nq = len(self.quad_names)
        Q = np.column_stack([np.zeros(nq), np.array(r["qf"])]) if nq else np.zeros((0, X.shape[1]))
        return X, Q

    class _Window:
        """Grid data of one window and its quintic Hermite interpolant.

        The flow derivatives (first and second) at the two ends of an interval
        are evaluated the first time the interval is used."""

        def __init__(self, sim, T, Y, d, p, w):
            self.sim, self.T, self.Y, self.d, self.p, self.w = sim, T, Y, d, p, w
            self.nx = sim.model.nx
            self._deriv = {}

        def derivs(self, j):
            if j not in self._deriv:
                T, nx = self.T, self.nx
                A = np.array(self.sim._f_flow(T[None, j:j + 2], self.Y[:nx, j:j + 2], self.p, self.d, self.w))
                k = A.shape[0] // 2
                self._deriv[j] = (A[:k], A[k:])
            return self._deriv[j]

        def __call__(self, t):
            T = self.T
            j = min(max(int(np.searchsorted(T, t, side="right")) - 1, 0), len(T) - 2)
            h = T[j + 1] - T[j]
            D1, D2 = self.derivs(j)
            b = _quintic_basis((t - T[j]) / h)
            return (b[0] * self.Y[:, j] + b[1] * h * D1[:, 0] + b[2] * h * h * D2[:, 0]
                    + b[3] * self.Y[:, j + 1] + b[4] * h * D1[:, 1] + b[5] * h * h * D2[:, 1])

    def _locate(self, fun, idx, win, nx, t_guess, ta, tb, d, p, w):
        """Zero of component ``idx`` of ``fun`` along the window's interpolant in
        ``[ta, tb]``: Newton with the exact time derivative, Brent as fallback.

        The interpolant is quintic Hermite in the integrator's own grid
        values and the exact first and second derivatives of the flow, so its
        error is far below the integration tolerance at the default grid.
        Returns ``(t, y)`` (``y`` = states and quadratures) or ``None``.
        """
        def at(t):
            y = win(t)
            v = np.array(fun(t, y[:nx], p, d, w)).ravel()
            return y, v[idx], v[v.size // 2 + idx]

        t = min(max(t_guess, ta), tb)
        prev = math.inf
        for it in range(self.opts.max_newton):
            y, g, gd = at(t)
            step = -g / gd if gd != 0 else math.inf
            if abs(step) <= self.opts.event_tol:
                return t, y
            if it >= 2 and abs(step) >= 0.5 * abs(prev) and abs(step) < 1e3 * self.opts.event_tol:
                return t, y  # round-off floor: Newton no longer contracts
            prev = step
            t_new = t + step
            if not (ta <= t_new <= tb):
                break
            t = t_new
        ga, gb = at(ta)[1], at(tb)[1]
        if ga == 0:
            return ta, at(ta)[0]
        if np.sign(ga) == np.sign(gb):
            return None
        tz = brentq(lambda tt: at(tt)[1], ta, tb, xtol=self.opts.event_tol, rtol=1e-15, maxiter=200)
        return tz, at(tz)[0]

    @staticmethod
    def _hermite_roots(T, G, Gd, direction):
        """Roots in (t_j, t_j+1] of the cubic Hermite interpolants of ``G``.

        Returns ``(interval j, t_root, sign of slope)`` in time order.  Checks
        interior extrema, so two crossings between grid points are found."""
        out = []
        h = np.diff(T)
        g0, g1, d0, d1 = G[:-1], G[1:], Gd[:-1] * h, Gd[1:] * h
        c0, c1 = g0, d0
        c2 = -3 * g0 - 2 * d0 + 3 * g1 - d1
        c3 = 2 * g0 + d0 - 2 * g1 + d1
        cand = np.sign(g0) != np.sign(g1)
        disc = c2 ** 2 - 3 * c3 * c1
        with np.errstate(invalid="ignore", divide="ignore"):
            for sgn in (-1, 1):
                s = np.where(np.abs(c3) > 1e-300, (-c2 + sgn * np.sqrt(np.maximum(disc, 0))) / (3 * c3),
                             -c1 / (2 * c2))
                ok = (disc >= 0) & (s > 0) & (s < 1)
                v = c0 + s * (c1 + s * (c2 + s * c3))
                cand |= ok & (np.sign(v) != np.sign(g0))
        for j in np.nonzero(cand)[0]:
            r = np.roots([c3[j], c2[j], c1[j], c0[j]])
            r = np.sort(r[np.isreal(r)].real)
            for s in r:
                if not (0 < s <= 1):
                    continue
                slope = c1[j] + s * (2 * c2[j] + 3 * s * c3[j])
                if direction == 0 or np.sign(slope) == direction:
                    out.append((j, T[j] + s * h[j], int(np.sign(slope))))
        return out

    # -------------------------------------------------------------- main loop
    def run(self, p: ParameterSet, x0, t0: float, d0, w_ref: float, *, t_end: float = math.inf,
            sections: int | None = None, record: bool = True, log_outputs: bool = True):
        """Integrate from ``(t0, x0, d0)`` until ``t_end`` or the ``sections``-th
        Poincare section (start of a mesh cycle of the first mesh).

        Returns ``(t, x, d, events, sections)``: samples (grid points and both
        sides of every event), the event log (mode changes always, output
        events if ``log_outputs``), and per section ``(t, x, integrals of the
        quadratures since the previous section)``.
        """
        m, o = self.model, self.opts
        nx, ng, ne, nq = m.nx, self.ng, self.n_ev, len(self.quad_names)
        pv = np.asarray(p.vector(), float)
        x = np.asarray(x0, float).copy()
        d = np.asarray(d0, float).copy()
        t = float(t0)
        pitch_time = self._pitch_time(p, w_ref) if m.meshes else 2 * math.pi / max(abs(w_ref), 1e-9)
        spacing = self._spacing(pitch_time, t, x, pv, d, w_ref)
        window = spacing * o.window_points
        ts, xs, ds, events, secs = [t], [x.copy()], [d.copy()], [], []
        masked = None  # (guard index, until time): the flank just crossed
        n_sec, ev_count, ev_budget_t = 0, 0, t
        qsum = np.zeros(nq)
        while t < t_end - 1e-15:
            # end the window just past the predicted next guard crossing, so
            # that little is integrated beyond a mode change and thrown away
            act = m.active_guards(d)
            g0, gd0 = m.eval_guards(t, x, p, d, w_ref)
            h = min(window, t_end - t)
            for gi, direc, _, _ in act:
                if direc * gd0[gi] > 0 and direc * g0[gi] < 0:
                    h = min(h, -g0[gi] / gd0[gi] * 1.02 + 0.5 * spacing)
            X, Q = self._integrate(x, t, h, d, pv, w_ref)
            T = t + h * self._tau
            A = np.array(self._f_grid(T[None, :], X, pv, d, w_ref))
            i = 0
            G, Gd = A[i:i + ng], A[i + ng:i + 2 * ng]; i += 2 * ng
            E, Ed = A[i:i + ne], A[i + ne:i + 2 * ne]
            win = self._Window(self, T, np.vstack([X, Q]), d, pv, w_ref)
            cands = []
            for gi, direc, kind, nd in act:
                for j, tr, _ in self._hermite_roots(T, G[gi], Gd[gi], direc):
                    if masked and gi == masked[0] and tr <= masked[1]:
                        continue
                    cands.append((tr, j, gi, direc, kind, nd))
            best = None
            for tr, j, gi, direc, kind, nd in sorted(cands, key=lambda c: c[0]):
                if best is not None and tr > best[1] + spacing:
                    break
                loc = self._locate(m.f_guard, gi, win, nx, tr, T[j], T[j + 1], d, pv, w_ref)
                if loc is not None and (best is None or loc[0] < best[1]):
                    best = (j, loc[0], gi, direc, kind, nd, loc[1])
            t_stop = T[-1] if best is None else best[1]
            if log_outputs and ne:
                found = []
                for k in range(ne):
                    for j, tr, sg in self._hermite_roots(T, E[k], Ed[k], self.ev_dirs[k]):
                        if t + 1e-15 < tr <= t_stop:
                            found.append((tr, j, k, sg))
                for tr, j, k, sg in sorted(found):
                    loc = self._locate(self.f_ev, k, win, nx, tr, T[j], min(T[j + 1], t_stop),
                                       d, pv, w_ref)
                    if loc is None:
                        continue
                    events.append(_event(loc[0], self.ev_kinds[k], loc[1][:nx], m.mode_name(d), sg))
                    if record:
                        ts.append(loc[0]); xs.append(loc[1][:nx]); ds.append(d.copy())
            if best is None:
                if record:
                    ts.extend(T[1:]); xs.extend(X[:, 1:].T); ds.extend([d.copy()] * (len(T) - 1))
                t, x = T[-1], X[:, -1].copy()
                qsum += Q[:, -1]
                continue
            # mode change at the located crossing
            j, te, gi, direc, kind, nd, ye = best
            xe = ye[:nx].copy()
            qsum += ye[nx:]
            if record:
                ts.extend(T[1:j + 1]); xs.extend(X[:, 1:j + 1].T); ds.extend([d.copy()] * j)
                ts.append(te); xs.append(xe.copy()); ds.append(d.copy())
            d_old, d = d, np.asarray(nd, float)
            d_before = d_old  # the mode before this event (the cascade below moves d_old)
            t, x = te, xe
            events.append(_event(te, kind, xe, m.mode_name(d_old) + "->" + m.mode_name(d), direc, gi, d))
            if record:
                ts.append(te); xs.append(xe.copy()); ds.append(d.copy())
            # the flank just crossed is active again in the new mode (other
            # direction); it must not re-fire on round-off at once
            masked = (gi, te + max(1e-12, 10 * o.event_tol))
            # a guard of the new mode already at or past zero and moving on
            # (zero backlash: separation and back contact at one instant)
            # fires at once: the new mode has zero duration
            for _ in range(4):
                g0, gd0 = m.eval_guards(te, xe, p, d, w_ref)
                now = [(gj, dj, kj, ndj) for gj, dj, kj, ndj in m.active_guards(d)
                       if gj != masked[0] and dj * g0[gj] >= 0 and dj * gd0[gj] > 0]
                if not now:
                    break
                gj, dj, kj, ndj = now[0]
                d_old, d = d, np.asarray(ndj, float)
                events.append(_event(te, kj, xe, m.mode_name(d_old) + "->" + m.mode_name(d), dj, gj, d))
                if record:
                    ds[-1] = d.copy()  # the zero-duration mode leaves no sample
                masked = (gj, masked[1])
            ev_count += 1
            if ev_count > o.max_events_per_period:
                if te - ev_budget_t < 2 * pitch_time:
                    raise SolverError(
                        f"more than {o.max_events_per_period} mode changes within two mesh periods "
                        f"(chattering contact near separation?); last event {kind}. Try a larger "
                        f"backlash, more mesh damping c_m, or raise max_events_per_period",
                        t=te, mode=m.mode_name(d), state=xe)
                ev_count, ev_budget_t = 0, te
            if m.meshes and d[0] != d_before[0]:
                secs.append((te, xe.copy(), qsum.copy()))
                qsum = np.zeros(nq)
                n_sec += 1
                if sections is not None and n_sec >= sections:
                    break
        order = np.argsort(np.array(ts), kind="stable")  # output events were logged out of order
        events.sort(key=lambda e: e.t)
        return (np.array(ts)[order], np.array(xs)[order], np.array(ds)[order], events, secs)

    def _spacing(self, pitch_time, t, x, pv, d, w_ref):
        """Grid spacing: ``points_per_period`` per mesh period and
        ``points_per_oscillation`` per period of the fastest oscillatory mode
        of the linearised flow at the start (overdamped modes do not count)."""
        o = self.opts
        spacing = pitch_time / o.points_per_period if self.model.meshes else math.inf
        lam = np.linalg.eigvals(np.array(self.model.f_jac(t, x, pv, d, w_ref)))
        w_osc = np.max(np.abs(lam.imag)) if lam.size else 0.0
        if w_osc > 0:
            spacing = min(spacing, 2 * math.pi / w_osc / o.points_per_oscillation)
        if not math.isfinite(spacing):
            rate = np.max(np.abs(lam)) if lam.size else 0.0
            spacing = 2 * math.pi / rate / o.points_per_oscillation if rate > 0 else pitch_time / o.points_per_period
        return spacing

    def _pitch_time(self, p, w_ref):
        return 1.0 / abs(self.model.mesh_frequency(p, w_ref))


def _event(t, kind, x, mode, direction, guard=-1, d_after=()):
    x = np.array(x, float)
    x.setflags(write=False)
    return Event(float(t), kind, x, mode, int(direction), int(guard), tuple(float(v) for v in d_after))


# ------------------------------------------------------------------ steady state
def static_equilibrium(model, p: ParameterSet, w_ref: float, t0: float = 0.0,
                       mesh_stiffness: float | Sequence[float] | None = None, return_mode: bool = False):
    """Twists at which every body turns at ``g_k w_ref`` with zero acceleration.

    The rigid rotation is fixed by putting the driving body of the first mesh
    at angle 0 (so the motion starts at the start of a mesh cycle).  Meshes
    are taken in drive-side contact, or back-side contact when the static
    load reverses.  ``mesh_stiffness`` (N/m, one value or one per mesh)
    replaces the meshes' stiffness laws by constants (the foci O1, O2 of the phase plane; linearisation).
    With ``return_mode`` the discrete state is returned too."""
    n = model.nx // 2
    free = model.free_bodies
    kin = model.builder.reference_speed is not None
    anchor = model.meshes[0].a if model.meshes else model.builder.reference
    unknown = list(range(n)) if kin else [i for i, nm in enumerate(free) if nm != anchor]
    pv = p.vector()
    x = np.zeros(model.nx)
    d = model.initial_mode(x, p, t0, w_ref)
    if mesh_stiffness is not None:
        d[3::ND] = mesh_stiffness
    for contact in (DRIVE, BACK):
        d[2::ND] = contact

        def full(q):
            xx = x.copy(); xx[unknown] = q
            return xx

        def acc(q):
            return np.array(model.f_ode(t0, full(q), pv, d, w_ref)).ravel()[n:][unknown]

        def jac(q):
            return np.array(model.f_jac(t0, full(q), pv, d, w_ref))[n:, :][unknown][:, unknown]

        q = np.zeros(len(unknown))
        # scale of the accelerations: the unbalanced ones at zero twist
        scale = max(np.max(np.abs(acc(q))) if len(q) else 0.0, 1e-300)
        for _ in range(30):  # Newton: the equations are linear within one mode
            r = acc(q)
            if len(q) == 0 or np.max(np.abs(r)) < 1e-13 * scale:
                break
            q = q - np.linalg.solve(jac(q), r)
        xx = full(q)
        dd = model.initial_mode(xx, p, t0, w_ref)
        g = model.eval_guards(t0, xx, p, d, w_ref)[0]
        touching = np.all(np.abs(g[2::4] if contact == DRIVE else g[3::4]) < 1e-15)
        if touching:  # no load through the mesh: the flank just touches
            dd[2::ND] = contact
        if np.all(dd[2::ND] == contact):
            resid = np.max(np.abs(acc(q))) if len(q) else 0.0
            if resid > 1e-8 * scale:
                raise SolverError(f"static equilibrium not found; residual acceleration {resid:.3g} rad/s^2 "
                                  f"(unbalanced {scale:.3g} rad/s^2 at zero twist)",
                                  t=t0, mode=model.mode_name(d), state=xx)
            if mesh_stiffness is not None:
                dd[3::ND] = mesh_stiffness
            return (xx, dd) if return_mode else xx
    raise SolverError("no static equilibrium in drive- or back-side contact (is the load zero?)",
                      t=t0, mode=model.mode_name(d), state=x)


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
    the first mesh's driving body (its angle set to 0) and absolute speeds."""
    twist: np.ndarray
    speed: np.ndarray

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


@dataclass(frozen=True)
class SteadyState:
    """Steady mesh-periodic motion: the analysed period(s) and their verdict."""
    solution: Solution
    periodic: bool
    period: float
    periods_run: int
    k_periodic: int
    mismatch: float
    tolerance: float
    operating_speed: float
    t_transient: float
    means: dict  # time means over the analysed cycles of the quadrature outputs

    def section_state(self) -> SectionState:
        """State at the start of the analysed cycles (to warm-start a neighbour)."""
        sol = self.solution
        return SectionState.from_state(sol._model, sol._model.ratios(sol.params), sol.x[0], sol.w_ref)

    def summary(self, mesh: str = "mesh") -> dict:
        """Mesh-force statistics (N) and separation over the analysed cycles."""
        sol = self.solution
        F = sol[f"{mesh}_force"]
        c = sol.d[:, ND * [m.name for m in sol._model.meshes].index(mesh) + 2]
        return {"min": float(F.min()), "max": float(F.max()),
                "mean": self.means[f"{mesh}_force"],
                "rms": math.sqrt(self.means[f"{mesh}_force_squared"]),
                "separation": bool(np.any(c != 1))}


def steady_simulator(model, options: SolverOptions = SolverOptions(),
                     output_events: Sequence[OutputEvent] = (), extra_outputs: dict | None = None):
    """A :class:`Simulator` with what :func:`steady_state` reports: the
    force extrema of every mesh as events and the quadratures of every mesh
    force, its square and the power terms.  Build once, reuse across a sweep."""
    quads = [q for m in model.meshes for q in (f"{m.name}_force", f"{m.name}_force_squared")]
    quads += ["power_external", "power_dissipated", "power_parametric"]
    ext = tuple(OutputEvent(f"{m.name}_force_{kind}", f"{m.name}_force", sign, True)
                for m in model.meshes for kind, sign in (("max", -1), ("min", +1)))
    return Simulator(model, options, tuple(output_events) + ext, extra_outputs, quads)


def steady_state(model, p: ParameterSet, options: SolverOptions = SolverOptions(), *,
                 output_events: Sequence[OutputEvent] = (), extra_outputs: dict | None = None,
                 tol: float = 1e-8, max_periods: int = 3000, min_periods: int = 5,
                 analyse_periods: int = 1, max_period_multiple: int = 4,
                 simulator: Simulator | None = None, start: "SectionState | None" = None) -> SteadyState:
    """Integrate from the static equilibrium until the motion repeats.

    The section state (frame-free twists and rates at the start of a mesh
    cycle) is compared with the one ``k`` cycles earlier, ``k = 1 ..
    max_period_multiple``; the mismatch is scaled per component by the
    component's range over the last cycles.  The motion is periodic when the
    mismatch is below ``tol``; then ``analyse_periods * k`` cycles are
    integrated again with all output events logged.  If ``max_periods`` pass
    without that, the last cycles are returned with ``periodic=False`` and
    the mismatch reached.  ``start`` (a :class:`SectionState` of a
    neighbouring solution) replaces the static equilibrium as initial state.
    """
    wall = _time.perf_counter()
    if not model.meshes:
        raise MgtoolError("steady_state needs a model with a gear mesh (the section is a mesh cycle)")
    sim = simulator or steady_simulator(model, options, output_events, extra_outputs)
    sim.calls = sim.steps = 0
    w = operating_speed(model, p)
    ratios = model.ratios(p)
    x0 = static_equilibrium(model, p, w) if start is None else start.state(model, ratios, w)
    d0 = model.initial_mode(x0, p, 0.0, w)
    t, x, d = 0.0, x0, d0
    hist = [_shape(model, ratios, x0)]  # shape vectors at sections; x0 is on one
    ranges = None
    periodic, k_found, mismatch = False, 1, math.inf
    n_run = 0
    # run-in: sections only, nothing recorded
    while n_run < max_periods:
        chunk = 1
        ts, xs, ds, ev, secs = sim.run(p, x, t, d, w, sections=chunk, record=True, log_outputs=False)
        t, x, d = secs[-1][0], secs[-1][1], ds[-1]
        n_run += 1
        rng = np.ptp(_shape(model, ratios, xs), axis=0)
        ranges = rng if ranges is None else np.maximum(0.5 * ranges, rng)
        hist.append(_shape(model, ratios, x))
        if n_run >= min_periods:
            floor = np.r_[np.full(model.nx // 2, options.angle_scale * 1e-3),
                          np.full(model.nx // 2, options.rate_scale * 1e-3)]
            scale = np.maximum(ranges, floor)
            for k in range(1, max_period_multiple + 1):
                if len(hist) > k:
                    mm = float(np.max(np.abs(hist[-1] - hist[-1 - k]) / scale))
                    if k == 1:
                        mismatch = mm
                    if mm < tol:
                        periodic, k_found, mismatch = True, k, mm
                        break
            if periodic:
                break
    t_tr = t
    ts, xs, ds, ev, secs = sim.run(p, x, t, d, w, sections=analyse_periods * k_found,
                                   record=True, log_outputs=True)
    period = (secs[-1][0] - t) / (analyse_periods * k_found) if secs else math.nan
    span = secs[-1][0] - t
    qtot = np.sum([q for _, _, q in secs], axis=0)
    means = {nm: float(v / span) for nm, v in zip(sim.quad_names, qtot)}
    stats = {"integrator_calls": sim.calls, "steps": sim.steps,
             "wall_time": _time.perf_counter() - wall, "periods_run_in": n_run}
    msg = (f"periodic with period {k_found} mesh cycle(s) after {n_run} cycles, mismatch {mismatch:.2e} < {tol:g}"
           if periodic else
           f"not periodic within {n_run} mesh cycles: section mismatch {mismatch:.2e} > tol {tol:g} "
           f"(slow transient or non-periodic motion; raise max_periods or inspect the orbit)")
    sol = Solution.from_run(sim, p, w, (ts, xs, ds, ev, secs), "periodic" if periodic else "not_periodic",
                            msg, stats)
    return SteadyState(sol, periodic, period, n_run, k_found, mismatch, tol, w, t_tr, means)


def simulate(model, p: ParameterSet, t_end: float, options: SolverOptions = SolverOptions(), *,
             x0=None, output_events: Sequence[OutputEvent] = (), extra_outputs: dict | None = None) -> Solution:
    """Transient from the static equilibrium (or ``x0``) over ``[0, t_end]`` s."""
    wall = _time.perf_counter()
    sim = Simulator(model, options, output_events, extra_outputs)
    w = operating_speed(model, p)
    x = static_equilibrium(model, p, w) if x0 is None else np.asarray(x0, float)
    d = model.initial_mode(x, p, 0.0, w)
    run = sim.run(p, x, 0.0, d, w, t_end=t_end)
    stats = {"integrator_calls": sim.calls, "steps": sim.steps, "wall_time": _time.perf_counter() - wall}
    return Solution.from_run(sim, p, w, run, "ok", f"integrated to t = {t_end:g} s", stats)
