"""The operating point: the torque balance solved in its stable bracket by
mgtool.model.motor.bracketed_root, against scipy's brentq and analytic roots."""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from mgtool.model.loading import load_model
from mgtool.model.motor import bracketed_root, operating_speed


@pytest.mark.parametrize("name", ["paper_4dof", "two_stage_reducer"])
@pytest.mark.parametrize("T_l", [2.0, 20.0, 35.0])
def test_operating_speed_equals_brentq(name, T_l):
    from mgtool.model.motor import _torque_balance
    m = load_model(name)
    p = m.default_params().replace(T_l=T_l)
    w = operating_speed(m, p)
    _, _, Rf, ranges = _torque_balance(m)
    pv = p.vector()
    v = np.array(ranges(pv)).ravel()
    lo = max(min(a, c) for a, c in zip(v[0::2], v[1::2]))
    hi = min(max(a, c) for a, c in zip(v[0::2], v[1::2]))
    ref = brentq(lambda x: float(Rf(x, pv)[0]), lo, hi, xtol=1e-14, rtol=1e-15, maxiter=200)
    assert w == pytest.approx(ref, rel=4e-15)
    assert abs(float(Rf(w, pv)[0])) <= 1e-9 * T_l


@pytest.mark.parametrize("f, df, lo, hi, root", [
    (lambda x: x ** 3 - 2, lambda x: 3 * x ** 2, 0.0, 5.0, 2 ** (1 / 3)),
    # Newton from most points of the bracket overshoots it: bisection keeps it in
    (lambda x: math.atan(x - 1.0), lambda x: 1 / (1 + (x - 1.0) ** 2), -30.0, 50.0, 1.0),
    # a flat stretch (zero derivative) next to the root
    (lambda x: max(x - 0.3, 0.0) ** 3 - 1e-3, lambda x: 3 * max(x - 0.3, 0.0) ** 2, 0.0, 1.0, 0.4),
    (lambda x: -math.tanh(50 * (x - 0.7)), lambda x: -50 / math.cosh(50 * (x - 0.7)) ** 2, 0.0, 1.0, 0.7),
])
def test_bracketed_root_analytic(f, df, lo, hi, root):
    r = bracketed_root(lambda x: (f(x), df(x)), lo, hi, f(lo), f(hi))
    assert r == pytest.approx(root, abs=1e-13)


def test_bracketed_root_ends_and_bad_bracket():
    g = lambda x: (x - 2.0, 1.0)
    assert bracketed_root(g, 2.0, 3.0, 0.0, 1.0) == 2.0
    assert bracketed_root(g, 1.0, 2.0, -1.0, 0.0) == 2.0
    with pytest.raises(ValueError):
        bracketed_root(g, 3.0, 4.0, 1.0, 2.0)


@pytest.mark.parametrize("f, df, lo, hi, root, most", [
    (lambda x: x ** 3 - 2, lambda x: 3 * x ** 2, 0.0, 5.0, 2 ** (1 / 3), 12),
    (lambda x: math.atan(x - 1.0), lambda x: 1 / (1 + (x - 1.0) ** 2), -30.0, 50.0, 1.0, 20),
])
def test_bracketed_root_stops_once_newton_has_converged(f, df, lo, hi, root, most):
    """Once Newton's step is below the tolerance the root is returned: the
    rounding noise of f at the root (|f| no longer halving) does not send it
    into bisections from the far end of the bracket (it took ~40 more)."""
    calls = []

    def g(x):
        calls.append(x)
        return f(x), df(x)

    r = bracketed_root(g, lo, hi, f(lo), f(hi))
    assert r == pytest.approx(root, abs=1e-13)
    assert len(calls) <= most


def test_operating_speed_of_the_paper_motor_in_few_evaluations(monkeypatch):
    """The paper motor's torque balance: the root in under 12 evaluations
    (47-49 before the converged Newton step ended the search), the same
    root as brentq's (test_operating_speed_equals_brentq)."""
    import mgtool.model.motor as mo
    m = load_model("paper_4dof")
    counts = []
    orig = mo.bracketed_root

    def counting(f, *a, **k):
        n = [0]

        def g(v):
            n[0] += 1
            return f(v)
        out = orig(g, *a, **k)
        counts.append(n[0])
        return out
    monkeypatch.setattr(mo, "bracketed_root", counting)
    for om in (100.0, 400.0, 700.0):
        operating_speed(m, m.params(J_l=7.5e-3, omega_s=om))
    assert counts and max(counts) < 12, counts
