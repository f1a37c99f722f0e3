"""Steady (section-periodic) motion: Newton shooting by default, run-in as fallback.

Section.  The Poincare section is the start of a cycle of the *section
mesh* (the first mesh), taken every ``section_cycles`` of its cycles: one for a
single mesh, the train's fundamental period for several (from the tooth
counts, :meth:`HybridModel.train_period` where the model provides it).  A
state on the section is written in frame-free coordinates
(:class:`SectionCoordinates`): the twists of the free bodies relative to the
section mesh's driving body (whose own twist is identically 0 there and is
dropped when that body is free) and the absolute speeds.

Newton (``method="newton"``, the default).  The fixed point ``P(y) = y`` of the
section map is found by Newton's method with a cheap Jacobian:

* the map ``P`` used by the iterates is the *mode-free* flow: the same
  equations with the discrete state (tooth, stiffness phase, contact) computed
  inside the right-hand side from the state, integrated with the driving
  body's angle as the independent variable from one section to the next in
  **one CVODES call** (so the section is hit exactly; no event machinery);
* the starting Jacobian is built from the linearised phases: the product of
  ``expm(A_k tau_k)`` over the stiffness phases of one cycle (the ramps in
  three pieces), ``A_k`` the exact CasADi Jacobian at frozen stiffness, so no
  sensitivities are integrated; it is improved by Broyden updates from the
  iterates, and a neighbour's final Jacobian can be passed in (warm start);
* converged when the residual, scaled per component by the component's range
  over the cycle, is below ``tol``.

The fixed point is then *verified and analysed by the event-located flow*
(:class:`mgtool.solve.simulate.Simulator`, every mode change and output event
located): its mismatch after ``k`` sections, scaled the same way, must be
below ``tol``; if it is not (the mode-free integration crosses the contact
discontinuities less accurately), chord steps on the event-located map
follow.  The estimated Floquet multipliers of the converged Jacobian tell
whether the orbit attracts: an orbit with a multiplier outside the unit circle
is not the steady state, and the run-in takes over.

Run-in (``method="run_in"``, and the fallback when Newton fails).  Integrate
from the start state section by section until the section state repeats
after ``k = 1 .. max_period_multiple`` sections.

The result (:class:`SteadyState`) says which method was used and why.
"""
from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from ..errors import MgtoolError, ParameterError, SolverError
from ..util import checks
from ..model.elements import SEPARATED, ND
from ..model.hybrid import check_call
from ..model.motor import operating_speed
from ..model.params import ParameterSet
from .solution import OutputEvent, Solution
from .simulate import Simulator
from .options import SolverOptions
from .equilibrium import overflow_message, static_equilibrium
from .phaseflow import phase_flow
from .newton import CLEAR_MU, _newton, _scaled
from .runin import NOISE_FACTOR, _run_in
from .section import (SectionCoordinates, SectionState, _mesh_period, _rigid_shift, _section_map,
                      linearised_jacobian)


METHODS = ("newton", "run_in")




# ------------------------------------------------------------------ results
@dataclass(frozen=True)
class SteadyState:
    """Steady section-periodic motion: the analysed period(s) and their verdict.

    ``method`` is ``"newton"`` or ``"run_in"``; ``method_note`` says why (the
    reason of a fallback included); ``periods_run`` counts the sections
    integrated before the analysed ones (Newton iterates, or run-in cycles);
    ``jacobian`` is the Newton Jacobian of the section map (section
    coordinates), to warm-start a neighbour; ``multipliers`` its eigenvalues
    (estimated Floquet multipliers; ``None`` for the run-in)."""
    solution: Solution
    periodic: bool
    period: float
    periods_run: int
    k_periodic: int
    mismatch: float
    tolerance: float
    operating_speed: float
    t_transient: float
    means: dict  # time means over the analysed cycles of the quadrature outputs
    method: str = "run_in"
    method_note: str = ""
    jacobian: np.ndarray | None = field(default=None, repr=False, compare=False)
    multipliers: np.ndarray | None = field(default=None, repr=False, compare=False)
    section_cycles: int = 1

    def section_state(self) -> SectionState:
        """State at the start of the analysed cycles (to warm-start a neighbour)."""
        sol = self.solution
        s = SectionState.from_state(sol._model, sol._model.ratios(sol.params), sol.x[0], sol.w_ref)
        return SectionState(s.twist, s.speed, self.jacobian)

    def summary(self, mesh: str | None = None) -> dict:
        """Mesh-force statistics (N) and separation (the teeth out of contact
        somewhere) over the analysed cycles (the first mesh unless ``mesh``
        names another)."""
        sol = self.solution
        names = [m.name for m in sol._model.meshes]
        mesh = names[0] if mesh is None else mesh
        if mesh not in names:
            raise MgtoolError(f"unknown mesh {mesh!r}; meshes: {', '.join(names)}")
        # the extrema of the force are located events (its own extrema, or a
        # mode change where it kinks or jumps): the samples at event times
        # hold them, so the force is evaluated there only
        at = np.isin(sol.t, np.array([e.t for e in sol.events]))
        at[0] = at[-1] = True
        idx = np.flatnonzero(at)
        F = sol._model.outputs_at([f"{mesh}_force"], sol.t[idx], sol.x[idx].T, sol.params, sol.d[idx].T,
                                  sol.w_ref)[0]
        c = sol.d[:, ND * names.index(mesh) + 2]
        return {"min": float(F.min()), "max": float(F.max()),
                "mean": self.means[f"{mesh}_force"],
                "rms": math.sqrt(max(self.means[f"{mesh}_force_squared"], 0.0)),
                # teeth out of contact (not a mesh loaded on its back flank throughout)
                "separation": bool(np.any(c == SEPARATED))}


_NO_PARAMS = object()


def check_arguments(where: str, model, p, options, output_events=(), extra_outputs=None) -> None:
    """The arguments every entry of the steady state shares, checked before
    any work (:mod:`mgtool.util.checks`): a built model, its parameter set
    (``p``; ``_NO_PARAMS``: none taken), a :class:`SolverOptions`, a sequence
    of :class:`OutputEvent` and a dict of extra outputs (``NAME -> expression``)."""
    if p is not _NO_PARAMS:
        check_call(model, p, where)
    else:
        from ..model.hybrid import HybridModel
        checks.instance(where, "model", model, HybridModel, "mgtool.load_model(NAME)")
    checks.instance(where, "options", options, SolverOptions, "mgtool.SolverOptions(...)")
    checks.sequence(where, "output_events", output_events, of=OutputEvent)
    checks.mapping(where, "extra_outputs", extra_outputs)


def steady_simulator(model, options: SolverOptions = SolverOptions(),
                     output_events: Sequence[OutputEvent] = (), extra_outputs: dict | None = None):
    """A :class:`Simulator` with what :func:`steady_state` reports: the
    force extrema of every mesh as events and the quadratures of every mesh
    force, its square and the power terms.  Build once, reuse across a sweep
    (the section map of the Newton iterates is compiled once on it, too)."""
    check_arguments("steady_simulator", model, _NO_PARAMS, options, output_events, extra_outputs)
    quads = [q for m in model.meshes for q in (f"{m.name}_force", f"{m.name}_force_squared")]
    quads += ["power_external", "power_dissipated", "power_parametric"]
    ext = tuple(OutputEvent(f"{m.name}_force_{kind}", f"{m.name}_force", sign, True)
                for m in model.meshes for kind, sign in (("max", -1), ("min", +1)))
    return Simulator(model, options, tuple(output_events) + ext, extra_outputs, quads)


def _periodic_over_cycles(model) -> bool:
    """Whether the motion repeats only over several cycles of the first mesh:
    several meshes, or a mesh law that varies from tooth to tooth."""
    return len(model.meshes) >= 2 or any(m.pattern is not None for m in model.meshes)


def train_section_cycles(model, p: ParameterSet, w: float, cycles: int | None = None) -> int:
    """Cycles of the first mesh in one section period.

    ``cycles`` given: that many (an analysis over a chosen number of cycles).
    Otherwise the train's fundamental period (:meth:`HybridModel.train_period`,
    exact from the tooth counts) for several meshes or a mesh whose law varies
    from tooth to tooth (its hunting period), 1 for one uniform mesh; a train
    period that is not rational or longer than ``LONG_TRAIN_CYCLES`` cycles of
    its fastest mesh is refused at once, with the numbers, instead of a long
    silent run."""
    if cycles is not None:
        if not (isinstance(cycles, (int, np.integer)) and not isinstance(cycles, bool) and cycles >= 1):
            raise MgtoolError(f"section_cycles = {cycles!r} must be a whole number >= 1 (cycles of "
                              f"mesh {model.meshes[0].name!r} per Poincare section)")
        if _periodic_over_cycles(model):
            # the section must be a whole train period: after fewer cycles the
            # other meshes are in other phases of their stiffness, so the
            # motion does not return there and a small mismatch of the
            # continuous states proves nothing (measured: 1 cycle of a
            # 23:61/19:53/17:47 train passed as periodic, mesh 2's force 617
            # N at the section's start and 810 N at its end)
            tp = model.train_period(p, w)
            if not tp.rational:
                raise MgtoolError(f"{tp.note or 'the train period is not a whole number of mesh cycles'}: "
                                  f"no section of whole cycles of mesh {model.meshes[0].name!r} returns "
                                  f"every mesh to its phase, so the train has no periodic motion to find")
            if cycles % tp.section_cycles:
                raise MgtoolError(f"section_cycles = {cycles} is not a whole multiple of the train period "
                                  f"({tp.section_cycles} cycles of mesh {model.meshes[0].name!r}): the "
                                  f"other meshes are in other stiffness phases after {cycles} cycle(s), so "
                                  f"the motion does not return there; give a multiple of {tp.section_cycles}")
        return int(cycles)
    if not _periodic_over_cycles(model):
        return 1
    tp = model.train_period(p, w)
    if not tp.rational:
        raise MgtoolError(f"{tp.note or 'the train period is not a whole number of mesh cycles'}: the train "
                          f"has no periodic motion to find")
    if tp.too_long:
        raise MgtoolError(f"{tp.note}; refused rather than a long silent run: in Python pass "
                          f"section_cycles={tp.section_cycles} to steady_state, or run it within "
                          f"mgtool.model.train_cycles_limit({max(tp.cycles.values())})")
    return int(tp.section_cycles)


# ------------------------------------------------------------------ driver
#: the loosest periodicity tolerance: a section mismatch of more than 1 % of
#: the orbit's ranges is no periodic orbit (tol 1e300 once reported the
#: static equilibrium's first cycle as one)
MAX_TOL = 1e-2


def check_recording(model, options: SolverOptions, cycles: int, what: str, per: int = 1,
                    unit: str = "cycles") -> None:
    """Refuse, before any work, analysed cycles whose recorded samples would
    exceed :data:`mgtool.analysis.spectrum.MEMORY_BUDGET`: ``points_per_period``
    samples per cycle (plus both sides of every event, counted as 5 % more)
    of :func:`mgtool.analysis.spectrum.bytes_per_sample` each (0.2 MB per cycle for
    paper_4dof, measured; a period-k motion records k times more); ``what``
    names the option and its value in the message.  ``cycles`` counts
    ``unit`` of ``per`` mesh cycles each (a train's sections: train periods)."""
    from .options import MEMORY_BUDGET, bytes_per_sample
    per_cycle = 1.05 * options.points_per_period * bytes_per_sample(model.nx) * per
    top = int(MEMORY_BUDGET // per_cycle)
    if cycles > top:
        samples = 1.05 * options.points_per_period * cycles * per
        raise ParameterError(
            f"{what} would record ~{samples:.3g} samples of {model.nx} states "
            f"(~{cycles * per_cycle / 1e9:.3g} GB); at most {top} {unit} fit the {MEMORY_BUDGET / 1e9:g} GB "
            f"memory budget at points_per_period = {options.points_per_period}: analyse fewer {unit}")


def check_tolerance(name: str, v) -> None:
    """A periodicity tolerance in (0, MAX_TOL] (scaled section mismatch)."""
    checks.number("", name, v, lo=0, lo_open=True, hi=MAX_TOL,
                  why="the section mismatch scaled by the orbit's ranges")


def steady_state(model, p: ParameterSet, options: SolverOptions = SolverOptions(), *,
                 output_events: Sequence[OutputEvent] = (), extra_outputs: dict | None = None,
                 tol: float = 1e-8, max_periods: int = 3000, min_periods: int = 5,
                 analyse_periods: int = 1, max_period_multiple: int = 4,
                 simulator: Simulator | None = None, start: "SectionState | None" = None,
                 method: str = "newton", jacobian: np.ndarray | None = None,
                 max_newton: int = 12, max_wall_time: float = 120.0,
                 section_cycles: int | None = None) -> SteadyState:
    """The steady section-periodic motion, analysed with every event located.

    Parameters
    ----------
    method : ``"newton"`` (default) or ``"run_in"``
        Newton shooting on the mode-free section map, verified by the
        event-located flow; or integration until the section state repeats.
        Newton falls back to the run-in when it does not converge or finds
        an orbit that does not attract; the result says so.
    tol : float
        Periodicity tolerance: section mismatch scaled per component by its
        range over the cycle.
    start : SectionState, optional
        Start state on the section (a neighbour's ``section_state()``);
        default the static equilibrium.
    jacobian : ndarray, optional
        A neighbour's ``SteadyState.jacobian`` (warm start of Newton);
        default the one ``start`` carries, if any.
    max_periods, min_periods, max_period_multiple
        Run-in limits: at most ``max_periods`` sections (0: analyse the
        first sections from the start state as they are, no run-in and no
        Newton), compare after at
        least ``min_periods``, motions repeating after up to
        ``max_period_multiple`` sections detected.
    analyse_periods : int
        Sections analysed (times the period multiple) with all events logged.
    max_wall_time : float
        Budget in seconds for the run-in; past it the result is returned as
        not periodic with the mismatch reached.
    section_cycles : int, optional
        Cycles of the first mesh per Poincare section; default the train's
        fundamental period (one cycle for a single mesh).
    """
    wall = _time.perf_counter()
    check_arguments("steady_state", model, p, options, output_events, extra_outputs)
    checks.optional(checks.instance, "steady_state", "simulator", simulator, Simulator,
                    "mgtool.steady_simulator(model, options)")
    checks.optional(checks.instance, "steady_state", "start", start, SectionState,
                    "a neighbour's SteadyState.section_state()")
    checks.text("steady_state", "method", method, choices=METHODS)
    checks.optional(checks.whole, "steady_state", "section_cycles", section_cycles, lo=1,
                    why="cycles of the first mesh per Poincare section")
    if not model.meshes:
        raise MgtoolError("steady_state needs a model with a gear mesh (the section is a mesh cycle)")
    check_tolerance("steady_state: tol", tol)
    checks.number("steady_state", "max_wall_time", max_wall_time, lo=0, lo_open=True, unit="s")
    for name, v, lo in (("analyse_periods", analyse_periods, 1), ("max_periods", max_periods, 0),
                        ("min_periods", min_periods, 0), ("max_period_multiple", max_period_multiple, 1),
                        ("max_newton", max_newton, 1)):
        checks.whole("steady_state", name, v, lo=lo)
    if simulator is not None and simulator.model is not model:
        raise ParameterError(f"steady_state: simulator was built for model {simulator.model.name!r}, not "
                             f"{model.name!r}; build it with mgtool.steady_simulator(model, options)")
    sim = simulator or _cached_simulator(model, options, output_events, extra_outputs)
    sim.calls = sim.steps = 0
    w = operating_speed(model, p)
    coords = SectionCoordinates(model, p)
    if start is not None:
        for part in ("twist", "speed"):
            checks.vector("steady_state", f"start.{part}", getattr(start, part), size=model.nx // 2)
    if jacobian is None and start is not None:
        jacobian = start.jacobian
    if jacobian is not None:
        ny = len(coords.keep)
        jacobian = checks.vector("steady_state", "jacobian", jacobian, shape=(ny, ny))
    ncyc = train_section_cycles(model, p, w, section_cycles)
    check_recording(model, options, analyse_periods * ncyc,
                    f"steady-state analyse_periods = {analyse_periods} ({analyse_periods * ncyc} mesh cycles)")
    x0 = static_equilibrium(model, p, w) if start is None else start.state(model, coords.ratios, w)
    smap = _section_map(sim, ncyc)
    smap.calls = smap.steps = 0
    note, nres, runs = "", None, 0
    short, short_sections, short_coarse = None, 0, 0  # the short run-in before Newton's last try
    if method == "newton" and max_periods > 0:
        # from the given start (a neighbour's) and, where that fails, once
        # more from the static equilibrium before the run-in: with several
        # coexisting motions a neighbour's start can lead Newton astray where
        # the cold start converges (measured on the rattle model at Omega =
        # 1000 rad/s warm from 800: the run-in then landed on another motion)
        tries = [(x0, jacobian, "the given start state" if start is not None else "the static equilibrium")]
        if start is not None:
            tries.append((None, None, "the static equilibrium"))  # solved only if needed
        notes, labels = [], []
        for x_try, J_try, origin in tries:
            if x_try is None:
                x_try = static_equilibrium(model, p, w)
            x0 = x_try  # the run-in's start if this try fails (its Newton's iterate where usable)
            labels.append(origin)
            y0 = coords.to_section(x_try, w)
            try:  # a matrix gone non-finite (overflow at extreme parameters): one clear failure
                with np.errstate(over="ignore", invalid="ignore"):  # (checked: the error below says it)
                    J0 = J_try if J_try is not None and np.shape(J_try) == (len(y0), len(y0)) else \
                        linearised_jacobian(model, p, w, coords, ncyc)
                    nres = _newton(smap, p, w, coords, y0, J0, tol, max_newton, options,
                                   rebuild_first=J_try is None)
                    runs = smap.calls
                    mu = np.linalg.eigvals(nres.B + np.eye(len(y0)))
                    rho = float(np.max(np.abs(mu))) if mu.size else 0.0
                    if nres.converged and (not nres.orbit_matrix or abs(rho - 1) < CLEAR_MU):
                        # the multipliers from the converged orbit's own matrix (its last
                        # evaluation), not from Broyden's
                        nres.B = smap.jacobian(p, w, coords) - np.eye(len(y0))
                        mu = np.linalg.eigvals(nres.B + np.eye(len(y0)))
                        rho = float(np.max(np.abs(mu))) if mu.size else 0.0
            except (FloatingPointError, np.linalg.LinAlgError):
                raise SolverError(overflow_message(model, p, "the linearised section map"), t=0.0,
                                  mode=model.mode_name(model.initial_mode(x_try, p, 0.0, w)),
                                  state=x_try) from None
            if nres.converged and rho < 1.0:
                res = _analyse(model, p, w, sim, coords, nres.y, ncyc, analyse_periods, tol, options, nres)
                if res is not None:
                    sol_run, mismatch, chord = res
                    runs += short_sections - short_coarse  # the short run-in's sections (its maps counted)
                    how = (f"periodic with period {_period_text(1, ncyc)}; "
                           f"Newton shooting: {nres.steps} step(s), {runs} map evaluation(s) "
                           + (f"in all, the last run from {origin}" if notes else f"from {origin}")
                           + (f"{' and the given Jacobian' if J_try is not None else ''}; "
                              f"verified by the event-located flow (mismatch {mismatch:.2e} < tol {tol:g}"
                              + (f", after {chord} chord step(s) on it" if chord else "") + ")")
                           + (" [" + "; ".join(f"from {o}: {n}" for o, n in zip(labels, notes)) + "]"
                              if notes else ""))
                    return _result(model, p, w, sim, sol_run, True, 1, runs + chord, mismatch, tol, how,
                                   "newton", nres.B + np.eye(len(y0)), mu, ncyc, analyse_periods, wall, 0.0,
                                   smap)
                note = "Newton's fixed point did not pass the event-located check"
            elif nres.converged:
                # the run-in starts from this try's start, not from the fixed
                # point: a run-in started on an orbit that repels passes its
                # test before it leaves (parametric_duffing at Omega = 4500,
                # |mu| = 1.016: "period 1 after 5 sections"; a gear_rattle_1dof
                # case wandered 3,000 sections from one, 15 s)
                note = (f"Newton's fixed point does not attract (estimated multiplier |mu| = {rho:.4f} >= 1)")
            else:
                note = f"Newton {nres.reason}"
                if np.all(np.isfinite(nres.y)) and nres.err < 1e-2 and rho < 1.0:
                    x0 = coords.to_state(nres.y, w)
            notes.append(note)
            if len(tries) == len(notes) and short is None and max_periods > 2 * SHORT_RUN_IN \
                    and not nres.converged:
                # every start failed to converge: a few run-in sections towards the
                # attracting motion, then Newton once more from there (after a jump
                # of a sweep Newton's path from the neighbour and from the static
                # equilibrium can both stall on the strongly nonlinear map where the
                # motion attracts: paper_4dof at J_l = 7.5e-3, omega_s = 291.56 rad/s,
                # 108 run-in sections against 10 and 6 maps).  Not where Newton
                # converged to a fixed point that repels or fails the event-located
                # check (the run-in decides those, as before)
                x_before, c0 = x0, smap.calls
                short = _run_in(model, p, w, sim, coords, x0, tol, SHORT_RUN_IN, min(min_periods, SHORT_RUN_IN),
                                max_period_multiple, analyse_periods, options, wall, max_wall_time, ncyc, smap)
                short_sections, short_coarse = short[3], smap.calls - c0
                if short[1]:  # periodic already: the run-in's own result
                    break
                after = np.asarray(short[0][1][0], float)  # the state where its analysed run starts
                tries.append((after, None, f"the state after {short_sections} run-in sections"))
        if short is not None and not short[1]:
            x0 = x_before  # the run-in as without the short one (its verdicts need its whole history)
        note = "; ".join(f"from {o}: {n}" for o, n in zip(labels, notes)) + "; run-in used instead"
    # run-in (the short one's sections counted)
    if short is not None and short[1]:
        out = short
    else:
        out = _run_in(model, p, w, sim, coords, x0, tol, max_periods, min_periods, max_period_multiple,
                      analyse_periods, options, wall, max_wall_time, ncyc, smap)
        runs += short_sections - short_coarse
    sol_run, periodic, k_found, n_run, mismatch, t_tr, floor_hit = out
    msg = (f"periodic with period {_period_text(k_found, ncyc)} after {n_run} run-in sections, "
           f"mismatch {mismatch:.2e} < {tol:g}" if periodic else
           f"not periodic to tol {tol:g} after {n_run} sections of {ncyc} mesh cycle(s): consecutive sections "
           f"differ by {mismatch:.2e}, within {NOISE_FACTOR:g} tol, while sections {floor_hit} apart agree: "
           f"the integration's accuracy floor at this motion's amplitude, not a {floor_hit}-section motion; "
           f"tighten --atol (or --solver angle_scale / rate_scale: the motion is small against the absolute "
           f"tolerance) or loosen tol" if floor_hit else
           f"not periodic within {n_run} sections of {ncyc} mesh cycle(s): section mismatch {mismatch:.2e} "
           f"> tol {tol:g} (slow transient or non-periodic motion; " + (
               f"stopped by the wall-time budget of {max_wall_time:g} s before max_periods = {max_periods}: "
               f"raise it with steady_state(max_wall_time=S), or look at the orbit, which may not be periodic)"
               if n_run < max_periods and _time.perf_counter() - wall >= max_wall_time else
               "raise max_periods (--max-periods N) or inspect the orbit)"))
    if note:
        msg = f"{msg} [{note}]"
    return _result(model, p, w, sim, sol_run, periodic, k_found, runs + n_run, mismatch, tol, msg,
                   "run_in", None if nres is None else nres.B + np.eye(nres.B.shape[0]), None, ncyc,
                   analyse_periods, wall, t_tr, smap)


#: run-in sections before Newton's last try, where every start failed
SHORT_RUN_IN = 10


def _period_text(k, ncyc):
    return f"{k} mesh cycle(s)" if ncyc == 1 else f"{k} section(s) of {ncyc} mesh cycles"


def _cached_simulator(model, options, output_events, extra_outputs):
    """steady_simulator, compiled once per model, options and event list."""
    if extra_outputs:
        return steady_simulator(model, options, output_events, extra_outputs)
    cache = model.__dict__.setdefault("_steady_simulators", {})
    key = (options, tuple(output_events))
    if key not in cache:
        cache[key] = steady_simulator(model, options, output_events)
    return cache[key]


def _analyse(model, p, w, sim, coords, y, ncyc, analyse_periods, tol, options, nres, max_chord=3):
    """The event-located run of the analysed sections from ``y``; chord steps
    (with the Newton Jacobian) on the event-located map while its mismatch
    is above ``tol``.  ``None`` if it does not get below."""
    chord = 0
    while True:
        x0 = coords.to_state(y, w)
        d0 = model.initial_mode(x0, p, 0.0, w)
        try:
            if coords.autonomous:  # stiffness phase by stiffness phase (mgtool.solve.phaseflow)
                run = phase_flow(sim).run(p, x0, 0.0, d0, w, sections=ncyc, record=True, log_outputs=True)
            else:  # whole train periods of time (a speed-prescribed body)
                run = sim.run(p, x0, 0.0, d0, w, t_end=ncyc * _mesh_period(model, p, w, coords),
                              record=True, log_outputs=True, final_section=True)
        except SolverError:
            return None
        secs = run[4]
        if len(secs) < (ncyc if coords.autonomous else 1):
            return None
        x_end = secs[ncyc - 1][1] if coords.autonomous else secs[-1][1]
        if not coords.autonomous:
            run = tuple(run[:4]) + ([(secs[-1][0], secs[-1][1], np.sum([q for _, _, q in secs], axis=0))],)
        y1 = coords.to_section(x_end, w)
        scale = np.maximum(np.ptp(np.asarray(run[1]) @ coords.R.T, axis=0), coords.floor(options))
        mismatch = _scaled(y1 - y, scale)
        if mismatch < tol:
            run = periodic_extension(run, analyse_periods, _rigid_shift(coords, x0, x_end),
                                     _tooth_passes(model, p, w, run))
            return run, mismatch, chord
        if chord >= max_chord:
            return None
        y = y + np.linalg.solve(nres.B, -(y1 - y))
        chord += 1


def _tooth_passes(model, p, w, run):
    """Tooth passes of every mesh over a run: ``theta_a / pitch`` at its end
    minus at its start, rounded (whole for a run of whole periods)."""
    ts, xs, ds = run[0], run[1], run[2]
    table = model.phase_table(p)
    names = [f"{m.name}_angle" for m in model.meshes]
    y0 = model.eval_outputs(ts[0], xs[0], p, ds[0], w, names)
    y1 = model.eval_outputs(ts[-1], xs[-1], p, ds[-1], w, names)
    return np.array([round((y1[nm] - y0[nm]) * table[j][0] / (2 * math.pi))
                     for j, nm in enumerate(names)], float)


def periodic_extension(run, copies: int, shift=None, passes=None):
    """A run of one period repeated ``copies`` times (the periodic extension).

    ``run`` is ``(t, x, d, events, sections)`` of :meth:`Simulator.run` over
    exactly one period, verified periodic.  Copy ``c`` is shifted by ``c``
    times the period in time and by ``c`` times ``shift`` in the state (the
    rigid rotation of the co-rotating frame over the period; default the
    state's whole change), tooth indices by the tooth passes of the period;
    the deformation repeats exactly, so a copied event lies on its guard as
    the original does.  Every event of a copy is the located
    event of the first period, shifted: analysing several periods of a
    periodic orbit costs one."""
    if copies <= 1:
        return run
    ts, xs, ds, ev, secs = run
    T = ts[-1] - ts[0]
    dx = xs[-1] - xs[0] if shift is None else shift
    dd = np.zeros_like(ds[0])
    # tooth indices advance by the tooth passes; phases and contacts repeat
    dd[0::ND] = ds[-1][0::ND] - ds[0][0::ND] if passes is None else passes
    T_all, X_all, D_all, E_all, S_all = [ts], [xs], [ds], list(ev), list(secs)
    t0 = ts[0]
    for c in range(1, copies):
        T_all.append(ts[1:] + c * T)
        X_all.append(xs[1:] + c * dx)
        D_all.append(ds[1:] + c * dd)
        for e in ev:
            if e.t > t0:
                da = tuple(np.asarray(e.d_after, float) + c * dd[:len(e.d_after)]) if e.d_after else ()
                E_all.append(type(e)(e.t + c * T, e.kind, e.x + c * dx, e.mode, e.direction, e.guard, da))
        S_all += [(t + c * T, x + c * dx, q) for t, x, q in secs]
    for e in E_all:
        e.x.setflags(write=False)
    E_all.sort(key=lambda e: e.t)
    return np.concatenate(T_all), np.concatenate(X_all), np.concatenate(D_all), E_all, S_all


def _result(model, p, w, sim, run, periodic, k_found, n_run, mismatch, tol, msg, method, J, mu, ncyc,
            analyse_periods, wall, t_tr, smap) -> SteadyState:
    ts, xs, ds, ev, secs = run
    t0 = ts[0]
    nsec = analyse_periods * k_found * ncyc
    period = (secs[-1][0] - t0) / (analyse_periods * k_found) if secs else math.nan
    span = secs[-1][0] - t0 if secs else math.nan
    qtot = np.sum([q for _, _, q in secs], axis=0) if secs else np.zeros(len(sim.quad_names))
    means = {nm: float(v / span) for nm, v in zip(sim.quad_names, qtot)}
    stats = {"integrator_calls": sim.calls + smap.calls, "steps": sim.steps + smap.steps,
             "map_steps": smap.steps, "wall_time": _time.perf_counter() - wall,
             "periods_run_in": n_run, "sections_analysed": nsec, "method": method}
    if periodic and J is not None:
        why = _slow_mode(np.linalg.eigvals(J) if mu is None else mu)
        if why and _free_flight(model, ds):
            # no mesh touches a flank in the whole period: the slow mode is the
            # free place of the gears in the backlash, and along it every
            # member of the family carries the same (zero) mesh forces
            msg = (f"{msg}; free flight in the backlash: no mesh is in contact during the period, so the "
                   f"gears' place in the backlash is free (a Floquet multiplier at 1) and every orbit of that "
                   f"family carries zero mesh force")
        elif why:
            periodic, msg = False, f"not reported as periodic: {why} (the section test alone: {msg})"
    sol = Solution.from_run(sim, p, w, run, "periodic" if periodic else "not_periodic", msg, stats)
    return SteadyState(sol, periodic, period, n_run, k_found, mismatch, tol, w, t_tr, means,
                       method, msg, J, mu, ncyc)


#: the accuracy of a map evaluation along a mode that barely decays, and
#: the uncertainty of the steady state along it past which it is not
#: reported: measured on paper_4dof at J_l = 1e6 .. 1e10 kg m^2, the mean
#: mesh force's error times (1 - abs(mu)) was 0.8-1.3e-14 (at J_l = 1e10,
#: abs(mu) = 1 - 3.5e-12, the mean force was 0.23 % off T_l / r_b2 while the
#: section test passed)
SLOW_MODE_ACCURACY, SLOW_MODE_UNCERTAINTY = 1e-14, 1e-5


def _free_flight(model, ds) -> bool:
    """Whether every mesh is separated (neither flank in contact) at every
    recorded point of the analysed run ``ds`` (its discrete states)."""
    if not model.meshes or not len(ds):
        return False
    from ..model.elements import ND, SEPARATED
    D = np.asarray(ds, float)
    return bool(np.all(D[:, 2:ND * len(model.meshes):ND] == SEPARATED))


def _slow_mode(mu) -> str:
    """Why a section-periodic result is not defensible, or ``""``: a Floquet
    multiplier ``mu`` (of the Newton Jacobian) within
    ``SLOW_MODE_ACCURACY / SLOW_MODE_UNCERTAINTY`` of the unit circle.  A
    mode that decays by ``1 - |mu|`` per section barely changes the section
    state, so the fixed point along it is fixed only to about
    ``SLOW_MODE_ACCURACY / (1 - |mu|)`` of the orbit's ranges whatever the
    tolerance: a body of very large inertia, whose mean torque balance (the
    mean mesh force) the steady state then does not determine."""
    mu = np.abs(np.asarray(mu))
    if not mu.size:
        return ""
    gap = abs(1.0 - float(np.max(mu)))
    if gap * SLOW_MODE_UNCERTAINTY >= SLOW_MODE_ACCURACY:
        return ""
    return (f"a Floquet multiplier within {gap:.2g} of the unit circle (|mu| = {float(np.max(mu)):.15g}: "
            f"a mode that barely decays, e.g. a body of very large inertia): along it the steady state is "
            f"fixed only to ~{SLOW_MODE_ACCURACY / max(gap, 1e-300):.1g} of the orbit's ranges, so its mean "
            f"torques (the mean mesh force) are not determined")
