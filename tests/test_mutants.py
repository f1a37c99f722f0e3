"""Tests written for single-line mutants that passed the rest of the suite.

Each test checks one behaviour against something worked out independently
(a closed-form root, the secant formula written out here, an analytic
system, a balance law) and names in its docstring the mutant it kills (a
hand-made mutation audit of margins, search, tspdr, reduce, sweep, modal,
spectrum and orbit; the table is in docs/testing.md, section 6)."""
import math

import numpy as np
import pytest

from mgtool.search import find_zero


# ------------------------------------------------------------------ search (Sect. 3.3, Fig. 10)
def test_search_brackets_a_margin_that_increases_through_zero():
    """A sign change from - to + is a bracket as much as + to -
    (mutant: ``_sign_bracket`` kept only ``v0 > 0 > v1``)."""
    root = 0.37
    r = find_zero(lambda q: math.tanh(50 * (q - root)), [0.1, 0.9], 0.0, 1.0, xtol=1e-10, log=False)
    assert r.converged and r.status == "converged"
    assert r.value == pytest.approx(root, abs=1e-9)
    r = find_zero(lambda q: math.tanh(5 * math.log(q / 2e-3)), [1e-4, 1e-2], 5e-5, 3e-2, xtol=1e-9)
    assert r.converged and r.value == pytest.approx(2e-3, rel=1e-8)


def _first_new_call(f, seeds, lo, hi):
    calls = []

    def g(q):
        calls.append(q)
        return f(q)
    find_zero(g, seeds, lo, hi, log=False, xtol=1e-6, max_evaluations=len(seeds) + 1)
    return calls[len(seeds)]


def _secant_zero(x0, f0, x1, f1):
    return x1 - f1 * (x1 - x0) / (f1 - f0)


@pytest.mark.parametrize("seeds", [(0.5, 1.0, 1.9), (2.1, 2.5, 2.9)])
def test_extrapolation_is_the_secant_through_the_two_values_nearest_zero(seeds):
    """Fig. 10: with no bracket, the next value is the zero of the secant
    through the two evaluated margins nearest to zero (mutants: the two
    most negative instead of the two nearest zero; the spread limit without
    ``abs``, or with min/max swapped)."""
    f = lambda q: q * q - 4.0  # noqa: E731 - no zero bracketed by the seeds; root 2
    near = sorted(seeds, key=lambda q: abs(f(q)))[:2]
    expect = _secant_zero(near[1], f(near[1]), near[0], f(near[0]))
    assert abs(expect - near[0]) < 2 * abs(near[0] - near[1])  # inside the step limit
    assert _first_new_call(f, list(seeds), 0.0, 3.0) == pytest.approx(expect, rel=1e-12)


def test_extrapolation_step_is_limited_to_twice_the_spread():
    """The secant of q - 10 through 1.0 and 1.1 points at 10; the step is
    limited to twice the spread of the two points: 1.1 + 0.2."""
    assert _first_new_call(lambda q: q - 10.0, [1.0, 1.1], 0.0, 20.0) == pytest.approx(1.3, rel=1e-12)


def test_no_sign_change_message_says_the_sign_seen():
    """(mutant: ``"positive" if good[0][1] < 0``)"""
    r = find_zero(lambda q: -1.0 - q, [1.0, 2.0], 0.5, 3.0, log=False)
    assert r.status == "no_sign_change" and "stays negative" in r.message
    r = find_zero(lambda q: 1.0 + q, [1.0, 2.0], 0.5, 3.0, log=False)
    assert r.status == "no_sign_change" and "stays positive" in r.message


def test_edge_reported_is_the_one_the_margin_tends_to_zero_at():
    """Defined on (0.3, 0.7) only, q - 0.2 > 0 there: of the two edges the
    one reported is where the margin is smallest, 0.3, not 0.7 (mutant:
    ``max`` for ``min`` over the edges)."""
    f = lambda q: (q - 0.2) if 0.3 < q < 0.7 else math.nan  # noqa: E731
    r = find_zero(f, [0.4, 0.65], 0.0, 1.0, log=False, xtol=1e-6)
    assert r.status == "edge_of_defined_region" and math.isnan(r.value)
    assert r.bracket[0] <= 0.3 <= r.bracket[1] and r.bracket[1] < 0.7


def test_sign_change_next_to_the_range_end_is_found():
    """The scan of ``critical_values`` holds both range ends; a sign change
    between an end and its neighbour is a bracket (mutant: the history
    filtered with ``lo < q < hi``, dropping the ends)."""
    f = lambda q: math.tanh(20 * (0.1 - q))  # noqa: E731 - root 0.1, between the seeds 0 and 0.5
    r = find_zero(f, [0.0, 0.5, 1.0], 0.0, 1.0, log=False, xtol=1e-10)
    assert r.converged and r.value == pytest.approx(0.1, abs=1e-9)
    scan = [(q, f(q)) for q in (0.0, 0.5, 1.0)]
    r = find_zero(f, [], 0.0, 1.0, log=False, xtol=1e-10, history=scan, max_evaluations=1)
    assert r.status == "budget_exhausted" and r.bracket[0] <= 0.1 <= r.bracket[1] <= 0.5


# ------------------------------------------------------------------ tspdr driver, on analytic margins
#: roots (kg m^2) of the analytic margins of the driver test
ROOTS = {"A": 6e-4, "B": 2e-3, "C": 8e-3, "D": 4e-3}
LO, HI, SCAN = 5e-5, 3e-2, 10


def _analytic_evaluation(q):
    """Margins with known roots: the lead time ``1e-4 ln(r / q)`` s (point
    before its alteration below the root), Eq. (9) from it, Eq. (10) for D
    past its root with ``|v_R| = 0.1 + q`` rad/s; the right-hand count drops
    from 1 to 0 at the root of A and is back at 1 from 1.01 times it."""
    from mgtool.tspdr import Evaluation
    lead = {k: 1e-4 * math.log(r / q) for k, r in ROOTS.items()}
    signed = {k: 1.0 - math.exp(-1e3 * v) for k, v in lead.items()}
    uses_R = {k: k == "D" and lead[k] < 0 for k in ROOTS}
    eta = {k: (0.1 + q if uses_R[k] else signed[k]) for k in ROOTS}
    right = 0 if ROOTS["A"] <= q < 1.01 * ROOTS["A"] else 1
    return Evaluation(q, eta, signed, lead, uses_R, (right, 0), True, "", None)


class _InlineExecutor:
    """ProcessPoolExecutor's face, running the tasks in this process."""
    def __init__(self, *args, **kwargs):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def map(self, fn, items):
        return [fn(a) for a in items]


@pytest.fixture(scope="module")
def analytic_critical():
    from types import SimpleNamespace

    from mgtool import tspdr
    from mgtool.margins import TSPDR
    mp = pytest.MonkeyPatch()
    mp.setattr(tspdr, "ProcessPoolExecutor", _InlineExecutor)
    mp.setattr(tspdr, "_eval_at", lambda base, param, q, start=None: _analytic_evaluation(q))
    mp.setitem(tspdr._W, "an", SimpleNamespace(config=TSPDR()))
    try:
        yield tspdr.critical_values("paper_4dof", param="J_l", lo=LO, hi=HI, scan_points=SCAN, xtol=1e-7)
    finally:
        mp.undo()


def test_critical_driver_scans_geometrically_and_finds_the_roots(analytic_critical):
    """A positive range is scanned on ``geomspace`` (mutant: ``linspace``),
    and each margin's root is found to the tolerance."""
    qs = np.array([e.q for e in analytic_critical.evaluations])
    for g in np.geomspace(LO, HI, SCAN):
        assert np.min(np.abs(qs / g - 1)) < 1e-12, g
    for k, r in ROOTS.items():
        v = analytic_critical.values[k]
        assert v.converged and v.value == pytest.approx(r, rel=1e-6), k


def test_critical_driver_searches_eta_R_on_eta_R(analytic_critical):
    """The Eq. (10) search (``D_R``) follows ``|v_R|`` where Eq. (10)
    applies and is undefined elsewhere (mutant: it followed Eq. 9's value):
    here ``|v_R| > 0``, so no zero, the edge at D's root."""
    dr = analytic_critical.values["D_R"]
    assert dr.status == "edge_of_defined_region" and "stays positive" in dr.message
    assert dr.bracket[0] <= ROOTS["D"] <= dr.bracket[1]
    for q, v in dr.history:
        if q > ROOTS["D"] * (1 + 1e-9):
            assert v == pytest.approx(0.1 + q, rel=1e-12), q
        elif q < ROOTS["D"] * (1 - 1e-9):
            assert math.isnan(v), q


def test_critical_driver_probes_at_two_percent(analytic_critical):
    """The independent check evaluates the counts at 0.98 and 1.02 times
    each critical value (mutant: 1.2), and reports the change of the
    right-hand count at A between its nearest neighbours."""
    qs = np.array([e.q for e in analytic_critical.evaluations])
    for k, v in analytic_critical.values.items():
        if math.isfinite(v.value):
            for f in (0.98, 1.02):
                assert np.min(np.abs(qs / (f * v.value) - 1)) < 1e-12, (k, f)
    c = analytic_critical.consistency["A"]
    assert c["checked"] and c["count_changes"] is True
    assert c["below"] == [1, 0] and c["above"] == [0, 0]
    for k in "BCD":
        assert analytic_critical.consistency[k]["count_changes"] is False, k


def test_consistency_looks_within_two_percent_only():
    """``_regimes``: an evaluation 5 % below a critical value is not "within
    2 %" (mutant: a 10 % window below), and the verdict compares the nearest
    neighbours (mutant: the farthest ones inside the window)."""
    from mgtool.search import CriticalValue
    from mgtool.tspdr import Evaluation, _regimes

    def ev(q, counts):
        return Evaluation(q, {}, {}, {}, {}, counts, True)
    c = 1e-3
    cv = {"A": CriticalValue("eta_A", c, (c, c), (), True, "")}
    far = (ev(0.95 * c, (1, 0)), ev(1.01 * c, (0, 0)))
    assert _regimes(cv, far)[1]["A"] == {"checked": False, "count_changes": None}
    near = (ev(0.981 * c, (0, 0)), ev(0.999 * c, (1, 0)), ev(1.001 * c, (2, 0)), ev(1.019 * c, (0, 0)))
    got = _regimes(cv, near)[1]["A"]
    assert got["checked"] and got["count_changes"] is True and got["below"] == [1, 0] and got["above"] == [2, 0]


def test_motion_mode_counts_over_the_whole_period_of_a_period_two_orbit():
    """A period-2 orbit (two mesh cycles) drawn as the 1:2 Lissajous figure
    eight ``(cos s, sin 2s)``, ``s = 0.4 .. 0.4 + 2 pi``: one crossing, at
    twist 0, left of the split 0.5 (mutant: one mesh cycle of the orbit
    only, whose closure crosses at twist 0.79)."""
    from types import SimpleNamespace

    from mgtool.tspdr import motion_mode

    def orbit(ss, cycles):
        s = 0.4 + np.linspace(0.0, math.pi * cycles, 400 * cycles + 1)
        return s, np.cos(s), np.sin(2 * s)
    an = SimpleNamespace(orbit=orbit, foci=lambda p, w: {"single": 1.5, "double": -0.5})
    ss = SimpleNamespace(k_periodic=2, solution=SimpleNamespace(w_ref=1.0))
    assert motion_mode(an, None, ss) == (0, 1)
