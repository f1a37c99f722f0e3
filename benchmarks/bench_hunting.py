"""Benchmark: a hunting-tooth train to its steady state, in its own floor.

The train is ``models/three_stage.py`` with co-prime tooth counts (default
17:41, 23:37, 19:53): its motion repeats only after 1,517 cycles of stage 1
(851 of stage 2, 437 of stage 3; 5.6 s at Omega = 100 rad/s).  Its floor
is one train period of the same equations integrated by raw CasADi CVODES
in **one call** (the discrete state computed from the state inside the
right-hand side, the tolerances of ``SolverOptions()``), from a state on
the steady orbit (benchmarks/bench_floor.py's Floor over the whole period).
The figure: a cold ``steady_state(model, p)`` (simulator compiled before),
in CPU seconds of this process and as a multiple of that floor (target:
<= 3).  One run takes minutes::

    python benchmarks/bench_hunting.py [--teeth 17 41 23 37 19 53] [--repeat 1]
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_floor import Floor  # noqa: E402

from mgtool.model.train_period import train_cycles_limit  # noqa: E402
from mgtool.models.three_stage import HUNTING, build  # noqa: E402
from mgtool.solve.options import SolverOptions  # noqa: E402
from mgtool.solve.steady import steady_simulator, steady_state  # noqa: E402

TARGET = 3.0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--teeth", type=int, nargs=6, default=list(HUNTING))
    ap.add_argument("--repeat", type=int, default=1, help="steady states timed (the best counts)")
    args = ap.parse_args(argv)
    model = build(tuple(args.teeth))
    p = model.default_params()
    opts = SolverOptions()
    tp = model.train_period(p, p["Omega"])
    cycles = max(tp.cycles.values())
    print(f"train period: {dict(tp.cycles)} mesh cycles, {tp.seconds:.4g} s")
    with train_cycles_limit(max(cycles, 200)):
        t0 = time.perf_counter()
        sim = steady_simulator(model, opts)
        print(f"compile: {time.perf_counter() - t0:.2f} s")
        best, ss = math.inf, None
        for _ in range(args.repeat):
            c0 = time.process_time()
            ss = steady_state(model, p, opts, simulator=sim, max_wall_time=3600.0)
            best = min(best, time.process_time() - c0)
        print(f"steady state: {ss.method}, {ss.periods_run} map evaluations; {ss.method_note}")
        fl = Floor(model, p, opts, ss=ss, whole_period=True)
        floor = fl.measure(2)
    ratio = best / floor
    print(f"floor: {floor:.3f} s CPU for one train period ({fl.steps} CVODES steps)")
    print(f"cold steady state: {best:.2f} s CPU = {ratio:.2f} floors (target <= {TARGET:g}: "
          f"{'met' if ratio <= TARGET else 'NOT met'})")
    return ratio


if __name__ == "__main__":
    main()
