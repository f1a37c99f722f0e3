"""The phase-by-phase flow (mgtool.solve.phaseflow) against Simulator.run.

Both integrate the same hybrid model with every mode change and output event
located; they differ in the independent variable (the driving gear's angle,
one call per stiffness phase, vs the time in windows) and in how the
quadratures are carried (scaled states vs CVODES quadratures).  So every
event must agree in kind, order, time and state to the integration
tolerance, and so must the section states and the time integrals.
"""
import numpy as np
import pytest

from mgtool.model.loading import load_model
from mgtool.solve.phaseflow import phase_flow
from mgtool.solve.options import SolverOptions
from mgtool.solve.steady import _cached_simulator, steady_simulator, steady_state


def _both(model, p, sections=None):
    ss = steady_state(model, p)
    sim = _cached_simulator(model, SolverOptions(), (), None)
    x0, w = ss.solution.x[0], ss.solution.w_ref
    d0 = model.initial_mode(x0, p, 0.0, w)
    n = sections or ss.section_cycles
    return sim, sim.run(p, x0, 0.0, d0, w, sections=n), phase_flow(sim).run(p, x0, 0.0, d0, w, sections=n)


@pytest.mark.parametrize("J_l", [3e-4, 7.5e-3])  # no separation; tooth separation every cycle
def test_paper_model_events_agree(J_l):
    m = load_model("paper_4dof")
    p = m.default_params().replace(J_l=J_l)
    sim, r1, r2 = _both(m, p, sections=2)
    e1, e2 = r1[3], r2[3]
    assert [e.kind for e in e1] == [e.kind for e in e2]
    assert [e.mode for e in e1] == [e.mode for e in e2]
    if J_l > 1e-3:
        assert any("separation" in e.kind for e in e1)
    t1, t2 = np.array([e.t for e in e1]), np.array([e.t for e in e2])
    np.testing.assert_allclose(t2, t1, rtol=0, atol=1e-11)  # s (a mesh period is 1.6e-3 s)
    for a, b in zip(e1, e2):
        np.testing.assert_allclose(b.x / sim.scale, a.x / sim.scale, rtol=0, atol=2e-3)  # 1e-9 rad, 2e-6 rad/s
    # section states and the integrals of force, force^2, powers over each section
    assert len(r1[4]) == len(r2[4]) == 2
    for (ta, xa, qa), (tb, xb, qb) in zip(r1[4], r2[4]):
        assert abs(ta - tb) < 1e-14
        np.testing.assert_allclose(xb / sim.scale, xa / sim.scale, rtol=0, atol=2e-3)
        big = np.abs(qa) > 1e-3 * np.max(np.abs(qa))  # integrals of size (the net power is ~0)
        np.testing.assert_allclose(qb[big], qa[big], rtol=1e-8)
    # the recorded samples hold both sides of every mode change
    for e in e2:
        if "->" in e.mode:
            assert np.sum(r2[0] == e.t) >= 2


def test_phase_ends_are_exact():
    """The mode changes of the first mesh fall where its mesh position is the
    phase end, to round-off: the phase end is the end of the call."""
    m = load_model("paper_4dof")
    p = m.default_params().replace(J_l=3e-4)
    sim, _, r2 = _both(m, p)
    w = steady_state(m, p).operating_speed
    ends = [m.value(ph.end, p) for ph in m.meshes[0].phases]
    changes = [e for e in r2[3] if e.guard == 0]
    assert len(changes) == 4  # ramp start and end, twice per cycle
    for e in changes:
        i = np.flatnonzero(r2[0] == e.t)[0]  # the sample before the change (old mode)
        pos = m.eval_outputs(e.t, e.x, p, r2[2][i], w)["mesh_position"]
        assert min(abs(pos - end) for end in ends) < 1e-12


def test_two_stage_train_agrees():
    """Two meshes: the second mesh's stiffness phases are guards inside the
    first mesh's phases, located as Simulator.run locates them."""
    m = load_model("two_stage_reducer")
    p = m.default_params()
    sim, r1, r2 = _both(m, p)
    k1 = [(e.kind, e.guard) for e in r1[3]]
    k2 = [(e.kind, e.guard) for e in r2[3]]
    assert k1 == k2
    t1, t2 = np.array([e.t for e in r1[3]]), np.array([e.t for e in r2[3]])
    np.testing.assert_allclose(t2, t1, rtol=0, atol=1e-10)
    np.testing.assert_allclose(r2[4][-1][1] / sim.scale, r1[4][-1][1] / sim.scale, rtol=0, atol=1e-2)


def test_speed_prescribed_driver_is_not_applicable():
    """With the first mesh's driving body speed-prescribed its angle is the
    time: the phase flow declines and the steady state uses Simulator.run."""
    m = load_model("gear_rattle_1dof")
    sim = _cached_simulator(m, SolverOptions(), (), None)
    assert not phase_flow(sim).applicable
    ss = steady_state(m, m.default_params())
    assert ss.periodic


@pytest.mark.parametrize("name,J_l", [("paper_4dof", 7.5e-3), ("two_stage_reducer", None)])
def test_summary_extrema_are_those_of_all_samples(name, J_l):
    """SteadyState.summary evaluates the force at the event samples only
    (its extrema are located events or mode changes): the same min and max
    as over every sample, separation and two meshes included."""
    m = load_model(name)
    p = m.default_params() if J_l is None else m.default_params().replace(J_l=J_l)
    ss = steady_state(m, p, analyse_periods=2)
    for mesh in (mm.name for mm in m.meshes):
        s = ss.summary(mesh)
        F = ss.solution[f"{mesh}_force"]
        assert s["min"] == F.min() and s["max"] == F.max()


@pytest.mark.parametrize("reading", ["table2", "ramp_ends", "ramp_start", "step"])
def test_markers_on_phase_boundaries_are_logged_once(reading):
    """K and L of a reading that puts them at a phase end (a step, a ramp's
    start or end) cross exactly at the end of a call (of a window for
    Simulator.run), late or early by round-off: logged once per cycle by
    both, at the same time (the report's readings run on them)."""
    from mgtool.analysis.margins import READINGS, MarginAnalysis, load_for_reading
    rd = READINGS[reading]
    m = load_for_reading("paper_4dof", rd)
    an = MarginAnalysis(m, config=rd.config)
    p = m.default_params().replace(J_l=2e-3)
    ss = an.steady(p)
    x0, w = ss.solution.x[0], ss.solution.w_ref
    d0 = m.initial_mode(x0, p, 0.0, w)
    r1 = an.sim.run(p, x0, 0.0, d0, w, sections=2)
    r2 = phase_flow(an.sim).run(p, x0, 0.0, d0, w, sections=2)
    changes = np.array([e.t for e in r2[3] if "->" in e.mode])
    for kind in ("K", "L"):
        t1 = [e.t for e in r1[3] if e.kind == kind]
        t2 = [e.t for e in r2[3] if e.kind == kind]
        assert len(t1) == len(t2) == 2, (kind, t1, t2)  # once per cycle
        np.testing.assert_allclose(t2, t1, rtol=0, atol=1e-11)
        if reading == "step":  # on the steps: at a stiffness change each
            assert all(np.min(np.abs(changes - t)) < 1e-12 for t in t2)


@pytest.mark.parametrize("J_l", [3e-4, 2e-3, 7.5e-3])
def test_an_output_event_exactly_zero_on_the_grid_is_logged(J_l):
    """The markers K and L of the Table 2 reading are linear in the driving
    angle, which is the phase flow's grid variable: a marker scaled by 1e-6
    (the same zero, other units) reaches exactly 0 at a grid point. Both
    integrations log it once a cycle at the marker's own instant (the
    crossing counted in the interval it ends; it was lost to the cubic's
    round-off at the interval's end, on one marker at each of these J_l)."""
    from mgtool.analysis.margins import READINGS, load_for_reading
    from mgtool.solve.solution import OutputEvent
    m = load_for_reading("paper_4dof", READINGS["table2"])
    kinds = list(m.marker_kinds)
    extra = {f"tiny_{k}": 1e-6 * e for k, e in zip(kinds, m.marker_exprs)}
    sim = steady_simulator(m, SolverOptions(), [OutputEvent(f"{k}_tiny", f"tiny_{k}", +1) for k in kinds], extra)
    p = m.default_params().replace(J_l=J_l)
    ss = steady_state(m, p, simulator=sim)
    x0, w = ss.solution.x[0], ss.solution.w_ref
    d0 = m.initial_mode(x0, p, 0.0, w)
    for run in (sim.run(p, x0, 0.0, d0, w, sections=2), phase_flow(sim).run(p, x0, 0.0, d0, w, sections=2)):
        for k in kinds:
            own = [e.t for e in run[3] if e.kind == k]
            tiny = [e.t for e in run[3] if e.kind == f"{k}_tiny"]
            assert len(own) == len(tiny) == 2, (k, own, tiny)
            np.testing.assert_allclose(tiny, own, rtol=0, atol=1e-11)
