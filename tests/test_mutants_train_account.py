"""Tests written for single-line mutants of the train period
(``mgtool.solve.train``, ``mgtool.model.train_period``) and of the window
account of the critical values (``mgtool.study.window_account``) that passed
the rest of the suite.

Each test checks one behaviour against something worked out independently
and names in its docstring the mutant it kills (``tools/mutation_check.py``)."""
import copy
import math
from fractions import Fraction

import pytest

from mgtool.errors import ParameterError
from mgtool.model.loading import load_model
from mgtool.model import train_period as tpmod
from mgtool.model.train_period import TrainPeriod, lcm_of_periods, train_cycles_limit
from mgtool.analysis.margins import MIRROR_READING, TSPDR, V_EXT, V_ZERO, MarginAnalysis
from mgtool.analysis.modal import natural_frequency
from mgtool.study.window_account import account_over, required_at, window_account

#: J_l (kg m^2) of the paper model: well inside A, between A and B, past D (B absent)
J_ACCOUNT = (3e-4, 2e-3, 7.5e-3)
#: the account's times and the margins' are the same located events: equal up to round-off (s)
T_TOL = 1e-12


# ------------------------------------------------------------------ window account against the margins
@pytest.fixture(scope="module")
def paper_analysis():
    return MarginAnalysis(load_model("paper_4dof"))


@pytest.fixture(scope="module")
def paper_orbits(paper_analysis):
    """Per J_l: (p, steady state, table2 margins, mirror margins, account).  The mirror reading (D, B at the
    1st / 2nd left turning point after K) reads the same steady state: the same analysis with only its
    reading of the points changed (``margins`` takes the points from ``config``)."""
    an = paper_analysis
    mirror = copy.copy(an)
    mirror.config = TSPDR(points=dict(MIRROR_READING))
    out = {}
    for J in J_ACCOUNT:
        p = an.model.default_params().replace(J_l=J)
        ss = an.steady(p)
        out[J] = (p, ss, an.margins(p, ss).margins, mirror.margins(p, ss).margins, window_account(an, p, ss))
    return out


def _window_starts(an, ss):
    """The first L (single-pair window start) and the first K (double-pair window start), read from the
    steady state's raw events."""
    ev = ss.solution.events
    L0 = next(e.t for e in ev if e.kind == an.alteration_kind["L"])
    K0 = next(e.t for e in ev if e.kind == an.alteration_kind["K"])
    return L0, K0


def _since(mg, name, t0):
    q = mg.points.get(name)
    return None if q is None else q.t - t0


@pytest.mark.parametrize("J", J_ACCOUNT)
def test_window_account_times_are_the_margins_point_times(paper_analysis, paper_orbits, J):
    """The report's window account (``window_account``) against the margin analysis's own located
    points: C, A (table2) are the 1st / 2nd right turning points after L, D, B (table2) the 2nd / 3rd
    velocity maxima after K, D, B (mirror) the 1st / 2nd left turning points after K; each account time
    equals the point's time minus its window start, each window length the closing alteration's time (K,
    L of the margins) minus the start, so that length - time is the margins' lead time; a point the
    margins do not find is absent from the account.  Kills a flipped maxima direction (the known earlier
    mutant ``e.direction == +1`` for the maxima, generated here as "drop USub": the account's D and B
    moved by ~0.8-0.9 half-periods, checked below to be far outside the tolerance), the ``zs[:2]`` /
    ``mx[:3]`` slices widened, ``t_alt - t0`` -> ``+``, ``starts[0]`` -> ``[1]``, the window kinds
    swapped."""
    an = paper_analysis
    p, ss, mg, mirror, acc = paper_orbits[J]
    L0, K0 = _window_starts(an, ss)
    single, double = acc["single"], acc["double"]
    assert single.length == pytest.approx(mg.points["K"].t - L0, abs=T_TOL)
    assert double.length == pytest.approx(mg.points["L"].t - K0, abs=T_TOL)
    checks = [(single.turning, 0, _since(mg, "C", L0), single.length, mg.lead["C"]),
              (single.turning, 1, _since(mg, "A", L0), single.length, mg.lead["A"]),
              (double.maxima, 1, _since(mg, "D", K0), double.length, mg.lead["D"]),
              (double.maxima, 2, _since(mg, "B", K0), double.length, mg.lead["B"]),
              (double.turning, 0, _since(mirror, "D", K0), double.length, mirror.lead["D"]),
              (double.turning, 1, _since(mirror, "B", K0), double.length, mirror.lead["B"])]
    for times, i, want, length, lead in checks:
        if want is None:  # the margins found no such point: neither does the account
            assert len(times) <= i and math.isnan(lead)
            continue
        assert len(times) > i
        assert times[i] == pytest.approx(want, abs=T_TOL)
        assert length - times[i] == pytest.approx(lead, abs=T_TOL)
    # as many points as the docstring says, where the orbit has them: two turning points, three maxima
    # from each window's start up to the next start of its kind (mutants: ``zs[:2]`` -> ``[:3]``,
    # ``mx[:3]`` -> ``[:4]``)
    ev = ss.solution.events
    for a, t0, kind in ((single, L0, "L"), (double, K0, "K")):
        t1 = next(e.t for e in ev if e.kind == an.alteration_kind[kind] and e.t > t0)
        sign = -1 if a is single else +1
        n_turn = sum(1 for e in ev if e.kind == V_ZERO and e.direction == sign and t0 < e.t < t1)
        n_max = sum(1 for e in ev if e.kind == V_EXT and e.direction == -1 and t0 < e.t < t1)
        assert len(a.turning) == min(2, n_turn) and len(a.maxima) == min(3, n_max)
    # the flipped maxima (velocity minima, e.direction == +1) lie far off the margins' D and B: more than
    # half a half-period, 1e8 times the tolerance
    K1 = next(e.t for e in ev if e.kind == an.alteration_kind["K"] and e.t > K0)
    minima = [e.t - K0 for e in ev if e.kind == V_EXT and e.direction == +1 and K0 < e.t < K1]
    for i, name in ((1, "D"), (2, "B")):
        want = _since(mg, name, K0)
        if want is not None and len(minima) > i:
            assert abs(minima[i] - want) > 0.5 * double.half_period


def test_the_comparison_covers_every_point(paper_orbits):
    """At least two J_l values of the comparison above have all of C, A, D, B located (so the check is not
    vacuous), and the one past D has no B in the margins and no 3rd maximum in the account."""
    full = [J for J, (_, _, mg, _, _) in paper_orbits.items() if all(mg.points[k] is not None for k in "ABCD")]
    assert len(full) >= 2
    _, _, mg, _, acc = paper_orbits[7.5e-3]
    assert mg.points["B"] is None and len(acc["double"].maxima) == 2


def test_window_account_frequency_and_half_periods(paper_analysis, paper_orbits):
    """Each window's frequency is mode 2 at that window's stiffness (k_min for L -> K, k_max for K -> L, so
    the single-pair one is the lower), its half-period 1 / (2 f), and every ``*_half_periods`` entry of
    ``as_dict`` the time divided by it (mutants: ``t / half_period`` -> ``t * half_period``; ``0.5 / f``;
    the mode number 2 -> 3)."""
    for J, (p, ss, mg, _, acc) in paper_orbits.items():
        for label, a in acc.items():
            f = natural_frequency(paper_analysis.model, p, 2, label)
            assert a.frequency == pytest.approx(f, rel=1e-12)
            hp = 1.0 / (2.0 * f)
            assert a.half_period == pytest.approx(hp, rel=1e-12)
            d = a.as_dict()
            assert d["window"] == label and d["value"] == J
            assert d["frequency_Hz"] == a.frequency and d["half_period_s"] == pytest.approx(hp, rel=1e-12)
            assert d["length_s"] == a.length
            assert d["length_half_periods"] == pytest.approx(a.length / hp, rel=1e-12)
            assert d["turning_s"] == list(a.turning) and d["maxima_s"] == list(a.maxima)
            for key in ("turning", "maxima"):
                assert d[f"{key}_half_periods"] == pytest.approx([t / hp for t in d[f"{key}_s"]], rel=1e-12)
            assert a.in_half_periods(None) is None
        assert acc["single"].frequency < acc["double"].frequency


def test_window_account_reads_the_steady_state_it_is_given(paper_analysis, paper_orbits):
    """With ``ss`` given, that orbit is read and no steady state is computed (mutant: ``ss if ss is not None``
    -> ``is None``, which computed it again)."""
    p, ss, _, _, acc = paper_orbits[2e-3]
    no_steady = copy.copy(paper_analysis)

    def refuse(*a, **kw):
        raise AssertionError("window_account computed a steady state it was given")
    no_steady.steady = refuse
    again = window_account(no_steady, p, ss)
    assert {k: v.as_dict() for k, v in again.items()} == {k: v.as_dict() for k, v in acc.items()}


def test_account_over_is_window_account_at_each_value(paper_analysis, paper_orbits):
    """``account_over`` gives one row per value, in order: the windows of ``window_account`` at that value
    (warm-started, so equal to the cold orbit's to well inside a half-period's 1e-6), the base parameters
    applied (``T_l`` here: a different orbit) (mutants: the arguments of ``window_account`` swapped;
    ``base or {}``)."""
    an = paper_analysis
    rows = account_over(an, [3e-4, 2e-3])
    assert [r["value"] for r in rows] == [3e-4, 2e-3]
    for r in rows:
        assert r["error"] == ""
        acc = paper_orbits[r["value"]][4]
        for label, a in acc.items():
            d = a.as_dict()
            assert r[label]["frequency_Hz"] == pytest.approx(d["frequency_Hz"], rel=1e-12)
            assert r[label]["length_half_periods"] == pytest.approx(d["length_half_periods"], abs=1e-6)
            for key in ("turning_half_periods", "maxima_half_periods"):
                assert r[label][key] == pytest.approx(d[key], abs=1e-6)
    # a base parameter is applied: at T_l = 24 N m the account is that of the orbit at T_l = 24 N m
    T = 24.0
    (row,) = account_over(an, [2e-3], base={"T_l": T})
    p = an.model.default_params().replace(T_l=T, J_l=2e-3)
    want = window_account(an, p, an.steady(p))["single"].as_dict()
    assert row["single"]["turning_half_periods"] == pytest.approx(want["turning_half_periods"], abs=1e-6)
    cold = paper_orbits[2e-3][4]["single"].as_dict()
    assert abs(row["single"]["turning_half_periods"][0] - cold["turning_half_periods"][0]) > 1e-4


# ------------------------------------------------------------------ required_at: log-linear interpolation
def _row(J, length, turning, maxima, f=1000.0, windows=("single", "double")):
    w = {"length_half_periods": length, "frequency_Hz": f, "turning_half_periods": list(turning),
         "maxima_half_periods": list(maxima)}
    return {"value": J, "error": "", **{k: dict(w) for k in windows}}


def test_required_at_interpolates_log_linearly_between_the_rows_around_the_value():
    """Between rows at J = 1e-3 and 4e-3 the weight of the upper row at 1.5e-3 is ln(1.5) / ln(4) = 0.292
    (worked out here); every quantity is (1 - w) a + w b, a missing point (None) stays missing, a failed
    row in between is skipped, a window absent from one row is absent from the result, a value outside
    the rows gives {} (mutants: the failed rows kept instead of the good ones; ``lo is None`` -> ``is not
    None``; ``(1 - w) * a`` -> ``(1 - w) / a``; the maxima's rows swapped in the ``zip``)."""
    rows = [_row(1e-3, 2.0, (0.5, 1.5), (1.0, 3.0, None), f=1000.0),
            {"value": 2e-3, "error": "steady state failed"},
            _row(4e-3, 4.0, (0.9, 2.5), (2.0, 5.0, 7.0), f=600.0, windows=("single",))]
    rows[2]["double"] = None  # never read: the window is not in the row
    del rows[2]["double"]
    w = math.log(1.5) / math.log(4.0)
    got = required_at(rows, 1.5e-3)
    assert set(got) == {"single"}
    s = got["single"]
    assert s["length_half_periods"] == pytest.approx((1 - w) * 2.0 + w * 4.0, rel=1e-14)
    assert s["frequency_Hz"] == pytest.approx((1 - w) * 1000.0 + w * 600.0, rel=1e-14)
    assert s["turning_half_periods"] == pytest.approx([(1 - w) * 0.5 + w * 0.9, (1 - w) * 1.5 + w * 2.5],
                                                      rel=1e-14)
    assert s["maxima_half_periods"][:2] == pytest.approx([(1 - w) * 1.0 + w * 2.0, (1 - w) * 3.0 + w * 5.0],
                                                         rel=1e-14)
    assert s["maxima_half_periods"][2] is None
    # at a row's own value: that row (weight 0), both windows
    at = required_at(rows, 1e-3)
    assert at["single"]["turning_half_periods"] == [0.5, 1.5] and at["double"]["length_half_periods"] == 2.0
    assert required_at(rows, 5e-4) == {} and required_at(rows, 5e-3) == {}
    assert required_at([rows[1]], 2e-3) == {}


# ------------------------------------------------------------------ train_steady_state: what it passes on
@pytest.fixture(scope="module")
def reducer():
    """The shipped two-stage reducer with the motor at prescribed speed (as in test_multistage)."""
    return load_model("two_stage_reducer", drive="speed")


def _passed_on(monkeypatch, model, p, **kw):
    """The keyword arguments ``train_steady_state`` hands to ``steady_state`` (a stub: no integration),
    after checking that the model, the parameters and the options are passed in their places."""
    import mgtool.solve.train as train
    from mgtool.solve.options import SolverOptions
    seen = {}
    options = SolverOptions(rtol=1e-9)

    def stub(model_, p_, options_, **kwargs):
        assert model_ is model and p_ is p and options_ is options
        seen.update(kwargs)
        return "steady"
    monkeypatch.setattr(train, "steady_state", stub)
    assert train.train_steady_state(model, p, options, **kw) == "steady"
    return seen


def test_train_run_in_budget_is_600_section_cycles_and_at_least_20_train_periods(monkeypatch, reducer):
    """The default run-in budget, by its documented rule worked out here: 600 cycles of the section mesh
    in whole train periods, at least 20 train periods.  Paper model: 1 cycle per period -> 600;
    reducer 20:30 / 23:46: 30 cycles -> 600 // 30 = 20; 28:20 at the intermediate shaft: 7 cycles -> 600 // 7
    = 85 (not 85.7); a given ``max_periods`` is used as it is (mutants: ``max_periods is None`` -> ``is not
    None``; 20 -> 21; 600 -> 601; ``//`` -> ``/``; ``max(c, 1)`` -> ``max(c, 2)``)."""
    paper = load_model("paper_4dof")
    cases = [(paper, paper.default_params(), 1), (reducer, reducer.default_params(), 30),
             (reducer, reducer.params(z_2=28.0, z_3=20.0), 7)]
    from mgtool.model.motor import operating_speed
    for model, p, cycles in cases:
        assert model.train_period(p, operating_speed(model, p)).section_cycles == cycles
        budget = _passed_on(monkeypatch, model, p)["max_periods"]
        assert budget == max(600 // cycles, 20) and type(budget) is int
    assert [max(600 // c, 20) for _, _, c in cases] == [600, 20, 85]
    assert _passed_on(monkeypatch, reducer, reducer.default_params(), max_periods=7)["max_periods"] == 7


def test_train_steady_state_passes_periods_and_tolerance_and_drops_the_period_multiple(monkeypatch, reducer):
    """``train_periods`` whole periods analysed, the tolerance and other keywords passed on, and
    ``max_period_multiple`` not passed (the section is the train period itself); model, parameters and
    options in their places (mutants: ``kwargs.pop("max_period_multiple", None)`` ->
    ``kwargs.pop(None, "max_period_multiple")``, which left it in; ``steady_state(p, model, ...)``)."""
    p = reducer.default_params()
    seen = _passed_on(monkeypatch, reducer, p, train_periods=3, tol=1e-9, max_period_multiple=2, min_periods=2)
    assert seen["analyse_periods"] == 3 and seen["tol"] == 1e-9 and seen["min_periods"] == 2
    assert "max_period_multiple" not in seen


@pytest.mark.parametrize("n", [0, -1, 1.5, 2.5])
def test_train_periods_must_be_a_whole_number_at_least_one(monkeypatch, reducer, n):
    """(mutants: ``or`` -> ``and`` in the check, which let 0 and 1.5 through; ``< 1`` -> ``<= 1``)"""
    with pytest.raises(ValueError, match="must be a whole number >= 1"):
        _passed_on(monkeypatch, reducer, reducer.default_params(), train_periods=n)
    assert _passed_on(monkeypatch, reducer, reducer.default_params(), train_periods=1)["analyse_periods"] == 1


# ------------------------------------------------------------------ train period: limit, lcm, as_dict
def test_train_cycles_limit_range_and_restore():
    """The limit is a whole number 1..MAX_TRAIN_CYCLES (both ends allowed; a bool, a float, 0 and one above
    refused), set inside the block and restored after it, also after an error; ``None`` leaves it
    (mutants: the chain of ``or`` in the check; ``not`` dropped; ``<=`` -> ``<`` at either end)."""
    default = tpmod.LONG_TRAIN_CYCLES
    for ok in (1, tpmod.MAX_TRAIN_CYCLES, 37):
        with train_cycles_limit(ok):
            assert tpmod.LONG_TRAIN_CYCLES == ok
        assert tpmod.LONG_TRAIN_CYCLES == default
    for bad in (0, -3, tpmod.MAX_TRAIN_CYCLES + 1, True, 2.0, "30"):
        with pytest.raises(ParameterError, match="outside the allowed range 1..20,000"):
            with train_cycles_limit(bad):
                pass
        assert tpmod.LONG_TRAIN_CYCLES == default
    with pytest.raises(RuntimeError):
        with train_cycles_limit(5):
            raise RuntimeError
    assert tpmod.LONG_TRAIN_CYCLES == default
    with train_cycles_limit(None):
        assert tpmod.LONG_TRAIN_CYCLES == default


def test_lcm_of_periods_refuses_an_empty_list_and_a_rate_not_positive():
    """Worked out by hand: rates 1/2 and 1/3 turn whole after R = 6, 3/4 and 5/6 after lcm(4, 6) /
    gcd(3, 5) = 12, 5/2 and 7/3 after 6; an empty list, 0 and a negative rate are refused
    (mutants: ``not rates or any(...)`` -> ``and``; ``q <= 0`` -> ``q <= 1``; the lcm and gcd swapped)."""
    assert lcm_of_periods([Fraction(1, 2), Fraction(1, 3)]) == 6
    assert lcm_of_periods([Fraction(3, 4), Fraction(5, 6)]) == 12
    R = lcm_of_periods([Fraction(3, 4), Fraction(5, 6)])
    assert all((R * q).denominator == 1 for q in (Fraction(3, 4), Fraction(5, 6)))
    assert lcm_of_periods([Fraction(5, 2), Fraction(7, 3)]) == Fraction(6, 1)
    for bad in ([], [Fraction(0)], [Fraction(1, 2), Fraction(-1, 3)], [Fraction(3), Fraction(0)]):
        with pytest.raises(ValueError, match="rates must be positive"):
            lcm_of_periods(bad)


def test_train_period_as_dict_types():
    """A rational period: cycles as int, revolutions as float; not rational: cycles as float (mutant:
    the ``int``/``float`` choice inverted)."""
    rat = TrainPeriod({"m1": 30, "m2": 23}, 0.0628, 0, 30, {"w": Fraction(1)}, note="")
    d = rat.as_dict()
    assert d["cycles"] == {"m1": 30, "m2": 23} and all(type(v) is int for v in d["cycles"].values())
    assert d["revolutions"] == {"w": 1.0} and type(d["revolutions"]["w"]) is float
    assert d["seconds"] == 0.0628 and d["section_cycles"] == 30 and d["rational"] is True
    irr = TrainPeriod({"m1": 1.0, "m2": 0.7071}, 0.002, 0, 1, {"w": 0.35}, rational=False, note="x")
    d = irr.as_dict()
    assert d["cycles"] == {"m1": 1.0, "m2": 0.7071} and type(d["cycles"]["m1"]) is float
    assert d["rational"] is False and d["note"] == "x" and d["too_long"] is False
