"""A three-stage spur-gear train at a prescribed input speed, for tooth
counts chosen by the user: with co-prime counts a hunting-tooth train.

motor (prescribed speed ``Omega``) -- shaft s0 -- p1 == stage1 (z_1:z_2) == w1
-- shaft s1 -- p2 == stage2 (z_3:z_4) == w2 -- shaft s2 -- p3 == stage3
(z_5:z_6) == w3 -- shaft s3 -- load (constant torque ``T_l``).

Seven bodies with a state, three trapezoidal meshes (Eq. 3 of the seed
paper) of one module and pressure angle 20 deg; the base radii follow from
the tooth counts, ``r_b = z m cos(alpha) / 2``, so they are exactly in
tooth ratio and the motion repeats over the train period
(:meth:`mgtool.model.HybridModel.train_period`).  With the default counts
17:41, 23:37, 19:53 that period is 1,517 cycles of stage 1 (851 of stage 2,
437 of stage 3; 5.6 s at Omega = 100 rad/s): longer than the default
limit of 200 cycles, so it runs with ``--max-train-cycles 1517`` (or
``mgtool.model.train_cycles_limit(1517)``).  ``build(teeth=(20, 40, 20, 40,
20, 40))`` gives a short period (4 cycles of stage 1).

Inertias, shaft and mesh data are moderate values chosen for this example,
not measured data.
"""
from __future__ import annotations

import math

from mgtool.errors import ModelError
from mgtool.model import ModelBuilder, trapezoidal_stiffness
from mgtool.model.params import Parameter

NAME = "three_stage"
#: the hunting-tooth counts of the default build (pinion, wheel per stage)
HUNTING = (17, 41, 23, 37, 19, 53)
POS = dict(lower=0.0, lower_open=True)


def build(teeth=HUNTING):
    """The train with tooth counts ``teeth`` = (z_1, ..., z_6) as the
    defaults of the parameters ``z_1`` .. ``z_6``."""
    if len(teeth) != 6:
        raise ModelError(f"three_stage: teeth = {teeth!r} must give 6 tooth counts (pinion, wheel per stage)")
    pars = [Parameter("Omega", "rad/s", 100.0, **POS, description="prescribed motor speed"),
            Parameter("T_l", "N m", 200.0, description="load torque"),
            Parameter("module", "m", 3e-3, **POS, description="module of every stage"),
            Parameter("k_min", "N/m", 1.5e8, **POS, description="single-pair mesh stiffness"),
            Parameter("k_max", "N/m", 2.5e8, **POS, description="double-pair mesh stiffness"),
            Parameter("c_m", "N s/m", 1500.0, lower=0.0, description="mesh damping")]
    pars += [Parameter(f"z_{i + 1}", "1", float(z), lower=1.0, integer=True, description=f"teeth of gear {i + 1}")
             for i, z in enumerate(teeth)]
    b = ModelBuilder(NAME, pars)
    P = b.p
    r = [P[f"z_{i + 1}"] * P["module"] * 0.5 * math.cos(math.radians(20)) for i in range(6)]
    b.body("motor", 0.0, kinematic_speed=P["Omega"])
    J = (3e-4, 1.2e-3, 8e-4, 3e-3, 2e-3, 1e-2)
    names = ("p1", "w1", "p2", "w2", "p3", "w3")
    for nm, j in zip(names, J):
        b.body(nm, j)
    b.body("load", 5e-2)
    b.shaft("s0", "motor", "p1", 5e4, 3.0)
    for s in range(3):
        a, bb = names[2 * s], names[2 * s + 1]
        b.mesh(f"stage{s + 1}", a, bb, r[2 * s], r[2 * s + 1], P[f"z_{2 * s + 1}"],
               trapezoidal_stiffness(P["k_min"], P["k_max"], 1.6), P["c_m"], 1e-4, teeth_b=P[f"z_{2 * s + 2}"])
        nxt = names[2 * s + 2] if s < 2 else "load"
        b.shaft(f"s{s + 1}", bb, nxt, 1e5, 10.0)
    b.torque("load", "load", lambda w: -P["T_l"])
    return b.build()
