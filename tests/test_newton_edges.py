"""Edges of the inexact Newton shooting (mgtool.solve.steady): a start that is
already the fixed point, and a cold start whose first, loose map evaluation
is followed by the exact ones before anything is declared converged."""
import numpy as np
import pytest

from mgtool.model.loading import load_model
from mgtool.model import ModelBuilder, constant_stiffness
from mgtool.model.params import Parameter
from mgtool.solve.steady import steady_state


def _constant_pair():
    """A speed-driven pinion and a wheel under a constant drag through a
    constant-stiffness mesh: the static equilibrium is the steady motion."""
    b = ModelBuilder("pair", (Parameter("J", "kg m^2", 1e-4, lower=0.0, lower_open=True),
                              Parameter("T_drag", "N m", 2.0)))
    b.body("pinion", 1.0, kinematic_speed=100.0)
    b.body("wheel", b.p["J"])
    b.mesh("mesh", "pinion", "wheel", 0.05, 0.05, 20, constant_stiffness(1e8), 50.0)
    b.torque("drag", "wheel", lambda omega: -b.p["T_drag"])
    return b.build()


def test_start_at_the_fixed_point():
    """Residual exactly zero at the start (no step to take, no 0/0 in the
    Broyden update or the contraction): periodic, force = drag / radius."""
    m = _constant_pair()
    ss = steady_state(m, m.default_params())
    assert ss.periodic and ss.method == "newton", ss.method_note
    assert np.all(np.isfinite(ss.jacobian))
    s = ss.summary()
    np.testing.assert_allclose([s["min"], s["max"], s["mean"]], 2.0 / 0.05, rtol=1e-9)


def test_warm_start_from_its_own_orbit():
    """Started from its own section state and Jacobian, Newton needs one
    exact map evaluation and the analysed period repeats the orbit."""
    m = load_model("paper_4dof")
    p = m.default_params().replace(J_l=3e-4)
    ss = steady_state(m, p)
    again = steady_state(m, p, start=ss.section_state())
    assert again.periodic and again.method == "newton"
    assert again.periods_run <= 2
    np.testing.assert_allclose(again.summary()["max"], ss.summary()["max"], rtol=1e-9)


def test_cold_start_converges_on_exact_evaluations():
    """The first (loose, rtol 1e-5) evaluation never decides convergence:
    the result equals the run-in's to its tolerance, with and without tooth
    separation."""
    m = load_model("paper_4dof")
    for J in (3e-4, 7.5e-3):
        p = m.default_params().replace(J_l=J)
        a = steady_state(m, p)
        b = steady_state(m, p, method="run_in")
        assert a.method == "newton" and a.mismatch < 1e-8
        for key in ("min", "max"):
            rng = b.summary()["max"] - b.summary()["min"]
            assert abs(a.summary()[key] - b.summary()[key]) < 1e-7 * rng


def test_the_note_counts_the_predicted_last_step(monkeypatch):
    """Newton's last step is taken unevaluated when the contraction predicts
    it below tol: the note counts it (a step after each evaluation)."""
    import re

    import mgtool.solve.steady as st
    from mgtool.solve import newton, runin, section, steady  # noqa: F401
    seen = []
    orig = st._newton
    monkeypatch.setattr(st, "_newton", lambda *a, **k: seen.append(orig(*a, **k)) or seen[-1])
    m = load_model("paper_4dof")
    ss = steady_state(m, m.default_params().replace(J_l=3e-4))
    nres = seen[-1]
    steps, maps = map(int, re.search(r"(\d+) step\(s\), (\d+) map evaluation", ss.method_note).groups())
    assert nres.predicted and nres.reason == "converged (predicted)"  # the case this test is about
    assert maps == len(nres.history) and steps == maps


def test_a_failed_warm_start_is_retried_cold_before_the_run_in():
    """Two motions coexist on the rattle model at Omega = 1000 rad/s (c_m =
    50): from the orbit at 800 rad/s Newton does not converge; the cold
    start finds the period-1 motion a cold steady state finds (before, the
    run-in from the warm iterate landed on a double-sided rattle)."""
    m = load_model("gear_rattle_1dof")
    s800 = steady_state(m, m.params(Omega=800.0, c_m=50.0))
    p = m.params(Omega=1000.0, c_m=50.0)
    cold = steady_state(m, p)
    warm = steady_state(m, p, start=s800.section_state())
    assert cold.method == warm.method == "newton" and warm.periodic
    assert "the last run from the static equilibrium" in warm.method_note
    assert "[from the given start state: Newton" in warm.method_note
    a, b = cold.summary(), warm.summary()
    rng = a["max"] - a["min"]
    for key in ("min", "max", "mean"):
        assert abs(a[key] - b[key]) < 1e-7 * rng, key


def test_a_mode_that_barely_decays_is_not_reported_periodic():
    """A load of 1e10 kg m^2: its slow mode (|mu| = 1 - 3.5e-12) leaves the
    fixed point along it undetermined; the section test passed with the
    mean mesh force 0.23 % off T_l / r_b2 (a torque balance any periodic
    motion obeys). Reported as not periodic, with the multiplier; at
    1e6 kg m^2 the mean force is right to 1e-6 and the result periodic."""
    m = load_model("paper_4dof")
    p = m.default_params().replace(J_l=1e10)
    ss = steady_state(m, p)
    assert not ss.periodic and "Floquet multiplier within" in ss.method_note
    q = m.default_params().replace(J_l=1e6)
    ok = steady_state(m, q)
    assert ok.periodic
    assert abs(ok.means["mesh_force"] / (q["T_l"] / q["r_b2"]) - 1) < 1e-6


def test_an_accuracy_floor_is_not_taken_for_a_subharmonic():
    """The rattle model at 1e-3 of its load is exactly linear in the load,
    its motion period 1; its ranges are small against the absolute
    tolerance, consecutive sections agree to ~3e-8 only, and sections two
    apart happened to agree to 1e-8: that was reported as period 2. Now: not
    periodic, the message naming the accuracy floor and what to tighten;
    with a tighter atol the period-1 motion, at 1e-3 of the full load's forces."""
    from mgtool.solve.options import SolverOptions
    m = load_model("gear_rattle_1dof")
    light = steady_state(m, m.params(T_drag=2e-3))
    assert not (light.periodic and light.k_periodic > 1), light.method_note
    if not light.periodic:
        assert "accuracy floor" in light.method_note, light.method_note
    tight = steady_state(m, m.params(T_drag=2e-3), SolverOptions(atol=1e-13))
    full = steady_state(m, m.params(T_drag=2.0))
    assert tight.periodic and tight.k_periodic == 1
    for key in ("min", "max", "mean"):
        assert tight.summary()[key] == pytest.approx(1e-3 * full.summary()[key], rel=1e-6)


def test_a_close_warm_start_takes_its_first_step_unevaluated(monkeypatch):
    """At a sweep's tol 1e-7 a start 1e-5 away (a predictor's) takes one map
    and the analysis measures the step, and so does one 2.5e-4 away (0.1 %
    off: on this orbit no mesh changes contact, so the first step contracts
    by ~1e-5 with no quadratic term; the rule with the separation's
    quadratic term took a second map for it); a start 3e-3 away (a neighbour
    1 % off) is not that close and is evaluated again. All agree with the
    cold steady state to the tolerance; at the default tol 1e-8 the rule
    never applies (the warm map's error, ~5e-8, is above it)."""
    import mgtool.solve.steady as st
    from mgtool.solve import newton, runin, section, steady  # noqa: F401
    seen = []
    orig = st._newton
    monkeypatch.setattr(st, "_newton", lambda *a, **k: seen.append(orig(*a, **k)) or seen[-1])
    m = load_model("paper_4dof")
    p = m.default_params().replace(J_l=3e-4)
    cold = steady_state(m, p, tol=1e-7)
    rng = cold.summary()["max"] - cold.summary()["min"]
    for J, one_map in ((3e-4 * (1 + 1e-4), True), (3e-4 * 1.001, True), (3e-4 * 1.01, False)):
        start = steady_state(m, m.default_params().replace(J_l=J), tol=1e-7).section_state()
        for tol, expect in ((1e-7, one_map), (1e-8, False)):
            ss = steady_state(m, p, tol=tol, start=start)
            nres = seen[-1]
            assert ss.periodic and ss.method == "newton" and ss.mismatch < tol
            assert (len(nres.history) == 1 and nres.predicted) == expect, (J, tol, nres.history)
            for key in ("min", "max", "mean"):
                assert abs(ss.summary()[key] - cold.summary()[key]) < 10 * tol * rng, key


@pytest.mark.parametrize("name, par, value", [("parametric_duffing", "Omega", 4200.0),
                                               ("paper_4dof", "J_l", 7.5e-3)])
def test_the_map_error_per_rtol_that_the_first_step_counts_on(name, par, value):
    """The first-step rule counts a map's error as MAP_ERROR rtol stiffness
    phase by stiffness phase and TIME_MAP_ERROR rtol over the time sections
    of a speed-prescribed drive: measured against the map at the options'
    rtol (1e-10) on the converged orbit, at rtol 1e-8 and 1e-9 the
    phase-by-phase map stays within 2 MAP_ERROR rtol, the time-section map
    is several times MAP_ERROR and within TIME_MAP_ERROR (on a 120-point
    Duffing sweep at tol 1e-7 the analysis took 78 chord steps after first
    steps taken on MAP_ERROR there, 30 on TIME_MAP_ERROR)."""
    import mgtool.solve.steady as st
    from mgtool.solve import newton, runin, section, steady  # noqa: F401
    from mgtool.solve.options import SolverOptions
    m = load_model(name)
    opts = SolverOptions()
    p = m.default_params().replace(**{par: value})
    ss = steady_state(m, p, tol=1e-9)
    w = st.operating_speed(m, p)
    coords = st.SectionCoordinates(m, p)
    smap = section._section_map(steady.steady_simulator(m, opts), ss.section_cycles)
    y = coords.to_section(ss.section_state().state(m, coords.ratios, w), w)
    ref, _, X = smap(p, w, coords, y, rtol=opts.rtol)
    scale = np.maximum(np.ptp(X @ coords.R.T, axis=0), coords.floor(opts))
    ratios = [newton._scaled(smap(p, w, coords, y, rtol=rt)[0] - ref, scale) / rt for rt in (1e-8, 1e-9)]
    if coords.autonomous:
        assert max(ratios) < 2 * newton.MAP_ERROR, ratios
    else:
        assert 3 * newton.MAP_ERROR < max(ratios) < newton.TIME_MAP_ERROR, ratios


def test_a_first_step_that_misses_is_finished_by_the_analysis(monkeypatch):
    """Forced (every warm start taken as close): a start 1 % away lands
    ~1e-6 off, above tol; the analysis's chord steps finish it, and the
    result agrees with the cold one."""
    import mgtool.solve.steady as st
    from mgtool.solve import newton, runin, section, steady  # noqa: F401
    monkeypatch.setattr(newton, "MAP_ERROR", -1e6)
    m = load_model("paper_4dof")
    p = m.default_params().replace(J_l=3e-4)
    cold = steady_state(m, p)
    start = steady_state(m, m.default_params().replace(J_l=3.03e-4)).section_state()
    ss = steady_state(m, p, start=start)
    assert ss.periodic and ss.method == "newton" and "chord step" in ss.method_note, ss.method_note
    rng = cold.summary()["max"] - cold.summary()["min"]
    for key in ("min", "max", "mean"):
        assert abs(ss.summary()[key] - cold.summary()[key]) < 1e-7 * rng, key


def test_a_far_warm_start_gives_up_early_and_starts_again_cold(monkeypatch):
    """A start from far across a change of motion (the orbit at J_l = 5e-4
    for 2e-2; in a 16-point sweep the predictor extrapolated such starts):
    Newton iterates from such starts wandered for 12 steps, their maps
    chattering for seconds; now Newton stops after steps that do not halve
    the residual, and the cold start finds the steady state the cold start
    alone finds."""
    import mgtool.solve.steady as st
    from mgtool.solve import newton, runin, section, steady  # noqa: F401
    seen = []
    orig = st._newton
    monkeypatch.setattr(st, "_newton", lambda *a, **k: seen.append(orig(*a, **k)) or seen[-1])
    monkeypatch.setattr(newton, "WARM_FAR", 10.0)  # the start is used (its residual is ~0.35)
    m = load_model("paper_4dof")
    p = m.default_params().replace(J_l=2e-2)
    start = steady_state(m, m.default_params().replace(J_l=5e-4), tol=1e-7).section_state()
    cold = steady_state(m, p, tol=1e-7)
    seen.clear()
    warm = steady_state(m, p, tol=1e-7, start=start)
    assert warm.periodic and warm.method == "newton", warm.method_note
    assert "not contracting" in warm.method_note and "from the static equilibrium" in warm.method_note
    assert len(seen) == 2 and len(seen[0].history) <= 6
    rng = cold.summary()["max"] - cold.summary()["min"]
    for key in ("min", "max", "mean"):
        assert abs(warm.summary()[key] - cold.summary()[key]) < 1e-6 * rng, key


@pytest.mark.parametrize("Omega", [4400.0, 4800.0])
def test_a_loose_map_far_below_its_prediction_is_measured_again(Omega):
    """parametric_duffing near its principal parametric resonance (|mu| ~
    0.96): the orbit Jacobian's step lands at ~5e-4, far below the residual
    its loose map tolerance was chosen for; measured at that tolerance the
    residual was half noise, the next step went back up and Newton gave up
    (the run-in then called the motion not periodic). Now it is measured
    again: periodic by Newton, at the orbit shooting with sensitivities
    finds (mgtool.solve.periodic, independent of the section map)."""
    from mgtool.solve.periodic import PeriodicSolver
    m = load_model("parametric_duffing")
    p = m.params(Omega=Omega)
    ss = steady_state(m, p)
    assert ss.periodic and ss.method == "newton", ss.method_note
    ps = PeriodicSolver(m)
    orb = ps.shoot(p)
    y = ps.to_section(p, ss.section_state().state(m, m.ratios(p), orb.w_ref), orb.w_ref)
    scale = np.maximum(np.abs(orb.y), 1e-12)
    assert np.max(np.abs(y - orb.y) / scale) < 1e-6


@pytest.mark.parametrize("Omega, attracts", [(4530.0, False), (4655.2, True)])
def test_whether_the_fixed_point_attracts_is_decided_on_its_orbit_matrix(Omega, attracts):
    """parametric_duffing past its period-doubling: the period-1 orbit's
    multipliers from shooting with sensitivities (mgtool.solve.periodic) are
    -1.023 at Omega = 4530 (repels) and -0.976 at 4655.2 (attracts). Broyden's
    matrix said 0.942 and 1.072, so the repelling orbit was reported as the
    steady state and the attracting one went to the run-in (not periodic).
    Now the converged orbit's own matrix decides: the multipliers agree to
    1e-3 with shooting, the repelling orbit hands over to the run-in from
    the static equilibrium, which finds the period-2 motion."""
    from mgtool.solve.periodic import PeriodicSolver
    m = load_model("parametric_duffing")
    p = m.params(Omega=Omega)
    exact = np.max(np.abs(PeriodicSolver(m).shoot(p).floquet.multipliers))
    assert (exact < 1) == attracts
    ss = steady_state(m, p, tol=1e-7)
    assert ss.periodic, ss.method_note
    if attracts:
        assert ss.method == "newton" and ss.k_periodic == 1
        assert abs(np.max(np.abs(ss.multipliers)) - exact) < 1e-3
    else:
        assert ss.method == "run_in" and ss.k_periodic == 2, ss.method_note
        est = float(ss.method_note.split("|mu| = ")[1].split()[0])  # the note's estimate
        assert abs(est - exact) < 1e-3


def test_a_warm_start_no_closer_than_the_static_equilibrium_is_not_used():
    """gear_rattle_1dof with little damping (c_m = 20) at Omega = 640.7 rad/s
    from the orbit at 582.5 (10 % below): the start's residual is 0.94, no
    better than the static equilibrium's; from it Newton wandered 11 steps
    to a coexisting orbit of +-19 kN (the cold start: 1.3-6 N). The start is
    not used: the result is the cold one, whatever the neighbour."""
    m = load_model("gear_rattle_1dof")
    p = m.params(T_drag=0.2, c_m=20.0, Omega=640.7)
    nb = steady_state(m, m.params(T_drag=0.2, c_m=20.0, Omega=640.7 / 1.1))
    warm = steady_state(m, p, start=nb.section_state())
    cold = steady_state(m, p)
    assert warm.periodic and "not used: the start's residual" in warm.method_note, warm.method_note
    a, b = warm.summary(), cold.summary()
    for key in ("min", "max", "mean"):
        assert a[key] == pytest.approx(b[key], rel=1e-9, abs=1e-9 * (b["max"] - b["min"])), key
    assert abs(a["mean"] - 0.2 / p["r_b2"]) < 1e-6 * a["mean"]  # the drag balance


@pytest.mark.parametrize("name, par, value", [("parametric_duffing", "Omega", 4400.0),
                                               ("paper_4dof", "J_l", 7.5e-3)])
def test_a_loose_map_is_used_only_where_its_error_is_below_one_percent(name, par, value):
    """Inexact Newton: a map evaluated at a loose rtol measures a residual
    to 1 %, its error counted as the map's kind has it (MAP_ERROR rtol
    phase by phase, TIME_MAP_ERROR rtol over time sections); one that comes
    out closer is measured again at the tolerance it needs (the same
    iterate evaluated next).  Before the time sections' error was counted
    here too, a 120-point Duffing sweep took 617 maps, 522 after; counted
    as MAP_ERROR, a loose time-section map here may leave ~50 % of the
    residual it measured in error."""
    import mgtool.solve.steady as st
    from mgtool.solve import newton, runin, section, steady  # noqa: F401
    from mgtool.solve.options import SolverOptions
    m = load_model(name)
    opts = SolverOptions()
    p = m.default_params().replace(**{par: value})
    coords = st.SectionCoordinates(m, p)
    merr = newton.MAP_ERROR if coords.autonomous else newton.TIME_MAP_ERROR
    er = newton._decide_rtol(1e-8, opts)
    calls = []
    orig = section.SectionMap.__call__

    def spy(self, p_, w, coords_, y, rtol=None):
        out = orig(self, p_, w, coords_, y, rtol=rtol)
        scale = np.maximum(np.ptp(out[2] @ coords_.R.T, axis=0), coords_.floor(opts))
        calls.append((np.array(y, float), er if rtol is None else rtol, newton._scaled(out[0] - y, scale)))
        return out

    section.SectionMap.__call__ = spy
    try:
        ss = steady_state(m, p)
    finally:
        section.SectionMap.__call__ = orig
    assert ss.method == "newton", ss.method_note
    loose = [(k, rt, err) for k, (y, rt, err) in enumerate(calls) if rt > er]
    assert loose, "a cold start evaluates its first maps loosely"
    for k, rt, err in loose:
        again = k + 1 < len(calls) and np.array_equal(calls[k + 1][0], calls[k][0])
        assert again or merr * rt <= 0.01 * err, (k, rt, err)


@pytest.mark.parametrize("name, params, max_periods", [
    ("gear_rattle_1dof", {"Omega": 823.0}, 3000),  # period 4 after 81 sections
    ("parametric_duffing", {"Omega": 4600.0}, 3000),  # period 2 after 418
    ("parametric_duffing", {"Omega": 4514.263216081234}, 3000),  # period 2 next to the flip
    ("paper_4dof", {"J_l": 7.5e-3}, 3000),  # free drive (time and frame rebuilt), tooth separation
    ("parametric_duffing", {"Omega": 4484.0}, 150),  # not periodic: every section far from repeating
    ("paper_4dof", {"J_l": 7.5e-3}, 9),  # stopped on the map: the analysed run starts from its section
])
def test_the_run_in_on_the_map_decides_as_the_event_located_run_in(name, params, max_periods):
    """The run-in integrates a stretch far from repeating by the mode-free
    map and decides event-located: the same verdict, period and section
    count as the run-in event-located throughout, the analysed orbit within
    10 tol of its range, on the clock of the event-located run-in (a free
    drive's time and frame rebuilt from the map's sections)."""
    import mgtool.solve.steady as st
    from mgtool.solve import newton, runin, section, steady  # noqa: F401
    from mgtool.solve.options import SolverOptions
    m = load_model(name)
    opts = SolverOptions()
    p = m.default_params().replace(**params)
    w = st.operating_speed(m, p)
    coords = st.SectionCoordinates(m, p)
    sim = steady.steady_simulator(m, opts)
    ncyc = st.train_section_cycles(m, p, w, None)
    x0 = st.static_equilibrium(m, p, w)
    tol = 1e-7
    COARSE = runin.COARSE_FACTOR
    smap = section._section_map(sim, ncyc)
    smap.calls = 0
    args = (m, p, w, sim, coords, x0, tol, max_periods, 5, 8, 1, opts, __import__("time").perf_counter(), 1e9,
            ncyc)
    on_map = runin._run_in(*args, smap)
    assert smap.calls > 0  # a stretch on the map
    exact = runin._run_in(*args, None)
    (r1, per1, k1, n1, mm1, t1, f1), (r2, per2, k2, n2, mm2, t2, f2) = on_map, exact
    assert (per1, k1, f1) == (per2, k2, f2)
    assert abs(n1 - n2) <= 3  # where it gets below tol: within a few sections
    x1, x2 = r1[1], r2[1]
    rng = np.ptp(x2, axis=0)
    # the same clock: sections apart as many as their counts
    period = r2[0][-1] - r2[0][0]
    assert abs((t1 - t2) - (n1 - n2) * period) < 1e-9 * t2 + 1e-3 * abs(n1 - n2) * period
    if per2:
        # the analysed periods: the same orbit from the same section
        scale = np.maximum(rng, 1e-12)
        assert np.max(np.abs(x1[0] - x2[0])[m.nx // 2:] / scale[m.nx // 2:]) < 10 * tol
    else:
        assert mm2 > COARSE * tol and abs(mm1 - mm2) < 0.01 * mm2, (mm1, mm2)
        # the analysed run from the map's last section: the event-located one's state
        assert np.max(np.abs(x1[0] - x2[0])[m.nx // 2:] / np.maximum(rng, 1e-12)[m.nx // 2:]) < 1e-6
    # the clock: the analysed run starts at the run-in's time, on a section:
    # a whole number of section periods, or the first mesh's driving body at
    # a whole number of section angles
    assert r1[0][0] == t1
    pitch = ncyc * 2 * np.pi / m.phase_table(p)[0][0]
    if coords.autonomous:
        a = m.free_bodies.index(coords.anchor)
        turns = (x1[0][a] + coords.ratios[coords.anchor] * w * t1) / pitch
    else:
        turns = t1 / (ncyc * section._mesh_period(m, p, w, coords))
    assert turns > 4 and abs(turns - round(turns)) < 1e-9, turns


@pytest.mark.parametrize("name, params", [
    ("gear_rattle_1dof", {"Omega": 300.7994, "c_m": 10.8442, "T_drag": 3.1374}),
    ("parametric_duffing", {"Omega": 3928.0938, "c_m": 44.6039}),
])
def test_a_slowly_turning_transient_is_not_taken_for_the_accuracy_floor(name, params):
    """A transient decaying onto a period-1 orbit whose multipliers turn it
    by ~2 pi / k a section (|mu| 0.89-0.97) passes the test of sections k
    apart before that of consecutive ones: the run-in called that the
    accuracy floor, with consecutive sections at 2.5-3.6 tol (these two
    points of a random search of 24). It is the floor only once their
    mismatch stops decaying: here the run-in goes on to the period-1 orbit
    Newton finds."""
    m = load_model(name)
    p = m.default_params().replace(**params)
    run_in = steady_state(m, p, tol=1e-7, method="run_in", max_periods=600)
    newton = steady_state(m, p, tol=1e-7)
    assert newton.method == "newton" and newton.periodic and newton.k_periodic == 1
    assert run_in.periodic and run_in.k_periodic == 1, run_in.method_note
    a, b = run_in.summary(), newton.summary()
    rng = b["max"] - b["min"]
    for key in ("min", "max", "mean"):
        assert abs(a[key] - b[key]) < 10 * 1e-7 * rng / (1 - np.max(np.abs(newton.multipliers))), key


@pytest.mark.parametrize("T_drag", [2e-3, 1e-3, 2e-4])
def test_at_the_accuracy_floor_one_pair_within_tol_is_not_periodicity(T_drag):
    """The rattle model at 1e-3..1e-4 of its load (motion small against the
    absolute tolerance): consecutive sections agree to 2-5e-8 only, sections
    k apart sometimes within tol. Waiting for the mismatch to stop decaying
    before calling that the floor gives its noise time to dip below tol
    once: after a sign of the floor a period-1 verdict needs two pairs in a
    row (at 2e-3 one pair at 6e-9 had passed; the orbit is off the load-
    scaled one by 1e-6 of its range there). At 2e-4 the run-in used to
    report a period-2 motion."""
    m = load_model("gear_rattle_1dof")
    ss = steady_state(m, m.params(T_drag=T_drag))
    assert not ss.periodic and "accuracy floor" in ss.method_note, ss.method_note


def test_newton_after_a_short_run_in_where_every_start_stalls():
    """paper_4dof at J_l = 7.5e-3 just above the upper jump (omega_s =
    291.56 rad/s): Newton from the static equilibrium stalls on the strongly
    nonlinear map. Ten run-in sections and Newton from there find the orbit
    the plain run-in reaches after ~100 sections (its section state within
    the run-in's own tolerance scale), at a quarter of the sections."""
    from mgtool.solve.steady import SHORT_RUN_IN
    m = load_model("paper_4dof")
    p = m.params(J_l=7.5e-3).replace(omega_s=291.5577889447236)
    ss = steady_state(m, p)
    assert ss.periodic and ss.method == "newton", ss.method_note
    assert f"from the state after {SHORT_RUN_IN} run-in sections" in ss.method_note
    ref = steady_state(m, p, method="run_in", max_periods=400)
    assert ref.periodic and ref.periods_run > 2.5 * ss.periods_run
    a, b = ss.section_state(), ref.section_state()
    assert np.max(np.abs(a.speed - b.speed)) < 1e-6 * np.ptp(ss.solution.x[:, m.nx // 2:])
    assert ss.summary()["max"] == pytest.approx(ref.summary()["max"], rel=1e-6)  # the mesh force's
