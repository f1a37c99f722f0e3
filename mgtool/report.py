"""Self-describing dictionaries (for JSON) and figures of mgtool results.

Every number is SI; ``UNITS`` documents the unit of each key and is written
into every JSON file.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from . import __version__
from .loading import mesh_partition
from .reduce import cccoi_rm

UNITS = {
    "params": "per parameter, see param_units",
    "operating_point.omega_m": "rad/s (speed of the reference body, the motor rotor)",
    "operating_point.slip": "1",
    "operating_point.f_mesh": "Hz",
    "steady_state.period": "s (one mesh period of the steady motion; the motion repeats after mesh_cycles_per_period of them)",
    "steady_state.mesh_force": "N",
    "steady_state.power": "W (time means over the analysed cycle)",
    "events.t": "s",
    "solver.rtol": "1", "solver.atol": "1 (states scaled by angle_scale rad, rate_scale rad/s)",
    "solver.wall_time": "s",
}


def operating_point(model, p, w_ref):
    from .simulate import static_equilibrium
    x = static_equilibrium(model, p, w_ref)
    d = model.initial_mode(x, p, 0.0, w_ref)
    y = model.eval_outputs(0.0, x, p, d, w_ref)
    op = {"omega_m": w_ref, "f_mesh": model.mesh_frequency(p, w_ref)}
    op["slip"] = y.get("slip", None)
    return op


def steady_dict(model, ss) -> dict:
    sol = ss.solution
    p = sol.params
    summ = ss.summary(model.meshes[0].name)
    o = sol.options
    return {
        "mgtool_version": __version__,
        "model": model.name,
        "units": UNITS,
        "params": dict(p),
        "param_units": {k: p.specs[k].unit for k in p},
        "operating_point": operating_point(model, p, ss.operating_speed),
        "steady_state": {
            "periodic": ss.periodic, "message": sol.message,
            "period": ss.period, "mesh_cycles_per_period": ss.k_periodic,
            "section_mismatch": ss.mismatch, "tolerance": ss.tolerance,
            "cycles_run_in": ss.periods_run, "t_start_analysis": ss.t_transient,
            "mesh_force": {k: summ[k] for k in ("min", "max", "mean", "rms")},
            "separation": summ["separation"],
            "power": {"external": ss.means["power_external"],
                      "dissipated": ss.means["power_dissipated"],
                      "parametric": ss.means["power_parametric"]},
        },
        "events": [e.as_dict() for e in sol.events],
        "solver": {"method": o.method, "rtol": o.rtol, "atol": o.atol,
                   "steps": sol.stats.get("steps"),
                   "integrator_calls": sol.stats.get("integrator_calls"),
                   "wall_time": sol.stats.get("wall_time")},
    }


def write_json(data: dict, path: str | Path) -> None:
    def default(o):
        if isinstance(o, (np.floating, np.integer)):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
        if isinstance(o, np.bool_):
            return bool(o)
        raise TypeError(f"cannot serialise {type(o)}")
    text = json.dumps(data, indent=2, default=default, allow_nan=True)
    if str(path) == "-":
        print(text)
    else:
        Path(path).write_text(text + "\n")


def reduced_outputs(model):
    S, A = mesh_partition(model)
    return cccoi_rm(model, S, A), (S, A)


def plot_steady(model, ss, path, title=None):
    """Phase orbit of the reduced twist and the mesh force over the cycles."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    sol = ss.solution
    red, (S, A) = reduced_outputs(model)
    f = model.output_function(red)
    Y = np.array(f.map(len(sol.t))(sol.t[None, :], sol.x.T, sol.params.vector(), sol.d.T, sol.w_ref))
    delta, ddelta = Y[0], Y[1]
    F = sol["mesh_force"] if "mesh_force" in model.output_names else sol[f"{model.meshes[0].name}_force"]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    ax[0].plot(delta * 1e6, ddelta, lw=0.9)
    for kind, mk in (("K", "o"), ("L", "s")):
        ev = sol.events_of(kind)
        if ev:
            ye = np.array([np.array(f(e.t, e.x, sol.params.vector(), sol.d[np.searchsorted(sol.t, e.t)], sol.w_ref)).ravel()
                           for e in ev])
            ax[0].plot(ye[:, 0] * 1e6, ye[:, 1], mk, ms=5, label=kind)
    ax[0].set_xlabel(r"reduced twist $\delta$ [$\mu$rad]")
    ax[0].set_ylabel(r"$\dot\delta$ [rad/s]")
    ax[0].set_title(f"CCCOI-RM S={{{','.join(S)}}}, A={{{','.join(A)}}}", fontsize=9)
    ax[0].legend(fontsize=8)
    t_ms = (sol.t - sol.t[0]) * 1e3
    ax[1].plot(t_ms, F, lw=0.9)
    ax[1].axhline(0, color="k", lw=0.5)
    ax[1].set_xlabel("t - t_0 [ms]")
    ax[1].set_ylabel("mesh force [N]")
    fig.suptitle(title or f"{model.name}: J_l = {sol.params.get('J_l', float('nan')):.4g} kg m^2", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
