"""Benchmark: one steady state of the paper model, mgtool vs plain scipy.

Run from the repository root::

    python benchmarks/bench_steady_state.py [--J_l 3e-4] [--repeat 3] [--quick]

What is compared
----------------
* mgtool: ``steady_state(model, p)`` with the default ``SolverOptions``
  (CVODES, rtol = atol = 1e-10): run-in from the static equilibrium until the
  mesh-cycle section repeats, then one analysed cycle with every mode change
  and every mesh-force extremum located, plus the exact time means.  Timed
  end to end (including building the integrator; the CasADi model itself is
  built once per process and cached, its build time is printed separately).
* scipy: ``mgtool/reference.py`` (plain numpy RHS, absolute angles, ``mod``
  for the mesh phase, ``if``s for the dead zone) with ``solve_ivp``,
  integrated from the same static equilibrium to the *same* end time
  ``t_transient + period`` that mgtool found (scipy gets the length of the
  run-in for free: it does no periodicity test), ``max_step`` = period / 20
  (without it LSODA steps over the first stiffness ramp from the equilibrium),
  ``atol = rtol * 1e-3``.  Min and max of the mesh force over the last period
  come from the dense output (grid of 2000 points, then a bounded scalar
  minimisation around the grid extremum); only ``solve_ivp`` is timed.

Matched accuracy
----------------
The reference is mgtool at rtol = atol = 1e-12.  The error of a run is
``max(|min - min_ref| / |min_ref|, |max - max_ref| / |max_ref|)``.  Among the
scipy configurations tried, the fastest one whose error is no worse than
mgtool's default run is the matched baseline; the ratio is its wall time over
mgtool's.  If none matches, the most accurate one is reported instead (and
said so).

Timings are wall-clock on whatever else the machine is doing: run it on an
idle machine; the ratio is more stable than the absolute times.
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from mgtool.loading import load_model
from mgtool.reference import paper_rhs
from mgtool.simulate import SolverOptions, static_equilibrium, steady_simulator, steady_state


def rel_err(s, ref):
    return max(abs(s[0] - ref[0]) / abs(ref[0]), abs(s[1] - ref[1]) / abs(ref[1]))


def scipy_run(model, p, ss, method, rtol, n_grid=2000):
    w = ss.operating_speed
    g = np.array([model.ratios(p)[nm] for nm in model.free_bodies])
    x0 = static_equilibrium(model, p, w)
    y0 = np.r_[x0[:4], x0[4:] + g * w]
    f, F = paper_rhs(p)
    t0, P = ss.t_transient, ss.period
    wall = time.perf_counter()
    r = solve_ivp(f, (0.0, t0 + P), y0, method=method, rtol=rtol, atol=rtol * 1e-3,
                  dense_output=True, max_step=P / 20)
    wall = time.perf_counter() - wall
    if not r.success:
        return None
    tt = t0 + np.arange(n_grid) / n_grid * P
    Fs = np.array([F(r.sol(t)) for t in tt])
    ext = []
    for sgn in (1.0, -1.0):
        i = int(np.argmin(sgn * Fs))
        a, b = tt[max(i - 1, 0)], tt[min(i + 1, n_grid - 1)]
        res = minimize_scalar(lambda t: sgn * F(r.sol(t)), bounds=(a, b), method="bounded",
                              options=dict(xatol=1e-14))
        ext.append(sgn * min(res.fun, sgn * Fs[i]))
    return {"method": method, "rtol": rtol, "wall": wall, "nfev": r.nfev, "min": ext[0],
            "max": ext[1]}


def timed_steady(model, p, opts, repeat):
    best, ss = math.inf, None
    for _ in range(repeat):
        t = time.perf_counter()
        ss = steady_state(model, p, opts)
        best = min(best, time.perf_counter() - t)
    return ss, best


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--J_l", type=float, default=3e-4, help="load inertia (kg m^2)")
    ap.add_argument("--repeat", type=int, default=3, help="repetitions of the fast runs (best of)")
    ap.add_argument("--quick", action="store_true", help="skip the slow scipy methods")
    args = ap.parse_args(argv)

    t = time.perf_counter()
    model = load_model("paper_4dof")
    t_build = time.perf_counter() - t
    p = model.default_params().replace(J_l=args.J_l)
    print(f"paper_4dof, J_l = {args.J_l:g} kg m^2; model build (once per process) {t_build:.3f} s")

    ref, t_ref = timed_steady(model, p, SolverOptions(rtol=1e-12, atol=1e-12), 1)
    R = ref.summary()
    ref_mm = (R["min"], R["max"])
    print(f"reference  mgtool rtol=atol=1e-12: min {R['min']:.9f} N  max {R['max']:.9f} N  "
          f"({t_ref:.3f} s, {ref.solution.stats['steps']} steps)")

    ss, t_mg = timed_steady(model, p, SolverOptions(), args.repeat)
    S = ss.summary()
    e_mg = rel_err((S["min"], S["max"]), ref_mm)
    st = ss.solution.stats
    cycles = ss.periods_run + ss.k_periodic
    print(f"mgtool     default (CVODES rtol=atol=1e-10): min {S['min']:.9f}  max {S['max']:.9f}  "
          f"error {e_mg:.2e}  wall {t_mg:.3f} s (best of {args.repeat})")
    print(f"           {cycles} mesh cycles integrated (run-in {ss.periods_run}, "
          f"t_end = {ss.t_transient + ss.period:.6f} s); {st['steps']} CVODES steps "
          f"({st['steps'] / cycles:.0f} per cycle), {st['integrator_calls']} integrator calls, "
          f"{1e6 * t_mg / st['steps']:.2f} us wall per step")

    # where mgtool's time goes: the CVODES calls vs the Python event machinery
    sim = steady_simulator(model, SolverOptions())
    spent = [0.0]
    integrate = sim._integrate

    def timed_integrate(*a, **k):
        t = time.perf_counter()
        try:
            return integrate(*a, **k)
        finally:
            spent[0] += time.perf_counter() - t
    sim._integrate = timed_integrate
    t = time.perf_counter()
    steady_state(model, p, SolverOptions(), simulator=sim)
    t_all = time.perf_counter() - t
    print(f"           of which {spent[0]:.3f} s of {t_all:.3f} s inside the CVODES calls "
          f"({100 * spent[0] / t_all:.0f} %), the rest event bracketing/location and bookkeeping")
    # mgtool's own accuracy/cost curve
    for rtol in (1e-8, 1e-9):
        s2, t2 = timed_steady(model, p, SolverOptions(rtol=rtol, atol=rtol), args.repeat)
        S2 = s2.summary()
        print(f"mgtool     rtol=atol={rtol:.0e}: error {rel_err((S2['min'], S2['max']), ref_mm):.2e}  "
              f"wall {t2:.3f} s, {s2.solution.stats['steps']} steps")

    plan = [("LSODA", r) for r in (1e-9, 1e-10, 1e-11, 1e-12, 1e-13)]
    if not args.quick:
        plan += [("BDF", r) for r in (1e-11, 1e-12, 1e-13)]
        plan += [("Radau", r) for r in (1e-10, 1e-11, 1e-12)]
        plan += [("DOP853", r) for r in (1e-10, 1e-12)]
    runs = []
    print(f"\n{'scipy':8s} {'rtol':>7s} {'wall [s]':>9s} {'nfev':>8s} {'error':>9s}  matches?  mgtool speed-up")
    for method, rtol in plan:
        rep = args.repeat if method == "LSODA" else 1
        best = None
        for _ in range(rep):
            r = scipy_run(model, p, ss, method, rtol)
            if r is not None and (best is None or r["wall"] < best["wall"]):
                best = r
        if best is None:
            print(f"{method:8s} {rtol:7.0e}   failed")
            continue
        best["error"] = rel_err((best["min"], best["max"]), ref_mm)
        runs.append(best)
        ok = best["error"] <= e_mg
        print(f"{method:8s} {rtol:7.0e} {best['wall']:9.3f} {best['nfev']:8d} {best['error']:9.2e}  "
              f"{'yes' if ok else 'no ':3s}       {best['wall'] / t_mg:7.2f}x")

    print("\nbaselines at rtol 1e-10 (the brief's LSODA / DOP853 runs):")
    for method in ("LSODA", "DOP853"):
        r = next((r for r in runs if r["method"] == method and r["rtol"] == 1e-10), None)
        if r:
            print(f"  {method:7s} wall {r['wall']:.3f} s, error {r['error']:.2e} "
                  f"(mgtool {e_mg:.2e}); mgtool is {r['wall'] / t_mg:.2f}x faster")
    matched = [r for r in runs if r["error"] <= e_mg]
    if matched:
        m = min(matched, key=lambda r: r["wall"])
        print(f"\nmatched accuracy: scipy {m['method']} rtol {m['rtol']:.0e}, error {m['error']:.2e} "
              f"<= mgtool {e_mg:.2e}; wall {m['wall']:.3f} s vs mgtool {t_mg:.3f} s")
        print(f"RATIO (scipy / mgtool wall time) = {m['wall'] / t_mg:.2f}  (issue target: >= 50)")
    else:
        m = min(runs, key=lambda r: r["error"])
        print(f"\nno scipy configuration reached mgtool's error {e_mg:.2e}; the most accurate is "
              f"{m['method']} rtol {m['rtol']:.0e} (error {m['error']:.2e}, {m['wall']:.3f} s)")
        print(f"RATIO (scipy / mgtool wall time, scipy less accurate) = {m['wall'] / t_mg:.2f}  "
              f"(issue target: >= 50)")


if __name__ == "__main__":
    main()
