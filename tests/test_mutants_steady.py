"""Tests written for single-line mutants of the steady state
(``mgtool.solve.steady``) and its phase-by-phase integration
(``mgtool.solve.phaseflow``) that passed the rest of the suite.

Each test checks one behaviour against something worked out independently
and names in its docstring the mutant it kills (``tools/mutation_check.py``)."""
import types

import numpy as np
import pytest

from mgtool.errors import ArgumentTypeError
from mgtool.model.elements import SEPARATED
from mgtool.model.loading import load_model
from mgtool.model.motor import operating_speed
from mgtool.solve.options import SolverOptions
from mgtool.solve.phaseflow import PhaseFlow, phase_flow
from mgtool.solve.section import SectionCoordinates, SectionMap
from mgtool.solve.steady import _analyse, _cached_simulator, steady_state


@pytest.fixture(scope="module")
def paper():
    """paper_4dof at its defaults (no separation): its steady state, cold."""
    m = load_model("paper_4dof")
    p = m.default_params()
    return m, p, steady_state(m, p)


def _count_calls(monkeypatch, cls, name):
    """Count the calls of ``cls.name`` (the method itself still runs)."""
    calls = []
    orig = getattr(cls, name)

    def wrapped(self, *a, **k):
        calls.append(1)
        return orig(self, *a, **k)
    monkeypatch.setattr(cls, name, wrapped)
    return calls


def test_map_evaluations_reported_are_those_made(paper, monkeypatch):
    """``periods_run`` of a Newton result and the "N map evaluation(s)" of its
    note count the calls of the section map, counted here by wrapping
    ``SectionMap.__call__`` (kills ``smap.calls = smap.steps = 0 -> 1``:
    one evaluation too many)."""
    m, p, _ = paper
    calls = _count_calls(monkeypatch, SectionMap, "__call__")
    ss = steady_state(m, p)
    assert ss.method == "newton" and "chord" not in ss.method_note
    assert len(calls) >= 1
    assert ss.periods_run == len(calls)
    assert f"{len(calls)} map evaluation(s)" in ss.method_note
    assert ss.solution.stats["periods_run_in"] == len(calls)


def test_warm_start_lands_on_the_cold_fixed_point(paper):
    """A start on the section (a neighbour's ``section_state()``) is taken:
    Newton from the converged state lands on the same (attracting, so
    unique nearby) fixed point, and the note says where it started; a start
    of another type is refused by name (kills the first two arguments of
    ``checks.optional(checks.instance, "steady_state", "start", ...)``
    swapped: the check is then called as a string)."""
    m, p, cold = paper
    warm = steady_state(m, p, start=cold.section_state())
    assert warm.periodic and warm.method == "newton"
    assert "from the given start state" in warm.method_note
    scale = np.ptp(cold.solution.x, axis=0)
    np.testing.assert_allclose(warm.solution.x[0] / scale, cold.solution.x[0] / scale, rtol=0, atol=1e-6)
    with pytest.raises(ArgumentTypeError, match="start"):
        steady_state(m, p, start=np.zeros(m.nx))


def test_chord_steps_are_counted_once_each(paper, monkeypatch):
    """A start off Newton's fixed point: ``_analyse`` takes chord steps on
    the event-located map until the mismatch is below tol; the number it
    reports is the number of event-located runs made (counted here) minus
    the first, and it lands on the fixed point (kills ``chord += 1 -> 2``)."""
    m, p, ss = paper
    sim = _cached_simulator(m, SolverOptions(), (), None)
    w = ss.operating_speed
    coords = SectionCoordinates(m, p)
    ystar = coords.to_section(ss.solution.x[0], w)
    nres = types.SimpleNamespace(B=ss.jacobian - np.eye(len(ystar)))
    scale = np.ptp(ss.solution.x @ coords.R.T, axis=0)
    runs = _count_calls(monkeypatch, PhaseFlow, "run")
    for eps in (1e-4, 1e-3):  # one and two chord steps (the Jacobian is exact: the steps converge fast)
        runs.clear()
        res = _analyse(m, p, w, sim, coords, ystar + eps * scale, 1, 1, 1e-8, SolverOptions(), nres)
        assert res is not None
        run, mismatch, chord = res
        assert mismatch < 1e-8
        assert chord >= 1 and chord == len(runs) - 1
        y0 = coords.to_section(run[1][0], w)
        np.testing.assert_allclose(y0 / scale, ystar / scale, rtol=0, atol=1e-6)


def test_phase_flow_in_free_flight_integrates_zero_integrals():
    """No load and the gears at rest in the middle of the backlash: the
    train turns rigidly at the motor's synchronous speed (no torque, no
    twist, no contact), so one section takes one pitch time, the state
    returns exactly and every integral is 0; each quadrature integrand is
    zero at the start, so each scale is the fallback 1 (kills both
    ``Gt -> GtE`` in ``np.where(qs > 0, qs, np.max(qs) if np.max(qs) > 0
    else 1.0)``: a scale of 0, the integrals NaN)."""
    m = load_model("paper_4dof")
    p = m.default_params().replace(T_l=0.0)
    w = operating_speed(m, p)
    phi = -(p["backlash"] / 2) / p["r_b2"]  # driven gear and load turned back by half the backlash
    x0 = np.array([0.0, 0.0, phi, phi, 0.0, 0.0, 0.0, 0.0])
    d0 = m.initial_mode(x0, p, 0.0, w)
    assert d0[2] == SEPARATED
    sim = _cached_simulator(m, SolverOptions(), (), None)
    ts, xs, ds, events, secs = phase_flow(sim).run(p, x0, 0.0, d0, w, sections=1)
    (t1, x1, q1), = secs
    assert t1 == pytest.approx(1.0 / m.mesh_frequency(p, w), rel=1e-12)
    np.testing.assert_allclose(x1, x0, rtol=0, atol=1e-15)
    assert np.all(np.isfinite(q1)) and np.all(np.abs(q1) < 1e-12)
    assert np.all(ds[:, 2] == SEPARATED)


def test_call_ending_at_a_separation_stops_just_past_it(monkeypatch):
    """paper_4dof at J_l = 7.5e-3 separates once per cycle.  The phase flow
    predicts the separation from the deflection's value, rate and curvature
    at the call's start and ends the call just past it, so little is
    integrated beyond the mode change and thrown away: here < 5 % of a mesh
    period (the call otherwise runs on to the phase end, some 0.5 of a
    period).  The deflection's rate is at most ~2.5e-2 m/s, so the prediction must
    not need it above 1 (kills ``constant 0 -> 1`` in ``if not (a1 > 0 and
    a0 < 0)`` on ``a1``)."""
    m = load_model("paper_4dof")
    p = m.default_params().replace(J_l=7.5e-3)
    ss = steady_state(m, p)
    sim = _cached_simulator(m, SolverOptions(), (), None)
    x0, w = ss.solution.x[0], ss.solution.w_ref
    calls = []
    orig = PhaseFlow._integrate

    def integrate(self, x, t, *a):
        T, X, Q = orig(self, x, t, *a)
        calls.append((t, T[-1]))
        return T, X, Q
    monkeypatch.setattr(PhaseFlow, "_integrate", integrate)
    r = phase_flow(sim).run(p, x0, 0.0, m.initial_mode(x0, p, 0.0, w), w, sections=1)
    pitch_time = 1.0 / m.mesh_frequency(p, w)
    seps = [e for e in r[3] if e.kind == "mesh:separation"]
    assert len(seps) == 1
    t_sep = seps[0].t
    (t_start, t_end), = [c for c in calls if c[0] < t_sep <= c[1]]
    assert t_end - t_sep < 0.05 * pitch_time


def test_run_in_carries_the_drag_and_lands_on_newtons_orbit():
    """gear_rattle_1dof (the pinion speed-prescribed) by the run-in: the
    section state repeats after a few sections, the mean mesh force times
    the wheel's base radius balances the drag torque (the wheel's mean
    torque balance), and the orbit is Newton's (the one attracting orbit).
    The run-in result and its solution hold the model and the parameters
    (kills the first two arguments of the run-in's ``return _result(model,
    p, ...)`` swapped)."""
    m = load_model("gear_rattle_1dof")
    p = m.default_params()
    ri = steady_state(m, p, method="run_in")
    assert ri.method == "run_in" and ri.periodic and ri.k_periodic == 1
    assert "run-in sections" in ri.method_note
    assert ri.means["mesh_force"] * p["r_b2"] == pytest.approx(p["T_drag"], rel=1e-6)
    # the recorded solution evaluates its outputs with the run's parameters:
    # the trapezoid mean of the sampled force balances the drag, too
    F, t = ri.solution["mesh_force"], ri.solution.t
    assert np.trapezoid(F, t) / (t[-1] - t[0]) * p["r_b2"] == pytest.approx(p["T_drag"], rel=1e-4)
    assert ri.summary()["min"] < ri.means["mesh_force"] < ri.summary()["max"]
    nw = steady_state(m, p)
    assert nw.method == "newton"
    scale = np.ptp(nw.solution.x, axis=0)
    np.testing.assert_allclose(ri.solution.x[0] / scale, nw.solution.x[0] / scale, rtol=0, atol=1e-5)


def test_falling_and_two_way_markers_at_phase_ends_are_logged_once():
    """The reading "step" puts K and L on the stiffness steps, i.e. at phase
    ends, where a call of the phase flow ends.  The same markers as output
    events of their own, falling (``-marker``, direction -1) and either way
    (``+marker``, direction 0), cross at the same instants as K and L: each is
    logged once per cycle, by the phase flow as by ``Simulator.run`` (time
    grid, no call end there), at the markers' own times; and so is the
    marker in other units, whose rate is below 1 per second (kills, in
    ``_crossed_at_end``, ``constant 0 -> 1`` on ``e > 0`` of the falling
    clause: the falling marker late by round-off is then lost; on
    ``dirs >= 0``: the two-way one is lost; on ``ed > 0``: the small one)."""
    from mgtool.analysis.margins import READINGS, load_for_reading
    from mgtool.solve.solution import OutputEvent
    from mgtool.solve.steady import steady_simulator
    m = load_for_reading("paper_4dof", READINGS["step"])
    kinds = list(m.marker_kinds)
    assert {"K", "L"} <= set(kinds)
    extra = {f"minus_{k}": -e for k, e in zip(kinds, m.marker_exprs)}
    extra.update({f"plus_{k}": e for k, e in zip(kinds, m.marker_exprs)})
    # in other units: 2**-20 times the marker (exact in binary, so its
    # round-off is the marker's own), its rate ~6e-4 per s instead of ~620
    extra.update({f"small_{k}": 2.0 ** -20 * e for k, e in zip(kinds, m.marker_exprs)})
    evs = [OutputEvent(f"{k}_down", f"minus_{k}", -1) for k in kinds]
    evs += [OutputEvent(f"{k}_both", f"plus_{k}", 0) for k in kinds]
    evs += [OutputEvent(f"{k}_small", f"small_{k}", +1) for k in kinds]
    sim = steady_simulator(m, SolverOptions(), evs, extra)
    p = m.default_params().replace(J_l=2e-3)
    ss = steady_state(m, p, simulator=sim)
    x0, w = ss.solution.x[0], ss.solution.w_ref
    d0 = m.initial_mode(x0, p, 0.0, w)
    r1 = sim.run(p, x0, 0.0, d0, w, sections=2)
    r2 = phase_flow(sim).run(p, x0, 0.0, d0, w, sections=2)
    changes = np.array([e.t for e in r2[3] if "->" in e.mode])
    for k in ("K", "L"):
        t_own = [e.t for e in r1[3] if e.kind == k]
        assert len(t_own) == 2  # once per cycle
        assert all(np.min(np.abs(changes - t)) < 1e-12 for t in t_own)  # on a step
        for kind in (f"{k}_down", f"{k}_both", f"{k}_small"):
            t1 = [e.t for e in r1[3] if e.kind == kind]
            t2 = [e.t for e in r2[3] if e.kind == kind]
            assert len(t1) == len(t2) == 2, (kind, t1, t2)
            np.testing.assert_allclose(t1, t_own, rtol=0, atol=1e-11)
            np.testing.assert_allclose(t2, t_own, rtol=0, atol=1e-11)
