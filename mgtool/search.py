"""Critical values by the procedure of Figs. 9-10 (Step 4 of TSPDR).

A margin ``eta(q)`` of a parameter ``q`` is evaluated at seed values; the
next value is found by interpolating the pairs ``(q, eta)`` to ``eta = 0``
(Fig. 10: secant through the two values nearest to zero, in ``log q`` for a
positive parameter, the step limited to twice their spread).  Once a sign
change is bracketed the search cannot wander off: with both ends defined it
is Brent's method inside the bracket; where the margin is undefined on one
side (Table 2's "-") a secant from the defined side is accepted only well
inside the bracket, else the bracket is bisected.  The search stops when
the bracket is narrower than ``xtol`` (relative) or ``|eta| < ftol``.  The
whole history is returned, like Table 2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from scipy.optimize import brentq

from .errors import SearchError


@dataclass(frozen=True)
class CriticalValue:
    """Result of one search: the value, its bracket and the history."""
    name: str
    value: float  # nan if no zero in range
    bracket: tuple
    history: tuple  # ((q, eta), ...) in evaluation order
    converged: bool
    message: str

    def as_dict(self):
        return {"name": self.name, "value": self.value, "bracket": list(self.bracket),
                "history": [list(h) for h in self.history], "converged": self.converged,
                "message": self.message}


def _x(q, log):
    return math.log(q) if log else q


def _q(x, log):
    return math.exp(x) if log else x


def find_zero(f: Callable[[float], float], seeds: Sequence[float], lo: float, hi: float, *,
              name: str = "eta", xtol: float = 1e-5, ftol: float = 0.0, max_iter: int = 40,
              history: list | None = None, log: bool | None = None,
              max_extrapolations: int = 4) -> CriticalValue:
    """Zero of ``f`` in ``[lo, hi]`` by safeguarded interpolation from ``seeds``.

    ``f(q)`` returns the margin, or ``nan`` where it is undefined (then the
    side of the bracket on which ``nan`` lies is treated as "past the
    critical value").  ``history`` may hold evaluations already made
    (``(q, eta)`` pairs), which are reused.
    """
    if not (lo < hi):
        raise SearchError(f"search range {lo:g}:{hi:g} is empty; give LO < HI")
    log = (lo > 0) if log is None else log
    hist = list(history or [])
    cache = {q: v for q, v in hist}

    def ev(q):
        if q not in cache:
            cache[q] = float(f(q))
            hist.append((q, cache[q]))
        return cache[q]

    for s in seeds:
        if not (lo <= s <= hi):
            raise SearchError(f"seed {s:g} outside the search range {lo:g}:{hi:g}")
        ev(s)

    def sign(v):
        return 0 if math.isnan(v) else (1 if v > 0 else -1)

    def bracket():
        pts = sorted((q, v) for q, v in hist if lo <= q <= hi)
        for (q0, v0), (q1, v1) in zip(pts, pts[1:]):
            s0, s1 = sign(v0), sign(v1)
            if s0 > 0 and s1 <= 0 or s0 < 0 and s1 > 0:
                return (q0, v0), (q1, v1)
        return None

    n_extra = 0
    for _ in range(max_iter):
        br = bracket()
        good = [(q, v) for q, v in hist if not math.isnan(v)]
        if any(abs(v) <= ftol for _, v in good) and ftol > 0:
            q, v = min(good, key=lambda h: abs(h[1]))
            return CriticalValue(name, q, (q, q), tuple(hist), True, f"|{name}| <= {ftol:g} at {q:.6g}")
        if br is not None:
            (a, fa), (b, fb) = br
            xa, xb = _x(a, log), _x(b, log)
            width_tol = xtol * (1 if log else max(abs(a), abs(b), 1e-300))
            if abs(xb - xa) <= width_tol:
                # the zero lies in [a, b]; interpolate once more when both sides are defined
                if not math.isnan(fa) and not math.isnan(fb) and fa != fb:
                    x0 = xa - fa * (xb - xa) / (fb - fa)
                else:
                    x0 = 0.5 * (xa + xb)
                return CriticalValue(name, _q(x0, log), (a, b), tuple(hist), True,
                                     f"bracket narrower than xtol = {xtol:g} (relative)")
            if not math.isnan(fa) and not math.isnan(fb):
                # both sides defined: Brent's method (superlinear, never leaves the bracket)
                def g(x):
                    v = ev(_q(x, log))
                    if math.isnan(v):
                        raise _Undefined
                    return v
                try:
                    brentq(g, xa, xb, xtol=0.5 * width_tol, rtol=1e-15, maxiter=max_iter)
                except (_Undefined, RuntimeError):
                    pass
                continue
            # one side undefined: secant from the defined side, else bisection
            side = [(q, v) for q, v in good if (q <= a if math.isnan(fb) else q >= b)]
            side = sorted(side, key=lambda h: abs(_x(h[0], log) - (xa if math.isnan(fb) else xb)))[:2]
            x_new = _interpolate([(_x(q, log), v) for q, v in side]) if len(side) == 2 else None
            w = xb - xa
            if x_new is None or not (xa + 0.05 * w < x_new < xb - 0.05 * w):
                x_new = 0.5 * (xa + xb)
            ev(_q(x_new, log))
            continue
        # no bracket yet: extrapolate from the defined points (Fig. 10), stay in range
        n_extra += 1
        if n_extra > max_extrapolations:
            break
        if len(good) < 2:
            grid = np.linspace(_x(lo, log), _x(hi, log), 5)
            q_new = next((_q(x, log) for x in grid if _q(x, log) not in cache), None)
            if q_new is None:
                break
            ev(q_new)
            continue
        # secant through the two defined points nearest to zero (Fig. 10);
        # an extrapolation step is limited to twice the spread of those points
        pts = sorted(good, key=lambda h: abs(h[1]))[:2]
        x_new = _interpolate([(_x(q, log), v) for q, v in pts])
        if x_new is not None:
            x1, x2 = _x(pts[0][0], log), _x(pts[1][0], log)
            span = 2 * abs(x1 - x2)
            x_new = min(max(x_new, x1 - span), x1 + span)
        xs = [_x(q, log) for q, _ in hist]
        if x_new is None or not (_x(lo, log) <= x_new <= _x(hi, log)) or \
                min(abs(x_new - x) for x in xs) < 1e-12:
            # step to the largest unexplored gap
            allx = sorted(set(xs) | {_x(lo, log), _x(hi, log)})
            gaps = [(b - a, 0.5 * (a + b)) for a, b in zip(allx, allx[1:])]
            width, x_new = max(gaps)
            if width < 1e-3 * (_x(hi, log) - _x(lo, log)):
                break
        ev(_q(x_new, log))
    seen = ", ".join(f"{q:.4g}: {v:.4g}" for q, v in sorted(hist))
    return CriticalValue(name, math.nan, (lo, hi), tuple(hist), False,
                         f"{name} has no zero in {lo:g}:{hi:g} (margins seen: {seen})")


class _Undefined(Exception):
    """The margin is undefined inside the bracket (Brent cannot go on)."""


def _interpolate(pts):
    """Zero of the inverse interpolant through (x, f) pairs (3: quadratic, 2: secant)."""
    pts = [(x, f) for x, f in pts if not math.isnan(f)]
    if len(pts) >= 3:
        (x0, f0), (x1, f1), (x2, f2) = pts[:3]
        if len({f0, f1, f2}) == 3:
            # inverse quadratic interpolation (x as a function of f at f = 0)
            return (x0 * f1 * f2 / ((f0 - f1) * (f0 - f2)) + x1 * f0 * f2 / ((f1 - f0) * (f1 - f2))
                    + x2 * f0 * f1 / ((f2 - f0) * (f2 - f1)))
    if len(pts) >= 2:
        (x0, f0), (x1, f1) = pts[:2]
        if f1 != f0:
            return x1 - f1 * (x1 - x0) / (f1 - f0)
    return None
