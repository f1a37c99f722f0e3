"""Through the folds of a response curve: pseudo-arclength continuation of
the period-1 orbit on the steady state's section map, with the turning
points (folds, the jumps of a sweep) located.

Unknowns ``v = (u, m)``: the orbit's section state in the co-rotating frame
(frame-free deviations from the rigid rotation at the operating speed,
:class:`mgtool.solve.section.SectionCoordinates`) divided by the orbit's
ranges, and the parameter divided by the curve's range.  The residual is
``G = (P(y) - y) / ranges`` on the mode-free section map ``P``
(:class:`mgtool.solve.section.SectionMap`: one CVODES call a section), the
steady state's own map and residual, so a branch point is converged to the
steady-state tolerance as a steady state is.  ``G_u`` is the map's Jacobian
along the orbit (saltation at the contact changes), ``G_m`` a one-sided
difference.  Predictor: the tangent, the null vector of ``[G_u G_m]``
(Keller's pseudo-arclength method: H. B. Keller, "Numerical solution of
bifurcation and nonlinear eigenvalue problems", in Applications of
Bifurcation Theory, Academic Press, 1977, 359-384); corrector: chord Newton
on ``G = 0`` and the arclength condition with the last point's matrix
(Broyden updates), full Newton from the same prediction where it fails.
Each branch point is then verified and analysed on the event-located flow
(:func:`mgtool.study.response_point.analyse_orbit`), stable or not.

A fold is where the tangent's parameter component changes sign between two
points.  It is located by regula falsi on that component along the chord
between them, each trial point corrected onto the branch: near the turning
point the parameter is quadratic in the arclength, so the error of the
located value is second order in that of the arclength.

From the last point of a sweep before its jump the branch is followed in the
sweep's direction; it stops once it has turned twice and passed the sweep's
next point (the loop closed: lower branch, fold, unstable middle branch,
fold, upper branch), when no fold comes within two grid steps (a steep
change, not a jump), when it leaves the curve's range, or after
``max_steps`` steps.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..errors import MgtoolError
from ..solve.section import _section_map
from .response_point import Context, analyse_orbit

#: corrector iterations at most, and the easy step after which ds grows
CORRECTOR_ITERATIONS, EASY = 8, 5
#: arclength steps (scaled units): start, least, most; growth after an easy step
DS_MIN, DS_MAX, DS_GROW = 1e-5, 1.0, 1.5
#: the tangent's turn over a step (cosine) below which the next step is
#: halved, and above which an easy step lets it grow (the branch's bends are
#: followed with points as close as its curvature asks)
TURN_SHRINK, TURN_GROW = 0.95, 0.995
#: the corrector gives up after STALLS iterates in a row that keep above
#: STALL_RATIO of the residual before them (above STALL_ABOVE tol; below, the
#: map's noise decides; the caller then halves the step).  Measured on the
#: paper model's loop at 200 points: 15 of 108 correctors ran their 8
#: iterations without converging, most of them stuck from the second on;
#: with the rule 80 -> 76 steps, the folds the same to 1e-6 rad/s
STALLS, STALL_RATIO, STALL_ABOVE = 2, 0.9, 100.0
#: relative step of the parameter difference G_m
DM_REL = 1e-6
#: branch points in a row that may fail the event-located verification (0: the
#: first stops it; near a grazing contact the mode-free map and the
#: event-located flow part, and past that point the map is not to be trusted)
MAX_MISSES = 0
#: regula falsi iterations on a fold, and its tolerance (fraction of the range)
FOLD_ITERATIONS, FOLD_TOL = 6, 1e-10


class BranchResult:
    """The continued branch: ``points`` (:class:`Point`, sweep ``"branch"``),
    ``folds`` (dicts: ``value``, ``point``, ``multiplier``, ``bracket``,
    ``test_residual``, ``iterations``), ``message``, ``steps``, ``cpu_time``,
    ``unverified`` (branch points left out: they did not close on the
    event-located flow)."""

    def __init__(self):
        self.points, self.folds, self.message, self.steps, self.cpu_time = [], [], "", 0, 0.0
        self.unverified = 0


class _Problem:
    def __init__(self, ctx: Context, s_y, s_q):
        self.ctx, self.s_y, self.s_q = ctx, np.asarray(s_y, float), float(s_q)
        self.maps = 0
        self.last = None  # (v, G(v)) of the last evaluation while the map holds its orbit
        self._derivs = None  # the derivatives at the last evaluated point, once taken

    def _at(self, m):
        p = self.ctx.params(m * self.s_q)
        w, coords, ncyc = self.ctx.frame(p)
        return p, w, coords, _section_map(self.ctx.sim, ncyc)

    def y(self, v):
        p, w, coords, _ = self._at(v[-1])
        return coords.to_section(coords.E @ (v[:-1] * self.s_y), w)

    def G(self, v, jac=False):
        """The scaled residual at ``v``; with ``jac`` also ``[G_u G_m]`` and
        the map's Jacobian in section coordinates."""
        p, w, coords, smap = self._at(v[-1])
        y = coords.to_section(coords.E @ (v[:-1] * self.s_y), w)
        y1, _, _ = smap(p, w, coords, y)
        self.maps += 1
        g = (y1 - y) / self.s_y
        self.last, self._derivs = (v, g), None  # the point whose orbit the map holds (for derivatives)
        if not jac:
            return g, None, None
        return (g,) + self.derivatives()

    def G_u(self):
        """``G_u`` and the map's Jacobian at the last evaluated point, from its
        orbit, which the map still holds (no integration)."""
        if self.last is None:
            raise RuntimeError("G_u needs the orbit of the last evaluated point: evaluate G there first")
        v, g = self.last
        p, w, coords, smap = self._at(v[-1])
        J = smap.jacobian(p, w, coords)
        return (J - np.eye(len(g))) * (self.s_y[None, :] / self.s_y[:, None]), J

    def derivatives(self):
        """``[G_u G_m]`` and the map's Jacobian at the last evaluated point
        (no evaluation of ``G`` there again; one more map for ``G_m``; asked
        again before the next ``G``, the same)."""
        if self.last is None and self._derivs is not None:
            return self._derivs
        Gu, J = self.G_u()
        v, g = self.last
        h = DM_REL * max(abs(v[-1]), 1.0)
        gh = self.G(np.r_[v[:-1], v[-1] + h])[0]
        self.last = None  # the map holds the orbit at v + h now: no G_u until the next G
        self._derivs = (np.column_stack([Gu, (gh - g) / h]), J)
        return self._derivs


def _tangent(A, t_prev):
    """The unit null vector of ``A`` (n x n+1) on the side of ``t_prev``."""
    t = np.linalg.solve(np.vstack([A, t_prev]), np.r_[np.zeros(A.shape[0]), 1.0])
    t /= np.linalg.norm(t)
    return t if t @ t_prev > 0 else -t


def _correct(pb: _Problem, v_pred, normal, B, tol, fresh: bool = False):
    """Newton from ``v_pred`` on ``G = 0`` and ``normal . (v - v_pred) = 0``:
    the bordered matrix ``B`` improved by Broyden updates along the steps
    (C. G. Broyden, Math. Comp. 19 (1965) 577-593; the arclength row is
    linear, so its row stays exact), or ``fresh``: full Newton, the matrix of
    every iterate (across a contact change the map's Jacobian jumps).  The
    converged point and its iterations (None where it does not converge or
    runs off, or after ``STALLS`` iterates in a row that keep above
    ``STALL_RATIO`` of the residual before them, while it is above
    ``STALL_ABOVE`` tol: the step is then halved, as after a failure).  The
    converged point is within ``10 tol`` of the last
    evaluated one, whose orbit the map still holds (``pb.derivatives()``)."""
    v = v_pred.copy()
    B = B.copy()
    F_old = dv = None
    n = len(v) - 1
    stalls, err_old = 0, math.inf
    for it in range(1, CORRECTOR_ITERATIONS + 1):
        if fresh:
            g, A, _ = pb.G(v, jac=True)
            B = np.vstack([A, normal])
        else:
            g = pb.G(v)[0]
            if it == 1:  # G_u along the predicted point's own orbit (no integration); G_m kept
                B[:n, :n] = pb.G_u()[0]
        F = np.r_[g, normal @ (v - v_pred)]
        if not fresh and F_old is not None:
            B = B + np.outer(F - F_old - B @ dv, dv) / (dv @ dv)
        dv = np.linalg.solve(B, -F)
        v, F_old = v + dv, F
        if not np.all(np.isfinite(v)) or np.max(np.abs(dv)) > 1.0:
            return None, it
        err = float(np.max(np.abs(g)))
        if err < tol and np.max(np.abs(dv)) < 10 * tol:
            return v, it
        stalls = stalls + 1 if err > STALL_RATIO * err_old and err > STALL_ABOVE * tol else 0
        if stalls >= STALLS:
            return None, it
        err_old = err
    return (v, it) if np.max(np.abs(pb.G(v)[0])) < tol else (None, it)


def continue_through_folds(ctx: Context, a, b, direction: int, lo: float, hi: float, grid_step: float,
                           max_steps: int = 200, progress=None) -> BranchResult:
    """The branch from sweep point ``a`` (the last before a jump to ``b``),
    followed in ``direction`` (+1: increasing parameter) through its folds
    (module docstring).  ``lo``, ``hi``: the curve's range; ``grid_step``:
    the sweep's spacing.  ``progress()`` is called after every step."""
    c0 = time.process_time()
    res = BranchResult()
    s_y = np.maximum(a.scale, b.scale) if b.scale is not None else a.scale
    pb = _Problem(ctx, s_y, hi - lo)
    tol = ctx.tol
    v = np.r_[a.dev / s_y, a.value / pb.s_q]
    try:
        _, A, J = pb.G(v, jac=True)
        t = _tangent(A, np.r_[np.zeros(len(v) - 1), float(direction)])
    except (MgtoolError, np.linalg.LinAlgError) as e:
        res.message = f"the continuation could not start at {ctx.param} = {a.value:.9g}: {e}"
        res.cpu_time = time.process_time() - c0
        return res
    first = analyse_orbit(ctx, a.value, pb.y(v), J)
    res.points.append(first)
    ds = min(0.5 * grid_step / pb.s_q, DS_MAX)
    turns, msg, misses = 0, "", 0
    for step in range(max_steps):
        res.steps = step + 1
        B = np.vstack([A, t])
        while True:
            v_new, its = None, 0
            for fresh in (False, True):
                try:
                    v_new, its = _correct(pb, v + ds * t, t, B, tol, fresh)
                except (MgtoolError, np.linalg.LinAlgError):
                    v_new, its = None, 0
                if v_new is not None:
                    break
                # full Newton from the same prediction once the chord corrector failed,
                # before the step is halved (a contact change between the points: the
                # map's Jacobian jumps there).  Measured on the paper model's loop at
                # 200 points: 595 -> 462 maps, 76 -> 54 steps, 10.8 -> 7.1 s CPU; with
                # full Newton only on steps below 64 DS_MIN, the chord corrector failed
                # 14 times around omega_s = 185.85 rad/s as the step halved
            if v_new is not None:
                break
            ds *= 0.5
            if ds < DS_MIN:
                break
        if v_new is None:
            msg = (f"the corrector failed at {ctx.param} = {v[-1] * pb.s_q:.9g} with steps below {DS_MIN:g} "
                   f"(a grazing contact or a non-smooth turn of the branch)")
            break
        try:
            A_new, J_new = pb.derivatives()  # at the corrector's last evaluation, within 10 tol of v_new
            t_new = _tangent(A_new, t)
        except (MgtoolError, np.linalg.LinAlgError) as e:
            msg = f"stopped at {ctx.param} = {v_new[-1] * pb.s_q:.9g}: {' '.join(str(e).split())}"
            break
        try:
            pt = analyse_orbit(ctx, v_new[-1] * pb.s_q, pb.y(v_new), J_new)
            misses = 0
        except MgtoolError as e:  # on the mode-free map, not closing on the event-located flow (grazing)
            pt, misses = None, misses + 1
            res.unverified += 1
            if misses > MAX_MISSES:
                msg = (f"stopped at {ctx.param} = {v_new[-1] * pb.s_q:.9g}: {MAX_MISSES + 1} branch points in a "
                       f"row do not close on the event-located flow ({' '.join(str(e).split())})")
                break
        if t_new[-1] * t[-1] < 0:
            fold = _locate_fold(ctx, pb, v, t, A, v_new, t_new, tol)
            fold["bracket"] = sorted((float(v[-1] * pb.s_q), float(v_new[-1] * pb.s_q)))
            res.folds.append(fold)
            turns += 1
        if pt is not None:
            res.points.append(pt)
        turn = float(t_new @ t)  # cosine of the tangent's turn over the step
        v, t, A = v_new, t_new, A_new
        if turn < TURN_SHRINK:  # a sharp bend (a fold, a contact change): shorter steps through it
            ds = max(0.5 * ds, DS_MIN)
        elif its <= EASY and turn > TURN_GROW:
            ds = min(ds * DS_GROW, DS_MAX)
        if progress is not None:
            progress()
        q = v[-1] * pb.s_q
        past = (q - a.value) * direction
        if not lo <= q <= hi:
            msg = f"left the range at {ctx.param} = {q:.9g}"
            break
        if turns == 0 and past > 2 * grid_step:
            msg = (f"no fold within two grid steps of {ctx.param} = {a.value:.9g}: the change is steep, not a "
                   f"jump of this branch")
            break
        if turns >= 2 and past > grid_step:
            msg = f"the loop closed: {turns} folds, past the sweep's next point at {ctx.param} = {q:.9g}"
            break
    else:
        msg = f"max_steps = {max_steps} reached at {ctx.param} = {v[-1] * pb.s_q:.9g}"
    res.message = msg
    res.cpu_time = time.process_time() - c0
    return res


def _locate_fold(ctx, pb, v_a, t_a, A_a, v_b, t_b, tol) -> dict:
    """The turning point between branch points ``a`` and ``b`` (their
    tangents' parameter components of opposite signs): regula falsi
    (Illinois) on that component along the chord, each trial corrected onto
    the branch in the plane normal to the chord."""
    chord = v_b - v_a
    h = float(np.linalg.norm(chord))
    e = chord / h
    s0, f0, s1, f1 = 0.0, float(t_a[-1]), h, float(t_b[-1])
    best = (v_b, t_b, None)
    B = np.vstack([A_a, e])
    side = 0
    its = 0
    m_prev = math.inf
    for its in range(1, FOLD_ITERATIONS + 1):
        s = (s0 * f1 - s1 * f0) / (f1 - f0)
        vv, _ = _correct(pb, v_a + s * e, e, B, tol)
        if vv is None:
            break
        A, J = pb.derivatives()
        tv = _tangent(A, t_a)
        f = float(tv[-1])
        best = (vv, tv, J)
        if abs(vv[-1] - m_prev) < FOLD_TOL:
            break
        m_prev = vv[-1]
        if f * f0 > 0:
            s0, f0 = s, f
            if side == -1:
                f1 *= 0.5
            side = -1
        else:
            s1, f1 = s, f
            if side == +1:
                f0 *= 0.5
            side = +1
    vv, tv, J = best
    if J is None:
        _, _, J = pb.G(vv, jac=True)
    mu = np.linalg.eigvals(J)
    crit = complex(mu[int(np.argmin(np.abs(mu - 1.0)))])
    value = float(vv[-1] * pb.s_q)
    out = {"value": value, "multiplier": crit, "test_residual": float(tv[-1]), "iterations": its, "point": None}
    try:
        out["point"] = analyse_orbit(ctx, value, pb.y(vv), J, sweep="fold")
    except MgtoolError as err:
        out["why"] = f"the orbit at the fold was not analysed: {' '.join(str(err).split())}"
    return out
