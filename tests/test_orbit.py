"""Self-intersections of closed curves with known counts."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from mgtool.orbit import count_by_part, self_intersections

s = np.linspace(0, 2 * np.pi, 2001)[:-1] + 1e-3 * np.sqrt(2)  # no vertex on a crossing


@pytest.mark.parametrize("x, y, n", [
    (np.cos(s), np.sin(s), 0),                       # circle
    (np.sin(s), np.sin(2 * s), 1),                   # figure eight (lemniscate of Gerono)
    ((1 + 2 * np.cos(s)) * np.cos(s), (1 + 2 * np.cos(s)) * np.sin(s), 1),  # limacon with inner loop
    (np.cos(s) + 0.8 * np.cos(2 * s), np.sin(s) - 0.8 * np.sin(2 * s), 3),  # trefoil (epitrochoid)
])
def test_known_counts(x, y, n):
    pts = self_intersections(x, y)
    assert len(pts) == n


def test_figure_eight_crossing_point_and_parts():
    pts = self_intersections(np.sin(s) + 2.0, np.sin(2 * s))
    assert_allclose(pts, [[2.0, 0.0]], atol=1e-6)
    assert count_by_part(pts, 1.5) == (1, 0)
    assert count_by_part(pts, 2.5) == (0, 1)
