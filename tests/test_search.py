"""The critical-value search (Figs. 9-10) on functions with known roots."""
import math

import pytest
from numpy.testing import assert_allclose

from mgtool.errors import SearchError
from mgtool.search import find_zero


def test_smooth_margin_root_by_interpolation():
    root = 6.605e-4
    calls = []

    def f(q):
        calls.append(q)
        return 1 - (q / root) ** 1.7  # a margin decreasing through zero

    r = find_zero(f, [5e-5, 3e-4, 5e-4], 5e-5, 3e-2, xtol=1e-8)
    assert r.converged
    assert_allclose(r.value, root, rtol=1e-7)
    assert len(calls) < 15  # interpolation, not bisection
    assert [h[0] for h in r.history[:3]] == [5e-5, 3e-4, 5e-4]


def test_margin_undefined_past_the_critical_value():
    # value -> nan is the edge of the defined region, never a root (issue 11):
    # the edge is located and reported with its bracket and no value
    root = 2.653e-3
    f = lambda q: (math.log(root / q)) if q < root else math.nan  # "-" in Table 2
    r = find_zero(f, [1e-4, 1e-3], 5e-5, 1e-2, xtol=1e-6)
    assert not r.converged and r.status == "edge_of_defined_region" and math.isnan(r.value)
    assert r.bracket[0] <= root <= r.bracket[1]
    assert_allclose(r.bracket, root, rtol=2e-6)


def test_jump_in_the_margin_is_bracketed():
    root = 1.52e-2
    f = lambda q: 0.5 if q < root else -0.3
    r = find_zero(f, [1e-3, 3e-2], 1e-3, 3e-2, xtol=1e-6)
    assert r.converged
    assert r.bracket[0] <= root <= r.bracket[1]
    assert_allclose(r.value, root, rtol=1e-5)


def test_no_zero_in_range_says_so_with_the_margins_seen():
    r = find_zero(lambda q: 1 + q, [1.0, 2.0], 0.5, 3.0)
    assert not r.converged and math.isnan(r.value)
    assert "no zero" in r.message and "1: 2" in r.message


def test_bad_range_and_seed():
    with pytest.raises(SearchError, match="empty"):
        find_zero(lambda q: q, [], 2.0, 1.0)
    with pytest.raises(SearchError, match="outside"):
        find_zero(lambda q: q, [5.0], 1.0, 2.0)
