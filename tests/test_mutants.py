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
