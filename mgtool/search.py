"""Critical values by the procedure of Figs. 9-10 (Step 4 of TSPDR).

A margin ``eta(q)`` of a parameter ``q`` is evaluated at seed values; the
next value is found by interpolating the pairs ``(q, eta)`` to ``eta = 0``
(inverse quadratic through the last three, secant through two), in
``log q`` for a positive parameter.  Safeguards: once a sign change (or a
defined/undefined change) is bracketed, every new value must fall inside
the bracket, well away from its ends, else the bracket is bisected; the
search stops when the bracket is narrower than ``xtol`` (relative) or
``|eta| < ftol``.  The whole history is returned, like Table 2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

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
              history: list | None = None, log: bool | None = None) -> CriticalValue:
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

    for _ in range(max_iter):
        br = bracket()
        good = [(q, v) for q, v in hist if not math.isnan(v)]
        if any(abs(v) <= ftol for _, v in good) and ftol > 0:
            q, v = min(good, key=lambda h: abs(h[1]))
            return CriticalValue(name, q, (q, q), tuple(hist), True, f"|{name}| <= {ftol:g} at {q:.6g}")
        if br is not None:
            (a, fa), (b, fb) = br
            xa, xb = _x(a, log), _x(b, log)
            if abs(xb - xa) <= xtol * (1 if log else max(abs(a), abs(b), 1e-300)):
                # the zero lies in [a, b]; interpolate once more when both sides are defined
                if not math.isnan(fa) and not math.isnan(fb) and fa != fb:
                    x0 = xa - fa * (xb - xa) / (fb - fa)
                else:
                    x0 = 0.5 * (xa + xb)
                return CriticalValue(name, _q(x0, log), (a, b), tuple(hist), True,
                                     f"bracket narrower than xtol = {xtol:g} (relative)")
            # interpolation from the defined points nearest the bracket
            near = sorted(good, key=lambda h: abs(_x(h[0], log) - 0.5 * (xa + xb)))[:3]
            x_new = _interpolate([(_x(q, log), v) for q, v in near])
            w = xb - xa
            if x_new is None or not (xa + 0.05 * w < x_new < xb - 0.05 * w):
                x_new = 0.5 * (xa + xb)
            ev(_q(x_new, log))
            continue
        # no bracket yet: extrapolate from the defined points (Fig. 10), stay in range
        if len(good) < 2:
            grid = np.linspace(_x(lo, log), _x(hi, log), 5)
            q_new = next((_q(x, log) for x in grid if _q(x, log) not in cache), None)
            if q_new is None:
                break
            ev(q_new)
            continue
        pts = sorted(good, key=lambda h: abs(h[1]))[:3]
        x_new = _interpolate([(_x(q, log), v) for q, v in pts])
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
