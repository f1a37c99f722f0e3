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
from typing import Sequence

import casadi as ca
import numpy as np

from ..errors import MgtoolError, ParameterError, SolverError
from ..util import checks
from ..util.fastcall import fast
from ..model.motor import operating_speed
from ..model.params import ParameterSet
from .equilibrium import static_equilibrium
from .options import SolverOptions
from .solution import Event, OutputEvent, Solution, _quintic_basis


class Simulator:
    """Compiled integrator and event machinery for one model and event list.

    Build once per model and event list; reuse for any parameter set.
    """

    def __init__(self, model, options: SolverOptions = SolverOptions(),
                 output_events: Sequence[OutputEvent] = (), extra_outputs: dict | None = None,
                 quadratures: Sequence[str] = ()):
        from ..model.hybrid import HybridModel
        checks.instance("Simulator", "model", model, HybridModel, "mgtool.load_model(NAME)")
        checks.instance("Simulator", "options", options, SolverOptions, "mgtool.SolverOptions(...)")
        checks.sequence("Simulator", "output_events", output_events, of=OutputEvent)
        checks.mapping("Simulator", "extra_outputs", extra_outputs)
        checks.sequence("Simulator", "quadratures", quadratures, of=str, what="a list of output names")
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
        # common subexpressions merged (ca.cse) in every expression compiled
        # here: the total derivatives repeat the flow's terms (the grid's
        # guards and events 445 -> 288 instructions, the phase flow with its
        # quadratures 311 -> 261 on the paper model; the same arithmetic)
        dae = {"x": z, "p": pp, "t": tau, "ode": ca.cse(h * f / S)}
        extra = dict(extra_outputs or {})
        allout = dict(model.output_exprs); allout.update(extra)
        self.quad_names = list(quadratures)
        missing = [q for q in self.quad_names if q not in allout]
        if missing:
            raise MgtoolError(f"quadrature of unknown output(s) {missing}")
        Qe = ca.vertcat(*[allout[q] for q in self.quad_names]) if self.quad_names else ca.SX(0, 1)
        #: the quadrature integrands (time integrals of these outputs are logged per section)
        self._f_quad = model._fn("quad", Qe)
        if self.quad_names:
            dae["quad"] = ca.cse(h * self._f_quad(t0 + h * tau, z * S, model._p, model._d, model._w))
        iopts = {"abstol": options.atol, "reltol": options.rtol, "max_num_steps": 200000}
        N = options.window_points
        self._F_grid = ca.integrator("win", options.method, dae, 0.0,
                                     list(np.linspace(0, 1, N + 1)[1:]), iopts)
        # the same without quadratures (run-in sections need none; they cost ~70 % per step)
        self._F_grid_noq = self._F_grid if not self.quad_names else ca.integrator(
            "win_noq", options.method, {k: v for k, v in dae.items() if k != "quad"}, 0.0,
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
        G = model._guards
        self.ng = G.shape[0]
        # everything needed on the grid, in one mapped call: guards, events,
        # their rates, and first/second derivatives of states and quadratures
        td = model.total_derivative
        # on the grid only what brackets crossings; the flow derivatives for
        # the interpolant are evaluated on demand, at the ends of an interval
        self._f_on_grid = ca.Function("on_grid", list(args), [ca.cse(ca.vertcat(G, td(G), E, td(E)))])
        self._f_grid = self._f_on_grid.map(N + 1)
        # second time derivatives of guards and events, at the ends of the
        # grid intervals that hold a crossing (the quintic Hermite of each)
        self._f_g2 = ca.Function("guards_dd", list(args), [ca.cse(td(td(G)))])
        self._f_e2 = ca.Function("events_dd", list(args), [ca.cse(td(td(E)))])
        self._f_flow = ca.Function("flow", list(args),
                                   [ca.cse(ca.vertcat(model._ode, Qe, td(model._ode), td(Qe)))])
        self.extra = (model.output_function(extra), list(extra)) if extra else None
        self.calls = 0
        self.steps = 0

    # -------------------------------------------------------------- basics
    def _integrate(self, x, t0, h, d, p, w, quadratures=True):
        self.calls += 1
        F = fast(self._F_grid if quadratures else self._F_grid_noq, self)
        try:
            r = F.call(x0=x / self.scale, p=np.concatenate((p, d, (w, t0, h))))
        except RuntimeError as e:
            raise self._failure(e, f"from t = {t0:.9g} s over {h:.3g} s", t0, d, x) from e
        self.steps += int(F.stats().get("nsteps", 0))
        X = np.column_stack([x, r["xf"] * self.scale[:, None]])
        nq = len(self.quad_names)
        if nq and quadratures:
            Q = np.column_stack([np.zeros(nq), r["qf"]])
        else:
            Q = np.zeros((nq, X.shape[1]))
        return X, Q

    def _failure(self, e, where, t, d, x) -> SolverError:
        """The SolverError of an integrator call that failed (``e``) integrating
        ``where``: the solver's last line, the time, mode and state, what to try."""
        return SolverError(
            f"{self.opts.method.upper()} failed integrating {where} ({str(e).splitlines()[-1][:200]}); "
            f"state {np.array2string(x, precision=4)}. "
            f"Try a looser rtol/atol, a smaller angle_scale/rate_scale, or check the parameters",
            t=t, mode=self.model.mode_name(d), state=x)

    def _eval_many(self, fn, t, X, d, p, w):
        """``fn`` at the columns of ``X`` (times ``t``) in one mapped call
        (:meth:`HybridModel.eval_mapped`)."""
        return self.model.eval_mapped(fn, t, X, p, d, w)

    class _Window:
        """Grid data of one window and its quintic Hermite interpolant.

        The flow derivatives (first and second) at the grid points an
        interpolated interval needs are evaluated once, in one mapped call."""

        def __init__(self, sim, T, Y, d, p, w):
            self.sim, self.T, self.Y, self.d, self.p, self.w = sim, T, Y, d, p, w
            self.nx = sim.model.nx
            self.D1 = np.full(Y.shape, np.nan)
            self.D2 = np.full(Y.shape, np.nan)

        def interval(self, t):
            return np.clip(np.searchsorted(self.T, t, side="right") - 1, 0, len(self.T) - 2)

        def ensure(self, j):
            idx = np.unique(np.concatenate((j, j + 1)))
            idx = idx[np.isnan(self.D1[0, idx])]
            if idx.size:
                A = self.sim._eval_many(self.sim._f_flow, self.T[idx], self.Y[:self.nx, idx], self.d, self.p,
                                        self.w)
                k = A.shape[0] // 2
                self.D1[:, idx], self.D2[:, idx] = A[:k], A[k:]

        def __call__(self, t):
            """States and quadratures at the times ``t`` (array): shape ``(ny, len(t))``."""
            t = np.atleast_1d(np.asarray(t, float))
            T = self.T
            j = self.interval(t)
            self.ensure(j)
            h = T[j + 1] - T[j]
            b = _quintic_basis((t - T[j]) / h)
            return (b[0] * self.Y[:, j] + b[1] * h * self.D1[:, j] + b[2] * h * h * self.D2[:, j]
                    + b[3] * self.Y[:, j + 1] + b[4] * h * self.D1[:, j + 1] + b[5] * h * h * self.D2[:, j + 1])

    def _locate(self, f_dd, rows, win, V, Vd, j, ta, tb, t_guess):
        """Zeros of the rows ``rows`` of ``V`` (rates ``Vd``) on the grid, each
        in its own bracket ``[ta, tb]`` inside grid interval ``j``, all at once.

        Each zero is a root of the quintic Hermite interpolant of the function
        itself: its exact values, first and second time derivatives (``f_dd``,
        evaluated at the interval ends in one mapped call) at both ends, so no
        model function is called while iterating: Newton on the polynomial,
        bisection where Newton leaves the bracket.  The interpolant's error is
        far below the integration tolerance at the default grid (measured
        against brute-force root finds, tests/test_events.py).  Returns ``(t,
        Y, ok)``: times, states and quadratures there (quintic Hermite of the
        state), and whether a zero was found."""
        o = self.opts
        T = win.T
        rows = np.asarray(rows, int)
        ends = np.unique(np.concatenate((j, j + 1)))
        A2 = self._eval_many(f_dd, T[ends], win.Y[:self.model.nx, ends], win.d, win.p, win.w)
        pos = {e: k for k, e in enumerate(ends)}
        k0 = np.array([pos[e] for e in j]); k1 = np.array([pos[e] for e in j + 1])
        h = T[j + 1] - T[j]
        v0, v1 = V[rows, j], V[rows, j + 1]
        d0, d1 = Vd[rows, j] * h, Vd[rows, j + 1] * h
        a0, a1 = A2[rows, k0] * h * h, A2[rows, k1] * h * h
        dv = v1 - v0
        c = np.array([v0, d0, 0.5 * a0, 10 * dv - 6 * d0 - 4 * d1 - 1.5 * a0 + 0.5 * a1,
                      -15 * dv + 8 * d0 + 7 * d1 + 1.5 * a0 - a1, 6 * dv - 3 * d0 - 3 * d1 - 0.5 * a0 + 0.5 * a1])

        def val(s):
            return c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))))

        def slope(s):
            return c[1] + s * (2 * c[2] + s * (3 * c[3] + s * (4 * c[4] + s * 5 * c[5])))

        sa, sb = (ta - T[j]) / h, (tb - T[j]) / h
        s = np.clip((t_guess - T[j]) / h, sa, sb)
        stol = o.event_tol / h
        done = np.zeros(rows.size, bool)
        for _ in range(o.max_newton):
            g, gd = val(s), slope(s)
            with np.errstate(divide="ignore", invalid="ignore"):
                step = np.where(gd != 0, -g / gd, np.inf)
            s_new = s + step
            small = np.abs(step) <= stol
            move = ~done & (((s_new >= sa) & (s_new <= sb)) | small)
            s = np.where(move, np.clip(s_new, sa, sb), s)  # the last, converged step too
            done |= move & small
            if not (move & ~done).any():
                break
        ok = done.copy()
        rest = ~done
        if rest.any():  # bisection on the polynomial inside the bracket
            lo, hi = sa.copy(), sb.copy()
            glo, ghi = val(lo), val(hi)
            bis = rest & (np.sign(glo) != np.sign(ghi))
            for _ in range(100):
                if not np.any(bis & (hi - lo > stol)):
                    break
                mid = 0.5 * (lo + hi)
                gm = val(mid)
                left = np.sign(gm) == np.sign(glo)
                lo, glo = np.where(bis & left, mid, lo), np.where(bis & left, gm, glo)
                hi = np.where(bis & ~left, mid, hi)
            s = np.where(bis, 0.5 * (lo + hi), s)
            ok |= bis
        t = T[j] + s * h
        return t, win(t), ok

    @staticmethod
    def _brackets(T, G, Gd, directions):
        """Crossings in ``(t_j, t_j+1]`` of the cubic Hermite interpolants of
        the rows of ``G`` (rates ``Gd``) in each row's direction (+1 up, -1
        down, 0 both), all rows at once.

        Each grid interval is cut at the cubic's interior extrema into
        monotone pieces, so two crossings between grid points are found.
        Returns arrays ``(row, interval, ta, tb, guess, slope sign)`` in time
        order: ``[ta, tb]`` a monotone piece holding one crossing."""
        G = np.atleast_2d(G)
        Gd = np.atleast_2d(Gd)
        h = np.diff(T)
        g0, g1, d0, d1 = G[:, :-1], G[:, 1:], Gd[:, :-1] * h, Gd[:, 1:] * h
        # only intervals that can hold a crossing: a sign change, or ends so
        # close to zero that the cubic may dip across (|h10|, |h11| <= 4/27)
        maybe = (np.sign(g0) != np.sign(g1)) | \
            (np.minimum(np.abs(g0), np.abs(g1)) <= 0.15 * (np.abs(d0) + np.abs(d1)))
        rows_c, js = np.nonzero(maybe)
        if rows_c.size == 0:
            e = np.zeros(0)
            return np.zeros(0, int), np.zeros(0, int), e, e, e, np.zeros(0, int)
        g0, g1, d0, d1 = g0[rows_c, js][None], g1[rows_c, js][None], d0[rows_c, js][None], d1[rows_c, js][None]
        directions = np.asarray(directions)[rows_c]
        c1 = d0
        c2 = -3 * g0 - 2 * d0 + 3 * g1 - d1
        c3 = 2 * g0 + d0 - 2 * g1 + d1
        with np.errstate(invalid="ignore", divide="ignore"):
            disc = c2 ** 2 - 3 * c3 * c1
            sq = np.sqrt(np.maximum(disc, 0))
            lin = np.abs(c3) <= 1e-300
            e1 = np.where(lin, -c1 / (2 * c2), (-c2 - sq) / (3 * c3))
            e2 = np.where(lin, np.nan, (-c2 + sq) / (3 * c3))
        ext = np.stack([e1, e2])
        ext = np.where((disc >= 0) & (ext > 0) & (ext < 1), ext, np.nan)
        ext = np.sort(ext, axis=0)  # nan last
        knots = np.concatenate([np.zeros((1,) + g0.shape), np.where(np.isnan(ext), 1.0, ext),
                                np.ones((1,) + g0.shape)])
        val = g0 + knots * (c1 + knots * (c2 + knots * c3))
        # the ends exactly as given: a value that is exactly 0 at a grid point
        # (a marker linear in the phase flow's driving angle, on its grid) must
        # count as crossed in the interval it ends, not be lost to the
        # cubic's round-off at 1 (the knots of absent extrema sit there too)
        val = np.where(knots >= 1.0, g1, val)
        val[0] = g0
        v0, v1 = val[:-1], val[1:]
        up = (v0 < 0) & (v1 >= 0)
        down = (v0 > 0) & (v1 <= 0)
        dirs = np.asarray(directions)[None, None, :]
        hit = (up & (dirs >= 0)) | (down & (dirs <= 0))
        hit &= knots[1:] > knots[:-1]
        piece, _, c = np.nonzero(hit)
        row, j = rows_c[c], js[c]
        if row.size == 0:
            e = np.zeros(0)
            return np.zeros(0, int), np.zeros(0, int), e, e, e, np.zeros(0, int)
        z = np.zeros_like(c)
        u0, u1 = knots[piece, z, c], knots[piece + 1, z, c]
        a0, a1 = v0[piece, z, c], v1[piece, z, c]
        s = u0 + (u1 - u0) * a0 / (a0 - a1)  # regula falsi, then Newton on the cubic
        C0, C1, C2, C3 = g0[0, c], c1[0, c], c2[0, c], c3[0, c]
        for _ in range(4):
            v = C0 + s * (C1 + s * (C2 + s * C3))
            dv = C1 + s * (2 * C2 + 3 * s * C3)
            with np.errstate(invalid="ignore", divide="ignore"):
                s = np.clip(np.where(dv != 0, s - v / dv, s), u0, u1)
        ta, tb = T[j] + u0 * h[j], T[j] + u1 * h[j]
        guess = T[j] + s * h[j]
        sign = np.where(up[piece, z, c], 1, -1)
        order = np.argsort(guess, kind="stable")
        return row[order], j[order], ta[order], tb[order], guess[order], sign[order]

    # -------------------------------------------------------------- main loop
    def run(self, p: ParameterSet, x0, t0: float, d0, w_ref: float, *, t_end: float = math.inf,
            sections: int | None = None, record: bool = True, log_outputs: bool = True,
            quadratures: bool = True, final_section: bool = False):
        """Integrate from ``(t0, x0, d0)`` until ``t_end`` or the ``sections``-th
        Poincare section (start of a mesh cycle of the first mesh).

        Returns ``(t, x, d, events, sections)``: samples (grid points and both
        sides of every event), the event log (mode changes always, output
        events if ``log_outputs``), and per section ``(t, x, integrals of the
        quadratures since the previous section; zeros with ``quadratures=False``,
        which integrates none)``; with ``final_section`` the end at ``t_end``
        closes a last entry (so the quadratures cover the whole run).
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
            X, Q = self._integrate(x, t, h, d, pv, w_ref, quadratures)
            T = t + h * self._tau
            A = fast(self._f_grid, self)(T[None, :], X, pv, d, w_ref)
            i = 0
            G, Gd = A[i:i + ng], A[i + ng:i + 2 * ng]; i += 2 * ng
            E, Ed = A[i:i + ne], A[i + ne:i + 2 * ne]
            win = self._Window(self, T, np.vstack([X, Q]), d, pv, w_ref)
            best = self._first_crossing(act, T, G, Gd, win, masked)
            t_stop = T[-1] if best is None else best[1]
            if log_outputs and ne:
                self._log_outputs(T, E, Ed, win, t, t_stop, d, events, (ts, xs, ds) if record else None)
            if best is None:
                if record:
                    ts.extend(T[1:]); xs.extend(X[:, 1:].T); ds.extend([d.copy()] * (len(T) - 1))
                t, x = T[-1], X[:, -1].copy()
                qsum += Q[:, -1]
                continue
            # mode change at the located crossing
            j, te, entry, ye = best
            xe = ye[:nx].copy()
            qsum += ye[nx:]
            if record:
                ts.extend(T[1:j + 1]); xs.extend(X[:, 1:j + 1].T); ds.extend([d.copy()] * j)
                ts.append(te); xs.append(xe.copy()); ds.append(d.copy())
            d_before = d  # the mode before this event (a cascade may pass through more)
            t, x = te, xe
            d, masked = self._switch(p, w_ref, te, xe, d, entry, events, (ts, xs, ds) if record else None)
            ev_count, ev_budget_t = self._count_change(ev_count, ev_budget_t, te, xe, d, entry, pitch_time)
            if m.meshes and d[0] != d_before[0]:
                secs.append((te, xe.copy(), qsum.copy()))
                qsum = np.zeros(nq)
                n_sec += 1
                if sections is not None and n_sec >= sections:
                    break
        if final_section and t >= t_end - 1e-15:
            secs.append((t, x.copy(), qsum.copy()))
        order = np.argsort(np.array(ts), kind="stable")  # output events were logged out of order
        events.sort(key=lambda e: e.t)
        return (np.array(ts)[order], np.array(xs)[order], np.array(ds)[order], events, secs)

    def _first_crossing(self, act, T, G, Gd, win, masked):
        """The earliest located crossing of the active guards ``act`` on a
        window's grid (the flank ``masked`` just crossed excluded until its
        time): ``(interval, time, entry, state and quadratures)``, or None."""
        if not act:
            return None
        arows = np.array([gi for gi, _, _, _ in act])
        r, j, ta, tb, guess, _ = self._brackets(T, G[arows], Gd[arows], [dr for _, dr, _, _ in act])
        if masked and r.size:
            keep = ~((arows[r] == masked[0]) & (guess <= masked[1]))
            r, j, ta, tb, guess = r[keep], j[keep], ta[keep], tb[keep], guess[keep]
        if not r.size:
            return None
        te, Ye, ok = self._locate(self._f_g2, arows[r], win, G, Gd, j, ta, tb, guess)
        if not ok.any():
            return None
        c = int(np.flatnonzero(ok)[np.argmin(te[ok])])
        return int(j[c]), float(te[c]), act[r[c]], Ye[:, c].copy()

    def _log_outputs(self, T, E, Ed, win, t, t_stop, d, events, rec):
        """Log the output events of a window in ``(t, t_stop]`` (mode ``d``),
        their samples recorded in ``rec = (ts, xs, ds)`` unless None.  A
        window ignores a crossing within 1e-15 s after its start, so it keeps
        one within 1e-15 s after its end (a marker at a mode change, late by
        round-off, is logged once)."""
        nx = self.model.nx
        r, j, ta, tb, guess, sg = self._brackets(T, E, Ed, self.ev_dirs)
        t_keep = t_stop + 1e-15
        tb = np.minimum(tb, t_keep)
        keep = (guess > t + 1e-15) & (ta < tb) & (guess <= t_keep)
        r, j, ta, tb, guess, sg = r[keep], j[keep], ta[keep], tb[keep], guess[keep], sg[keep]
        if not r.size:
            return
        tl, Yl, ok = self._locate(self._f_e2, r, win, E, Ed, j, ta, tb, guess)
        tl = np.minimum(tl, t_stop)  # late by round-off only: at the mode change itself
        mode = self.model.mode_name(d)
        for c in np.flatnonzero(ok & (tl > t + 1e-15)):
            events.append(_event(tl[c], self.ev_kinds[r[c]], Yl[:nx, c], mode, sg[c]))
            if rec is not None:
                rec[0].append(float(tl[c])); rec[1].append(Yl[:nx, c].copy()); rec[2].append(d.copy())

    def _count_change(self, count, since, te, xe, d, entry, pitch_time):
        """Count a mode change against ``max_events_per_period``: more within
        two mesh periods is chattering, a SolverError; returns the counter
        and the time it counts from."""
        o = self.opts
        count += 1
        if count <= o.max_events_per_period:
            return count, since
        if te - since < 2 * pitch_time:
            raise SolverError(
                f"more than {o.max_events_per_period} mode changes within two mesh periods "
                f"(chattering contact near separation?); last event {entry[2]}. Try a larger "
                f"backlash, more mesh damping c_m, or raise max_events_per_period",
                t=te, mode=self.model.mode_name(d), state=xe)
        return 0, te

    def _switch(self, p, w_ref, te, xe, d, entry, events, rec):
        """The mode change of the active-guard ``entry`` ``(guard, direction,
        kind, new mode)`` at the located ``(te, xe)``: logged, the after-side
        sample recorded (``rec = (ts, xs, ds)`` or ``None``), and the cascade
        of guards of the new mode already at or past zero.  Returns the new
        mode and the mask ``(guard, until)`` of the flank just crossed."""
        m, o = self.model, self.opts
        gi, direc, kind, nd = entry
        d_old, d = d, np.asarray(nd, float)
        events.append(_event(te, kind, xe, m.mode_name(d_old) + "->" + m.mode_name(d), direc, gi, d))
        if rec is not None:
            rec[0].append(te); rec[1].append(xe.copy()); rec[2].append(d.copy())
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
            if rec is not None:
                rec[2][-1] = d.copy()  # the zero-duration mode leaves no sample
            masked = (gj, masked[1])
        return d, masked

    def _spacing(self, pitch_time, t, x, pv, d, w_ref):
        """Grid spacing: ``points_per_period`` per mesh period and
        ``points_per_oscillation`` per period of the fastest oscillatory mode
        of the linearised flow at the start (overdamped modes do not count)."""
        o = self.opts
        spacing = pitch_time / o.points_per_period if self.model.meshes else math.inf
        lam = np.linalg.eigvals(fast(self.model.f_jac, self.model)(t, x, pv, d, w_ref))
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


#: mesh periods one simulate() call integrates at most (the samples of
#: each are recorded: ~0.2 MB a period for paper_4dof, 2 GB in all)
MAX_SIMULATE_CYCLES = 10_000


def simulate(model, p: ParameterSet, t_end: float, options: SolverOptions = SolverOptions(), *,
             x0=None, output_events: Sequence[OutputEvent] = (), extra_outputs: dict | None = None) -> Solution:
    """Transient from the static equilibrium (or ``x0``) over ``[0, t_end]`` s.

    ``t_end`` is refused outside ``(0, MAX_SIMULATE_CYCLES mesh periods]``
    and ``x0`` unless it holds ``model.nx`` finite numbers, before any work."""
    from ..model.hybrid import check_call
    wall = _time.perf_counter()
    check_call(model, p, "simulate")
    checks.number("simulate", "t_end", t_end, lo=0, lo_open=True, unit="s")
    checks.instance("simulate", "options", options, SolverOptions, "mgtool.SolverOptions(...)")
    if x0 is not None:
        try:
            x0 = checks.vector("simulate", "x0", x0, size=model.nx).reshape(model.nx)
        except ParameterError as e:
            raise type(e)(f"simulate: x0 must hold {model.nx} finite numbers (the states "
                          f"{', '.join(model.state_names)}), got {checks.shown(x0)}") from None
    sim = Simulator(model, options, output_events, extra_outputs)
    w = operating_speed(model, p)
    pitch = sim._pitch_time(p, w) if model.meshes else None
    if pitch and t_end > MAX_SIMULATE_CYCLES * pitch:
        raise ParameterError(f"simulate: t_end = {t_end:g} s is {t_end / pitch:.3g} mesh periods of "
                             f"{pitch:.4g} s; at most {MAX_SIMULATE_CYCLES:,} are integrated in one call "
                             f"(~1 ms each, with every sample recorded): simulate in pieces (x0=)")
    x = static_equilibrium(model, p, w) if x0 is None else x0
    d = model.initial_mode(x, p, 0.0, w)
    run = sim.run(p, x, 0.0, d, w, t_end=t_end)
    stats = {"integrator_calls": sim.calls, "steps": sim.steps, "wall_time": _time.perf_counter() - wall}
    return Solution.from_run(sim, p, w, run, "ok", f"integrated to t = {t_end:g} s", stats)


class _CallableModule(type(math)):
    """``mgtool.solve.simulate`` is this module; called, it is :func:`simulate`
    (``from mgtool import simulate`` gave the function before the package's
    imports became lazy, and a submodule import binds the module there)."""

    def __call__(self, *args, **kwargs):
        return simulate(*args, **kwargs)


import sys as _sys  # noqa: E402

_sys.modules[__name__].__class__ = _CallableModule
