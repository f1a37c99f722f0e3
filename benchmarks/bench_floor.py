"""Benchmark: mgtool's steady-state work in *floor periods*.

The floor is measured here, in this process: one mesh period of the paper
model integrated by raw CasADi CVODES in **one call**, with the same
right-hand side (the model's own equations, the discrete state computed from
the state inside the right-hand side) and the same tolerances as mgtool's
defaults (``SolverOptions()``: rtol 1e-10, atol 1e-10 on states scaled by
1e-6 rad and 1e-3 rad/s), from a state on the steady orbit, over the steady
period.  Every figure is then printed as a multiple of that time, so the
numbers are comparable across machines (and on a busy machine, where both
slow down together).

Run from the repository root::

    python benchmarks/bench_floor.py [--repeat 5] [--sweep] [--critical]

Figures (the current targets in brackets; the first ones, met, in parentheses):

* cold steady state at J_l = 3e-4 [<= 3] (<= 6) and 7.5e-3 (tooth separation) [<= 6] (<= 10):
  ``steady_state(model, p)`` from the static equilibrium, simulator compiled
  beforehand (the compile time is printed apart);
* warm steady state from a neighbour 1 % away (its section state and
  Jacobian) [<= 2] (<= 3); and from the start a sweep step has (the parabola
  through the three points 1 % apart before it on its grid line, the
  sweep's predictor), for comparison;
* ``MarginAnalysis(model).margins(p)``, cold [<= 8];
* the post-processing of a sweep point on its steady state
  (``tspdr.evaluate`` and ``SteadyState.summary``), in ms [<= 2 ms];
* ``--sweep``: the 400-point sweep, steady + margins, 2 workers [<= 500] (<= 1000);
* ``--critical``: the full Table 2 search (``mgtool critical``) [<= 150] (<= 250);
* the run-in (``method="run_in"``) for comparison.

Timing.  In-process figures are measured in CPU time of this process
(``time.process_time``), which a busy machine disturbs far less than wall
time: each is the best of ``--repeat`` runs, and the floor is re-measured
right before each figure (best of ``repeat`` calls) and the pair's ratio
printed.  The sweep and the search run on worker processes: they are
timed in wall time against the wall-time floor, and by the CPU time of all
processes divided by the 2 workers against the CPU floor (what the wall time
would be on 2 idle cores; on a busy machine the wall figures are inflated);
their floor is the **mean** of the floor calls made for ``--floor-window``
seconds before and as long after the run, and the ratio to the best call is
printed beside it.  Why the mean: a run of seconds averages over the host's
speed, while the best of a few 6-ms calls catches its fastest moment.  On
the shared development machine the floor's calls over 10 s took 5.7 ms at
best, 8.5 ms in the median and 8.0 ms on average (the host alternated
between a fast and a slow state in phases of ~0.1 s, slow 56 % of the
time), while the sweep's points computed in one process took 10.9-12.5 s
of CPU in six runs with the floor's best call at 5.7-9.4 ms beside them;
against the best call the same sweep measured 700-1,190 floor periods in
eight runs.
"""
from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from mgtool.model.loading import load_model
from mgtool.analysis.margins import MarginAnalysis
from mgtool.solve.options import SolverOptions
from mgtool.solve.section import mode_from_state
from mgtool.solve.steady import steady_simulator, steady_state
from mgtool.study.sweep.point import _predicted, _warm_record


class Floor:
    """One mesh period by raw CVODES, one call, same RHS and tolerances."""

    def __init__(self, model, p, options: SolverOptions, cycles=None, ss=None, whole_period=False):
        ss = steady_state(model, p, options) if ss is None else ss
        # one mesh period (of the first mesh; a train section spans several),
        # or with ``whole_period`` the steady state's whole period
        self.x0, self.T = ss.solution.x[0], ss.period / (1 if whole_period else ss.section_cycles)
        t, x = model._t, model._x
        f = model.f_ode(t, x, model._p, mode_from_state(model), model._w)
        n = model.nx // 2
        self.scale = np.r_[np.full(n, options.angle_scale), np.full(n, options.rate_scale)]
        z = ca.SX.sym("z", model.nx)
        fz = ca.substitute(f, x, z * ca.DM(self.scale)) / ca.DM(self.scale)
        fz = ca.substitute(ca.substitute(fz, model._p, ca.DM(p.vector())), model._w, ca.DM(ss.solution.w_ref))
        self.F = ca.integrator("floor", options.method, {"x": z, "t": t, "ode": fz}, 0.0, self.T,
                               {"abstol": options.atol, "reltol": options.rtol,
                                "max_num_steps": 200000 * (ss.section_cycles if whole_period else 1)})
        self.best = math.inf

    def call(self):
        """CPU and wall seconds of one floor call."""
        t0, c0 = time.perf_counter(), time.process_time()
        self.F(x0=self.x0 / self.scale)
        return time.process_time() - c0, time.perf_counter() - t0

    def sample(self, seconds):
        """CPU and wall seconds of each call, calls made for ``seconds`` of wall time."""
        w0, calls = time.perf_counter(), []
        while time.perf_counter() - w0 < seconds:
            calls.append(self.call())
        cpu, wall = np.array(calls).T
        return cpu, wall

    def measure(self, n=5, clock=time.process_time):
        """Best of ``n`` calls, in CPU seconds, or wall seconds with ``clock=time.perf_counter``."""
        which = 1 if clock is time.perf_counter else 0
        self.best = min(self.call()[which] for _ in range(n))
        self.steps = int(self.F.stats()["nsteps"])
        return self.best


def _cpu():
    """CPU seconds of this process and of its finished children (workers)."""
    import resource
    a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime


def best_of(fn, repeat, clock=time.process_time):
    best, out = math.inf, None
    for _ in range(repeat):
        t0 = clock()
        out = fn()
        best = min(best, clock() - t0)
    return best, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--sweep", action="store_true", help="also the 400-point sweep (2 workers)")
    ap.add_argument("--critical", action="store_true", help="also the full Table 2 search")
    ap.add_argument("--floor-window", type=float, default=3.0,
                    help="seconds of floor calls before and after the sweep and the search (their mean is "
                         "the floor of those runs)")
    args = ap.parse_args(argv)
    model = load_model("paper_4dof")
    opts = SolverOptions()
    base = model.default_params()
    t0 = time.perf_counter()
    sim = steady_simulator(model, opts)
    steady_state(model, base, opts, simulator=sim)
    print(f"compile (simulator + section map, once per model and options): {time.perf_counter() - t0:.3f} s")
    rows = []
    floors = {}
    for J in (3e-4, 7.5e-3):
        p = base.replace(J_l=J)
        fl = Floor(model, p, opts)
        fl.measure(3 * args.repeat)
        floors[J] = fl
        print(f"floor at J_l = {J:g}: {1e3 * fl.best:.2f} ms for one mesh period ({fl.steps} CVODES steps)")

    def figure(name, J, fn, target):
        fl = floors[J]
        fl.measure(args.repeat)
        t, out = best_of(fn, args.repeat)
        rows.append((name, t, t / fl.best, target))
        return out

    for J, target in ((3e-4, 3), (7.5e-3, 6)):
        p = base.replace(J_l=J)
        ss = figure(f"cold steady state, J_l = {J:g}", J, lambda: steady_state(model, p, opts, simulator=sim),
                    target)
        print(f"  J_l = {J:g}: {ss.method}, {ss.periods_run} map evaluations; {ss.method_note}")
        figure(f"run-in steady state, J_l = {J:g} (old default)", J,
               lambda: steady_state(model, p, opts, simulator=sim, method="run_in"), None)
        q = base.replace(J_l=J * 1.01)
        nb = steady_state(model, q, opts, simulator=sim)
        figure(f"warm steady state, J_l = {J:g} from {J * 1.01:g}", J,
               lambda: steady_state(model, p, opts, simulator=sim, start=nb.section_state(),
                                    jacobian=nb.jacobian), 2)
        # what a sweep step costs: the start predicted (sweep.point._predicted,
        # the parabola) from the three points 1 % apart before it on its line
        rec = None
        for k in (3, 2, 1):
            Jk = J * 0.99 ** k
            rec = _warm_record(steady_state(model, base.replace(J_l=Jk), opts, simulator=sim,
                                            start=_predicted(rec, [Jk])), [Jk], rec)
        start = _predicted(rec, [J])
        ssp = figure(f"  the same, start predicted from 3 points 1 % apart before it (a sweep step)", J,
                     lambda: steady_state(model, p, opts, simulator=sim, start=start), None)
        print(f"  J_l = {J:g}, predicted start: {ssp.periods_run} map evaluations")
    an = MarginAnalysis(model, opts)
    p = base.replace(J_l=3e-4)
    an.margins(p)
    figure("margins, cold, J_l = 3e-4", 3e-4, lambda: an.margins(p), 8)
    # the post-processing of a sweep point on its steady state (margins,
    # motion mode, force summary): the target is 2 ms, in seconds
    from mgtool.analysis.tspdr import evaluate
    post = []
    for J in (3e-4, 7.5e-3):
        pj = base.replace(J_l=J)
        ssj = an.steady(pj)
        reps = 20
        t, _ = best_of(lambda: [(evaluate(an, pj, ss=ssj), ssj.summary()) for _ in range(reps)], args.repeat)
        post.append((J, t / reps))
    # a two-stage reducer: its section is the train's period (30 cycles of mesh 1)
    m2 = load_model("two_stage_reducer")
    p2 = m2.default_params()
    sim2 = steady_simulator(m2, opts)
    steady_state(m2, p2, opts, simulator=sim2)
    floors["two_stage"] = Floor(m2, p2, opts, cycles=1)
    floors["two_stage"].measure(3 * args.repeat)
    ss2 = figure("cold steady state, two-stage reducer (train period: 30 + 23 cycles)", "two_stage",
                 lambda: steady_state(m2, p2, opts, simulator=sim2), 400)
    print(f"  two-stage: {ss2.method}; {ss2.method_note}")
    long_runs = []  # (name, run, target): timed against the floor's mean around them

    if args.sweep:
        from mgtool.study.sweep import Study, parse_axis, run_sweep
        study = Study("paper_4dof", {}, (parse_axis("J_l=geom:5e-5:5e-2:400"),), compute=("steady", "margins"))

        def sweep():
            with tempfile.TemporaryDirectory() as d:
                run_sweep(study, Path(d) / "bench.nc", workers=2, progress=False, checkpoint=0)
        long_runs.append(("400-point sweep, steady + margins, 2 workers", sweep, 500))
    if args.critical:
        from mgtool.analysis.tspdr import critical_values
        long_runs.append(("mgtool critical (full Table 2 search, 2 processes)", critical_values, 150))
    fl = floors[3e-4]
    for name, run, target in long_runs:
        c1, w1 = fl.sample(args.floor_window)
        t0, c0 = time.perf_counter(), _cpu()
        run()
        t, c = time.perf_counter() - t0, _cpu() - c0
        c2, w2 = fl.sample(args.floor_window)
        fc, fw = np.r_[c1, c2], np.r_[w1, w2]
        rows.append((f"{name} (wall)", t, t / fw.mean(), target))
        rows.append(("  the same, CPU of all processes / 2 (wall on 2 idle cores)", c / 2, c / 2 / fc.mean(),
                     target))
        print(f"  {name}: floor over {2 * args.floor_window:g} s around it ({fc.size} calls): CPU mean "
              f"{1e3 * fc.mean():.2f} ms, best {1e3 * fc.min():.2f} ms, median {1e3 * np.median(fc):.2f} ms; "
              f"CPU / 2 against the best call: {c / 2 / fc.min():.0f} floor periods")
    # start-up: CPU seconds of a fresh interpreter (children's rusage), target <= 0.25 s
    import resource
    import subprocess
    import sys
    for what, cmd in (("import mgtool", [sys.executable, "-c", "import mgtool"]),
                      ("mgtool --help", [sys.executable, "-m", "mgtool", "--help"])):
        best = math.inf
        for _ in range(args.repeat):
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            subprocess.run(cmd, stdout=subprocess.DEVNULL, check=True)
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            best = min(best, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime))
        print(f"start-up, {what}: {best:.3f} s CPU (target <= 0.25 s)")
    print()
    print(f"{'figure':62s} {'time [s]':>9s} {'floor periods':>14s} {'target':>7s}")
    for name, t, r, target in rows:
        tt = "" if target is None else f"<= {target}"
        ok = "" if target is None else ("  met" if r <= target else "  NOT met")
        print(f"{name:62s} {t:9.4f} {r:14.1f} {tt:>7s}{ok}")
    for J, t in post:
        ok = "met" if t <= 2e-3 else "NOT met"
        print(f"post-processing of a sweep point (margins, motion mode, summary), J_l = {J:g}: "
              f"{1e3 * t:.2f} ms CPU (target <= 2 ms: {ok})")


if __name__ == "__main__":
    main()
