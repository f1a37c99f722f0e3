"""One point of a response curve: the steady state at one parameter value and
what an engineer reads off it.

The steady state is :func:`mgtool.solve.steady.steady_state` on a simulator
that also integrates, per mesh, the dynamic transmission error (DTE) and its
square, the time out of contact and on the other flank, and the mesh force
times ``cos`` / ``sin`` of the mesh angle in half orders (the order tracks of
a run-up; the mesh angle counts pitches: ``u = theta_a / pitch``), and that
locates the extrema of every mesh force and DTE as events.  So every
quantity is exact to the integration tolerance:

* ``dynamic_factor``: the largest mesh force over the static mesh force (the
  force the torques carried through the train put on the mesh,
  :func:`mgtool.analysis.modal.static_mesh_forces`), on its loaded flank;
* ``dte_rms`` (about the mean), ``dte_pp``, ``dte_mean`` of ``delta_r = r_a
  theta_a - r_b theta_b - e`` (m);
* ``force_1x``, ``force_2x``, ``force_3x``: the amplitudes of the mesh force
  at orders 1, 2, 3 of the mesh, ``2 |mean(F exp(-2 pi i n u))|`` (N);
* ``separation_fraction`` (out of contact, neither flank) and
  ``back_fraction`` (on the flank opposite the loaded one): shares of the
  time;
* ``contact``: ``no_impact`` (the loaded flank never leaves), ``single_sided``
  (it leaves, the other flank is never touched) or ``double_sided`` (back-side
  impacts), Kahraman & Singh's regimes (J. Sound Vib. 142 (1990) 49-75).

Floquet multipliers: the eigenvalues of the section map's Jacobian along the
orbit (:meth:`mgtool.solve.section.SectionMap.jacobian`, with saltation at
every contact change; 1e-4..6e-4 relative against central differences on the
paper model), of the ``k``-th iterate for a period-``k`` motion.  A motion
that repeats within no ``MAX_PERIOD`` sections is recorded over
``sections`` more (its attractor's sections, drawn as points).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..errors import MgtoolError, SolverError
from ..model.elements import ND
from ..model.motor import operating_speed
from ..solve.options import SolverOptions
from ..solve.section import SectionCoordinates, SectionState, _section_map
from ..solve.simulate import Simulator
from ..solve.solution import OutputEvent
from ..solve.steady import steady_state, train_section_cycles

#: highest order of the waterfall's line spectrum (half orders from 0.5)
ORDERS = 8
#: the order tracks among the mesh quantities
HARMONIC_ORDERS = (1, 2, 3)
#: run-in sections at most before a motion is called non-periodic, the
#: longest period looked for (sections), the sections recorded of a
#: non-periodic motion
RUNIN_SECTIONS, MAX_PERIOD, RECORD_SECTIONS = 300, 8, 32
#: a multiplier within this of the unit circle is "marginal": the Jacobian
#: is accurate to ~1e-3 relative (docs/model.md, section 4)
MU_ACCURACY = 2e-3

QUANTITIES = {
    "dynamic_factor": ("1", "largest mesh force over the static mesh force (its loaded flank)"),
    "dte_rms": ("m", "rms of the dynamic transmission error about its mean"),
    "dte_pp": ("m", "peak-to-peak dynamic transmission error"),
    "dte_mean": ("m", "mean dynamic transmission error"),
    "force_max": ("N", "largest mesh force"),
    "force_min": ("N", "least mesh force"),
    "force_1x": ("N", "mesh force amplitude at 1x the mesh frequency (order 1 of the mesh angle)"),
    "force_2x": ("N", "mesh force amplitude at 2x the mesh frequency"),
    "force_3x": ("N", "mesh force amplitude at 3x the mesh frequency"),
    "separation_fraction": ("1", "share of the time out of contact (neither flank)"),
    "back_fraction": ("1", "share of the time on the flank opposite the loaded one (back-side contact)"),
    "static_force": ("N", "static mesh force (the torques through the train)"),
}
CONTACT_STATES = {"no_impact": "always in contact on the loaded flank",
                  "single_sided": "single-sided separation (the teeth leave the loaded flank, no back contact)",
                  "double_sided": "back-side impacts (the teeth reach the other flank)"}


def order_indices(mesh_index: int, waterfall: int) -> tuple:
    """Half-order indices ``k`` (order ``k / 2``) integrated for a mesh: the
    whole waterfall for mesh ``waterfall``, the order tracks for the others."""
    if mesh_index == waterfall:
        return tuple(range(1, 2 * ORDERS + 1))
    return tuple(2 * n for n in HARMONIC_ORDERS)


def _harmonics(u, orders):
    """``(k, (cos(pi k u), sin(pi k u)))`` for the ``orders`` ``k``, by the
    angle-addition recurrence from ``cos(pi u)``, ``sin(pi u)``: two
    transcendental evaluations in the right-hand side instead of two per
    order (the waterfall's 16 orders: 32).  It saves little: a stiffness
    phase of paper_4dof with the response's 41 quadratures took 2.42 ->
    2.36 ms, against 1.40 ms with none (their cost is the larger system
    CVODES solves, not the cosines).  Rounding grows by ~k ulp, against
    the integration tolerance's 1e-10."""
    c1, s1 = ca.cos(ca.pi * u), ca.sin(ca.pi * u)
    c, s, out, want = c1, s1, [], set(orders)
    for k in range(1, max(orders) + 1):
        if k > 1:
            c, s = c * c1 - s * s1, s * c1 + c * s1
        if k in want:
            out.append((k, (c, s)))
    return out


def response_simulator(model, options: SolverOptions, waterfall: int = 0) -> Simulator:
    """The steady state's simulator with the response's quadratures and
    events (module docstring), compiled once per model, options and mesh."""
    cache = model.__dict__.setdefault("_response_simulators", {})
    key = (options, int(waterfall))
    if key in cache:
        return cache[key]
    quads = [q for m in model.meshes for q in (f"{m.name}_force", f"{m.name}_force_squared")]
    quads += ["power_external", "power_dissipated", "power_parametric"]
    events = [OutputEvent(f"{m.name}_force_{kind}", f"{m.name}_force", sign, True)
              for m in model.meshes for kind, sign in (("max", -1), ("min", +1))]
    extra = {}
    for j, m in enumerate(model.meshes):
        te = model.output_exprs[f"{m.name}_transmission_error"]
        force = model.output_exprs[f"{m.name}_force"]
        contact = model._d[ND * j + 2]
        u = model._d[ND * j] + model.output_exprs[f"{m.name}_position"]  # the mesh angle in pitches
        extra[f"{m.name}_te_squared"] = te * te
        extra[f"{m.name}_drive_time"] = ca.if_else(contact > 0, 1.0, 0.0)
        extra[f"{m.name}_back_time"] = ca.if_else(contact < 0, 1.0, 0.0)
        for k, (ck, sk) in _harmonics(u, order_indices(j, waterfall)):
            extra[f"{m.name}_cos_{k}"] = force * ck
            extra[f"{m.name}_sin_{k}"] = force * sk
        quads += [f"{m.name}_transmission_error"] + [n for n in extra if n.startswith(f"{m.name}_")
                                                     and n not in quads]
        events += [OutputEvent(f"{m.name}_te_{kind}", f"{m.name}_transmission_error", sign, True)
                   for kind, sign in (("max", -1), ("min", +1))]
    sim = Simulator(model, options, tuple(events), extra, quads)
    cache[key] = sim
    return sim


# ------------------------------------------------------------------ the point
@dataclass
class Point:
    """One point of a response curve (a sweep point or a continued orbit).

    ``value``: the parameter (SI); ``sweep``: ``"up"``, ``"down"`` or
    ``"branch"``; ``meshes``: per mesh the :data:`QUANTITIES` and ``contact``;
    ``floquet``: the multipliers and their reading (None: not periodic);
    ``sections``: per mesh, the per-section DTE at the section, DTE
    peak-to-peak and dynamic factor of a motion that is not period-1 (its
    attractor's sections); ``orders``: the waterfall mesh's line amplitudes
    (N) at orders 0.5, 1, ..., ``ORDERS``; ``dev``: the section state in the
    co-rotating frame (frame-free deviations from the rigid rotation; the
    next point's warm start), ``scale`` its ranges over the orbit; ``state``
    ``(t, x, d)`` where the analysed motion starts."""
    value: float
    sweep: str
    status: str = "ok"
    error: str = ""
    periodic: bool = False
    period_multiple: int = 0
    period: float = math.nan
    mesh_frequency: float = math.nan
    speed_rpm: float = math.nan
    method: str = ""
    note: str = ""
    floquet: dict | None = None
    meshes: dict = field(default_factory=dict)
    sections: dict = field(default_factory=dict)
    orders: np.ndarray | None = None
    dev: np.ndarray | None = field(default=None, repr=False)
    scale: np.ndarray | None = field(default=None, repr=False)
    jacobian: np.ndarray | None = field(default=None, repr=False)
    state: tuple | None = field(default=None, repr=False)  # (t, x, d) where the analysed orbit starts
    cpu_time: float = 0.0

    def quantity(self, name: str, mesh: str) -> float:
        """A quantity of one mesh (NaN where not computed)."""
        return float(self.meshes.get(mesh, {}).get(name, math.nan))

    def as_dict(self, orders: bool = True) -> dict:
        """The point as a strict-JSON-ready dict (units: the curve's ``units``)."""
        ok = self.status == "ok"
        out = {"value": self.value, "status": self.status, "periodic": self.periodic,
               "period_multiple": self.period_multiple if ok and self.periodic else None,
               "period": self.period, "mesh_frequency": self.mesh_frequency, "speed_rpm": self.speed_rpm,
               "method": self.method, "floquet": self.floquet, "meshes": self.meshes}
        why = {}
        if not ok:
            out["error"] = self.error
            why = {k: f"the point failed: {self.error}" for k in
                   ("period_multiple", "period", "mesh_frequency", "speed_rpm", "floquet")}
        elif not self.periodic:
            why = {"period_multiple": self.note, "period": self.note,
                   "floquet": "not periodic: no Floquet multipliers (see sections)"}
        if self.sections:
            out["sections"] = {m: {k: [float(v) for v in vals] for k, vals in s.items()}
                               for m, s in self.sections.items()}
        if orders and self.orders is not None:
            out["orders"] = [float(a) for a in self.orders]
        if why:
            out["undefined"] = why
        return out


class Context:
    """What every point of one curve shares: the model, the base parameter
    set, the parameter, the solver options, the steady-state tolerance, the
    compiled simulator (built once; forked workers inherit it)."""

    def __init__(self, model, base, param: str, options: SolverOptions, tol: float, waterfall: int = 0,
                 runin_sections: int = RUNIN_SECTIONS, record_sections: int = RECORD_SECTIONS):
        self.model, self.base, self.param, self.options, self.tol = model, base, param, options, tol
        self.waterfall = int(waterfall)
        self.runin_sections, self.record_sections = int(runin_sections), int(record_sections)
        self.sim = response_simulator(model, options, self.waterfall)
        self.names = [m.name for m in model.meshes]

    def params(self, value: float):
        return self.base.replace(**{self.param: float(value)})

    def frame(self, p):
        """``(w, coords, section cycles)`` at a parameter set."""
        w = operating_speed(self.model, p)
        return w, SectionCoordinates(self.model, p), train_section_cycles(self.model, p, w)


def floquet_reading(mu) -> dict:
    """The multipliers (by decreasing modulus) and their reading: ``stable``,
    ``unstable`` or ``marginal`` (within :data:`MU_ACCURACY` of the unit
    circle), the number outside it, and how stability is (would be) lost by
    the leading one: fold (+1), flip (period doubling, -1) or Neimark-Sacker
    (a complex pair)."""
    from ..solve.periodic import multiplier_type
    mu = np.asarray(mu, complex)
    mu = mu[np.argsort(-np.abs(mu), kind="stable")]
    rho = float(abs(mu[0])) if mu.size else 0.0
    kind = multiplier_type(mu[0]) if mu.size else "none"
    state = "marginal" if abs(rho - 1.0) < MU_ACCURACY else ("stable" if rho < 1.0 else "unstable")
    short = {"fold (+1)": "fold", "period doubling (-1)": "flip"}.get(kind, "Neimark-Sacker" if mu.size else "none")
    return {"multipliers": [[float(z.real), float(z.imag)] for z in mu],
            "max_modulus": rho, "unstable": int(np.sum(np.abs(mu) > 1.0)), "stability": state,
            "type": short, "verdict": f"{state}: max |mu| = {rho:.6g}, leading multiplier "
                                      f"{mu[0].real:.6g}{mu[0].imag:+.3g}j ({short})" if mu.size else state}


def map_jacobian(ctx: Context, p, w, coords, y, sections: int):
    """The section map's Jacobian over ``sections`` sections at ``y`` (one
    map evaluation along the orbit) and the map's image."""
    smap = _section_map(ctx.sim, sections)
    y1, _, _ = smap(p, w, coords, y)
    return smap.jacobian(p, w, coords), y1


def solve_point(ctx: Context, value: float, sweep: str, start_dev=None, jacobian=None) -> Point:
    """The steady state at ``value`` from the co-rotating section state
    ``start_dev`` (a neighbour's, predicted; None: cold) and its analysis.
    Never raises for a failed computation: the point says why."""
    c0 = time.process_time()
    pt = Point(float(value), sweep)
    try:
        p = ctx.params(value)
        w, coords, ncyc = ctx.frame(p)
        start = None
        if start_dev is not None and np.all(np.isfinite(start_dev)):
            x0 = coords.E @ np.asarray(start_dev, float)
            s = SectionState.from_state(ctx.model, coords.ratios, x0, w)
            start = SectionState(s.twist, s.speed, jacobian)
        ss = steady_state(ctx.model, p, ctx.options, simulator=ctx.sim, start=start, tol=ctx.tol,
                          max_periods=ctx.runin_sections, max_period_multiple=MAX_PERIOD, analyse_periods=1)
        sol = ss.solution
        k = int(ss.k_periodic) if ss.periodic else 0
        pt.periodic, pt.period_multiple, pt.method, pt.note = bool(ss.periodic), k, ss.method, ss.method_note
        run = (sol.t, sol.x, sol.d, list(sol.events))
        means, span, nsec = dict(ss.means), float(sol.t[-1] - sol.t[0]), max(k, 1)
        if not ss.periodic:  # its attractor: more sections recorded
            r = ctx.sim.run(p, sol.x[-1], float(sol.t[-1]), sol.d[-1], w, sections=ctx.record_sections * ncyc,
                            record=True, log_outputs=True)
            run, span, nsec = r[:4], float(r[4][-1][0] - r[0][0]), ctx.record_sections
            means = dict(zip(ctx.sim.quad_names, np.sum([q for _, _, q in r[4]], axis=0) / span))
        pt.dev = coords.R @ np.asarray(sol.x[0], float)
        pt.state = (float(sol.t[0]), np.array(sol.x[0], float), np.array(sol.d[0]))
        pt.scale = np.maximum(np.ptp(np.asarray(sol.x) @ coords.R.T, axis=0), coords.floor(ctx.options))
        if ss.periodic:
            pt.period = float(ss.period)
            mu = ss.multipliers if k == 1 else None
            J = ss.jacobian if k == 1 else None
            if mu is None:
                J, _ = map_jacobian(ctx, p, w, coords, coords.to_section(sol.x[0], w), k * ncyc)
                mu = np.linalg.eigvals(J)
            pt.floquet, pt.jacobian = floquet_reading(mu), (J if k == 1 else None)
        else:
            pt.note = (f"no period within {MAX_PERIOD} sections after {ss.periods_run} run-in sections; "
                       f"{ctx.record_sections} sections recorded")
        fill(ctx, pt, p, w, ncyc, run, means, span, nsec)
    except MgtoolError as e:
        pt.status, pt.error = "failed", f"{type(e).__name__}: {' '.join(str(e).split())}"
    pt.cpu_time = time.process_time() - c0
    return pt


def fill(ctx: Context, pt: Point, p, w, ncyc: int, run, means: dict, span: float, nsec: int) -> None:
    """The quantities of every mesh, the contact states, the frequencies, the
    per-section values (not period-1) and the waterfall lines, from a run
    ``(t, x, d, events)`` over ``nsec`` sections of ``ncyc`` cycles, its
    quadrature means ``means`` over ``span`` s."""
    from ..analysis.modal import static_mesh_forces
    model = ctx.model
    t, X, D, events = run
    table = model.phase_table(p)
    pt.mesh_frequency = nsec * ncyc / span
    pt.speed_rpm = 60.0 * pt.mesh_frequency / table[0][0]
    static = static_mesh_forces(model, p, w)
    at = np.isin(t, np.array([e.t for e in events])) if events else np.zeros(len(t), bool)
    at[0] = at[-1] = True
    idx = np.flatnonzero(at)
    names = [f"{m}_{q}" for m in ctx.names for q in ("force", "transmission_error")]
    Y = model.outputs_at(names, t[idx], np.asarray(X)[idx].T, p, np.asarray(D)[idx].T, w)
    # section of each sample: whole first-mesh tooth passes of ncyc cycles
    tooth = np.asarray(D)[:, 0]
    sec = np.minimum(np.floor((tooth - tooth[0]) / ncyc + 1e-9).astype(int), nsec - 1)
    starts = np.r_[0, np.flatnonzero(np.diff(sec)) + 1]
    per_section = nsec > 1 or not pt.periodic
    te_at_sections = model.outputs_at([f"{m}_transmission_error" for m in ctx.names], t[starts],
                                      np.asarray(X)[starts].T, p, np.asarray(D)[starts].T, w) \
        if per_section else None
    pt.meshes, pt.sections = {}, {}
    for j, name in enumerate(ctx.names):
        F, E = Y[2 * j], Y[2 * j + 1]
        Fs = static[name]
        q = {"static_force": Fs, "force_max": float(F.max()), "force_min": float(F.min()),
             "dte_mean": means[f"{name}_transmission_error"], "undefined": {}}
        var = means[f"{name}_te_squared"] - q["dte_mean"] ** 2
        q["dte_rms"] = math.sqrt(max(var, 0.0))
        q["dte_pp"] = float(E.max() - E.min())
        loaded = 1.0 if Fs >= 0 else -1.0
        q["dynamic_factor"] = float((F * loaded).max() / abs(Fs)) if Fs != 0 else math.nan
        if Fs == 0:
            q["undefined"]["dynamic_factor"] = "the static mesh force is 0 N: the mesh carries no static load"
        drive, back = means[f"{name}_drive_time"], means[f"{name}_back_time"]
        on, off = (drive, back) if loaded > 0 else (back, drive)
        q["separation_fraction"] = max(0.0, 1.0 - drive - back)
        q["back_fraction"] = off
        for n in HARMONIC_ORDERS:
            q[f"force_{n}x"] = 2.0 * math.hypot(means[f"{name}_cos_{2 * n}"], means[f"{name}_sin_{2 * n}"])
        contact = np.asarray(D)[:, ND * j + 2]
        left = np.any(contact != loaded)
        other = np.any(contact == -loaded)
        q["contact"] = "double_sided" if other else ("single_sided" if left else "no_impact")
        if not left:  # the loaded flank throughout: no round-off of 1 - drive - back
            q["separation_fraction"] = q["back_fraction"] = 0.0
        if not q["undefined"]:
            del q["undefined"]
        pt.meshes[name] = q
        if per_section:
            lab = sec[idx]
            dfs = [float((F[lab == s] * loaded).max() / abs(Fs)) if Fs != 0 and np.any(lab == s) else math.nan
                   for s in range(nsec)]
            pps = [float(np.ptp(E[lab == s])) if np.any(lab == s) else math.nan for s in range(nsec)]
            pt.sections[name] = {"dte": te_at_sections[j][:nsec], "dte_pp": np.array(pps),
                                 "dynamic_factor": np.array(dfs)}
    wf = ctx.names[ctx.waterfall]
    ks = order_indices(ctx.waterfall, ctx.waterfall)
    amp = np.array([2.0 * math.hypot(means[f"{wf}_cos_{k}"], means[f"{wf}_sin_{k}"]) for k in ks])
    if pt.periodic:
        # a motion of k sections has lines only at orders j / (k ncyc); over
        # whole periods the others integrate to round-off: set to 0
        per = pt.period_multiple * ncyc
        amp[[i for i, k in enumerate(ks) if (k * per) % 2]] = 0.0
    pt.orders = amp


def analyse_orbit(ctx: Context, value: float, y, jacobian, sweep: str = "branch"):
    """A point of a continued branch: the orbit at section coordinates ``y``
    (a fixed point of the mode-free map, stable or not) verified and
    analysed by the event-located flow (chord steps with ``jacobian`` until
    its mismatch is below the tolerance), its multipliers from ``jacobian``."""
    from ..solve.steady import _analyse
    c0 = time.process_time()
    pt = Point(float(value), sweep, method="continuation")
    p = ctx.params(value)
    w, coords, ncyc = ctx.frame(p)

    class _Newton:  # what the analysis' chord steps take from a Newton result
        B = np.asarray(jacobian, float) - np.eye(len(y))
    res = _analyse(ctx.model, p, w, ctx.sim, coords, np.asarray(y, float), ncyc, 1, ctx.tol, ctx.options, _Newton,
                   max_chord=8)
    if res is None:
        raise SolverError(f"the continued orbit at {ctx.param} = {value:.9g} does not close to tol {ctx.tol:g} "
                          f"on the event-located flow")
    run, mismatch, _ = res
    ts, xs, ds, ev, secs = run
    span = float(secs[-1][0] - ts[0])
    means = dict(zip(ctx.sim.quad_names, np.sum([q for _, _, q in secs], axis=0) / span))
    pt.periodic, pt.period_multiple, pt.period = True, 1, span
    pt.note = f"continued orbit, mismatch {mismatch:.2e} on the event-located flow"
    pt.dev = coords.R @ np.asarray(xs[0], float)
    pt.state = (float(ts[0]), np.array(xs[0], float), np.array(ds[0]))
    pt.scale = np.maximum(np.ptp(np.asarray(xs) @ coords.R.T, axis=0), coords.floor(ctx.options))
    pt.floquet, pt.jacobian = floquet_reading(np.linalg.eigvals(jacobian)), np.asarray(jacobian, float)
    fill(ctx, pt, p, w, ncyc, (ts, xs, ds, ev), means, span, 1)
    pt.cpu_time = time.process_time() - c0
    return pt
