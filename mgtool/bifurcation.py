"""Brute-force bifurcation diagrams on the mesh-cycle Poincare section.

A parameter is swept up (``forward``) and down (``backward``); at every value
the motion starts from the attractor of the previous value (its last section
state, carried over as the deviation from the static equilibrium; the first
value, and the one after a failure, start from the static equilibrium), runs
``transient_cycles`` mesh cycles, then ``record_cycles`` section states are
kept.  The smallest ``k <= max_period`` with ``y_{i+k} = y_i`` for all kept
states (to ``tol`` of each coordinate's range over the kept states) is the
period; without one the motion is called non-periodic and, if asked, the
largest Lyapunov exponent of the section map is estimated from products of
its Jacobians (:meth:`mgtool.periodic.PeriodicSolver.monodromy`, saltation
matrices at the contact changes included) along the attractor, renormalised
each cycle, per second of motion.  Forward and backward sweeps differ where
attractors coexist (hysteresis).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import MgtoolError, ParameterError
from .motor import operating_speed
from .params import ParameterSet
from .periodic import PeriodicSolver
from .simulate import SolverOptions, static_equilibrium


@dataclass(frozen=True)
class SweepPoint:
    """One parameter value of a sweep.

    ``sections``: kept section states (``record_cycles x dim``, coordinates
    ``PeriodicSolver.coordinate_names``); ``period``: mesh cycles, 0 when
    non-periodic within ``max_period``; ``lyapunov``: largest Lyapunov
    exponent (1/s; NaN if not computed); ``contact_changes``: mode changes at
    the flanks per recorded cycle; ``error``: why the value failed ("" if not).
    """
    value: float
    direction: str
    sections: np.ndarray
    period: int
    lyapunov: float
    contact_changes: float
    mean_cycle_time: float
    error: str = ""


def detect_period(Y: np.ndarray, tol: float, max_period: int, scale: np.ndarray) -> int:
    """Smallest k with ``Y[i+k] == Y[i]`` for every kept i, to ``tol`` x ``scale``
    (each coordinate's range within the cycles), else 0."""
    for k in range(1, max_period + 1):
        if len(Y) <= 2 * k:
            break
        if np.max(np.abs(Y[k:] - Y[:-k]) / scale) < tol:
            return k
    return 0


def lyapunov(ps: PeriodicSolver, p: ParameterSet, y, w: float, cycles: int,
             scale: np.ndarray, burn_in: int = 10) -> float:
    """Largest Lyapunov exponent (1/s) of the section map along the motion from
    ``y``: tangent vector in coordinates scaled by ``scale``, renormalised every
    cycle; the first ``burn_in`` cycles align it and are not counted."""
    v = np.ones(len(y)) / math.sqrt(len(y))
    total, t = 0.0, 0.0
    for i in range(burn_in + cycles):
        y_next, T, run = ps.poincare(p, y, w, 1)
        _, J, _, _ = ps.monodromy(p, run, w, 1)
        v = (J @ (v * scale)) / scale
        nv = np.linalg.norm(v)
        v /= nv
        if i >= burn_in:
            total += math.log(nv)
            t += T
        y = y_next
    return total / t


def sweep(model, base: ParameterSet, param: str, values, *, directions=("forward", "backward"),
          transient_cycles: int = 200, record_cycles: int = 64, max_period: int = 16,
          tol: float = 1e-6, lyapunov_cycles: int = 0, options: SolverOptions = SolverOptions(),
          solver: PeriodicSolver | None = None) -> list[SweepPoint]:
    """Brute-force sweep of ``param`` over ``values`` (see the module docstring)."""
    if param not in base:
        raise ParameterError(f"unknown parameter {param!r}; parameters: {', '.join(base)}")
    bad = [d for d in directions if d not in ("forward", "backward")]
    if bad:
        raise ParameterError(f"directions {bad}: use 'forward' and/or 'backward'")
    ps = solver or PeriodicSolver(model, options)
    vals = np.sort(np.asarray(values, float))
    out = []
    for direction in directions:
        seq = vals if direction == "forward" else vals[::-1]
        y, dev = None, None
        for v in seq:
            p = base.replace(**{param: float(v)})
            try:
                w = operating_speed(model, p)
                nominal = ps.to_section(p, static_equilibrium(model, p, w), w)
                # start from the previous attractor, carried over as the deviation
                # from the static equilibrium (speeds scale with the new value)
                y = nominal if dev is None else nominal + dev
                done = 0
                while done < transient_cycles:  # in chunks, to stop a run-away early
                    n = min(10, transient_cycles - done)
                    x = ps.to_state(p, y, w)
                    d = model.initial_mode(x, p, 0.0, w)
                    _, _, _, _, secs = ps.sim.run(p, x, 0.0, d, w, sections=n, record=False,
                                                  log_outputs=False)
                    # restart at t = 0 from the section state (the map's convention)
                    y = ps.to_section(p, secs[-1][1], w)
                    _check_bounded(ps, y, nominal, v, param)
                    done += n
                Y, n_contact, t_total, scale = [y], 0, 0.0, None
                for _ in range(record_cycles - 1):
                    y, T, run = ps.poincare(p, y, w, 1)
                    _check_bounded(ps, y, nominal, v, param)
                    n_contact += sum(1 for e in run[5] if e.kind.endswith(("separation", "contact")))
                    t_total += T
                    sc = ps._scale(run[3], p, w)
                    scale = sc if scale is None else np.maximum(scale, sc)
                    Y.append(y)
                Y = np.array(Y)
                dev = Y[-1] - nominal
                k = detect_period(Y, tol, max_period, scale)
                lam = math.nan
                if k == 0 and lyapunov_cycles > 0:
                    lam = lyapunov(ps, p, Y[-1], w, lyapunov_cycles, scale)
                out.append(SweepPoint(float(v), direction, Y, k, lam,
                                      n_contact / max(record_cycles - 1, 1),
                                      t_total / max(record_cycles - 1, 1)))
            except MgtoolError as e:
                out.append(SweepPoint(float(v), direction, np.zeros((0, len(ps.keep))), 0,
                                      math.nan, math.nan, math.nan, str(e)))
                dev = None  # restart the next value from the static equilibrium
    return out


def _check_bounded(ps, y, nominal, v, param):
    """A speed off its nominal value by more than half of it: a run-away."""
    sp = [i for i, nm in enumerate(ps.coordinate_names) if nm.startswith("omega_")]
    dev = np.max(np.abs(y[sp] - nominal[sp]) / np.abs(nominal[sp]))
    if not dev < 0.5:
        raise MgtoolError(f"motion unbounded at {param} = {v:g}: a speed deviates by "
                          f"{dev:.3g} x its nominal value (no bounded attractor reached)")
