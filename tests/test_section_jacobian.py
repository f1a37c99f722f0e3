"""The Newton matrix of the section map (mgtool.solve.steady.SectionMap.jacobian)
against central differences of the map itself, and its pieces (the batched
matrix exponential, the first-order term of a stiffness ramp) against scipy.

The matrix is built from the linearised flow along the orbit; these tests
pin how close it is to the map it stands for: a coarser rule (the Jacobian
frozen at the middle of a stiffness ramp, or the section reached at a fixed
time instead of a fixed angle) misses by 0.3-9 % on the paper model."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from mgtool.model.loading import load_model
from mgtool.model.motor import operating_speed
from mgtool.solve.options import SolverOptions
from mgtool.solve.expm import _expm_batch, _ramp_terms
from mgtool.solve.section import SectionCoordinates, _section_map
from mgtool.solve.steady import steady_simulator, steady_state


def _relative_error(model, p):
    """Scaled relative error (inf-norm) of the orbit's Newton matrix at the
    fixed point against central differences of the map at rtol 1e-12."""
    opts = SolverOptions()
    sim = steady_simulator(model, opts)
    ss = steady_state(model, p, opts, simulator=sim)
    assert ss.periodic, ss.method_note
    w = operating_speed(model, p)
    coords = SectionCoordinates(model, p)
    smap = _section_map(sim, 1)
    y = coords.to_section(ss.section_state().state(model, coords.ratios, w), w)
    _, _, X = smap(p, w, coords, y, rtol=1e-12)
    scale = np.maximum(np.ptp(X @ coords.R.T, axis=0), coords.floor(opts))
    n = len(y)
    fd = np.zeros((n, n))
    for i in range(n):
        e = np.zeros(n)
        e[i] = 1e-5 * scale[i]
        fd[:, i] = (smap(p, w, coords, y + e, rtol=1e-12)[0] - smap(p, w, coords, y - e, rtol=1e-12)[0]) / (2 * e[i])
    smap(p, w, coords, y)  # the orbit the matrix is built along (options' tolerance)
    J = smap.jacobian(p, w, coords)
    S = np.diag(scale)
    Si = np.diag(1 / scale)
    return np.linalg.norm(Si @ (J - fd) @ S, np.inf) / np.linalg.norm(Si @ fd @ S, np.inf)


@pytest.mark.parametrize("J_l, bound", [(3e-4, 1e-3),    # in contact (measured 1.3e-4; was 2.6e-3)
                                        (7.5e-3, 2e-3),  # tooth separation (5.6e-4; was 8.9e-2)
                                        (2e-2, 1e-3)])   # in contact (1.0e-4; was 4.1e-2)
def test_paper_model_matrix_matches_the_map(J_l, bound):
    m = load_model("paper_4dof")
    assert _relative_error(m, m.default_params().replace(J_l=J_l)) < bound


def test_parametric_duffing_matrix_matches_the_map():
    m = load_model("parametric_duffing")
    assert _relative_error(m, m.default_params()) < 2e-3  # measured 4.2e-4 (was 1.5e-2)


def test_expm_batch_against_scipy():
    """Stiff, badly scaled (rows of angles and of rates), defective and zero
    matrices in one stack, each with its own duration."""
    rng = np.random.default_rng(7)
    n = 6
    stiff = np.zeros((n, n))
    stiff[:3, 3:] = np.eye(3)
    stiff[3:, :3] = -np.diag([1e4, 3e6, 2e9])
    stiff[3:, 3:] = -np.diag([1.0, 2e3, 9e4])
    jordan = np.diag(np.full(n, -3.0)) + np.diag(np.ones(n - 1), 1)
    A = np.stack([stiff, jordan, np.zeros((n, n)), rng.normal(size=(n, n)) * 5])
    t = np.array([2.5e-5, 0.7, 1.0, 0.3])
    E = _expm_batch(A, t)
    for Ei, Ai, ti in zip(E, A, t):
        ref = expm(Ai * ti)
        assert np.max(np.abs(Ei - ref)) <= 1e-9 * max(np.max(np.abs(ref)), 1.0)
    assert _expm_batch(np.zeros((0, n, n))).shape == (0, n, n)


def _exact_transition(P, Q):
    """x' = (P + (u - 1/2) Q) x over u in [0, 1], by scipy (Radau, rtol 1e-12)."""
    n = P.shape[0]

    def rhs(u, z):
        return ((P + (u - 0.5) * Q) @ z.reshape(n, n)).ravel()

    sol = solve_ivp(rhs, (0.0, 1.0), np.eye(n).ravel(), method="Radau", rtol=1e-12, atol=1e-14)
    return sol.y[:, -1].reshape(n, n)


def test_ramp_term_is_first_order_exact():
    """A stiff damped oscillator whose stiffness ramps along the piece: the
    frozen middle misses by O(Q), the first-order term by O(Q^2); both
    against scipy's integration of the time-varying system."""
    P = np.array([[0.0, 1.0], [-40.0, -150.0]])  # |P| ~ 150: a fast damped mode, as in a drive train
    errs = {}
    for eps in (1e-2, 1e-3):
        Q = eps * np.array([[0.0, 0.0], [-40.0, 0.0]])
        ref = _exact_transition(P, Q)
        errs[eps] = (np.max(np.abs(expm(P) - ref)), np.max(np.abs(_ramp_terms(P[None], Q[None])[0] - ref)))
    frozen, ramp = zip(*(errs[e] for e in (1e-2, 1e-3)))
    assert 5 < frozen[0] / frozen[1] < 20      # first order in the change
    assert ramp[0] / ramp[1] > 50              # second order (or at scipy's floor)
    assert ramp[0] < 0.05 * frozen[0]
    # a negligible change is the plain exponential
    np.testing.assert_allclose(_ramp_terms(P[None], 1e-12 * P[None])[0], expm(P), rtol=1e-10, atol=1e-13)


def test_block_structured_van_loan_exponential_against_scipy():
    """The blocks (1, 1), (1, 2), (1, 3) of ``expm([[P, Q, 0], [0, P, I],
    [0, 0, P]])`` computed on the block structure (``_expm_van_loan``, used
    for many ramp pieces at once) against scipy's ``expm`` of the full
    matrix and against the Pade of the full stack (``_expm_batch``), on stiff, decaying, badly scaled stacks (rows of angles 1e-5
    against rates),
    and ``_ramp_terms`` on a stack large enough to take that path against the
    one-piece path, piece by piece."""
    from mgtool.solve.expm import STRUCTURED_FROM, _expm_van_loan
    rng = np.random.default_rng(3)
    for n, size in ((2, 150.0), (8, 200.0)):
        k = 12
        S = np.diag(np.r_[np.full(n // 2, 1e-5), np.ones(n - n // 2)])
        G = rng.normal(size=(k, n, n)) * size / n
        G -= (np.max(np.linalg.eigvals(G).real, axis=1) + 1.0)[:, None, None] * np.eye(n)  # decaying, as a damped train
        P = S @ G @ np.linalg.inv(S)
        Q = S @ (rng.normal(size=(k, n, n)) * 0.01 * size / n) @ np.linalg.inv(S)
        F = _expm_van_loan(P, Q)
        Z = np.zeros((k, 3 * n, 3 * n))
        for j in range(3):
            Z[:, j * n:(j + 1) * n, j * n:(j + 1) * n] = P
        Z[:, :n, n:2 * n], Z[:, n:2 * n, 2 * n:] = Q, np.eye(n)
        full = _expm_batch(Z)
        for i in range(k):
            ref = expm(Z[i])
            for blk, Fb in enumerate(F):
                want = ref[:n, blk * n:(blk + 1) * n]
                # scipy (unbalanced) and the balanced Pade part by up to 2.5e-8 on these; the two
                # balanced paths, on the structure and on the full stack, agree to round-off
                assert np.max(np.abs(Fb[i] - want)) <= 1e-7 * np.max(np.abs(want))
                same = full[i, :n, blk * n:(blk + 1) * n]
                assert np.max(np.abs(Fb[i] - same)) <= 1e-11 * np.max(np.abs(same))
        P2 = np.concatenate([P] * (STRUCTURED_FROM // k + 1))
        Q2 = np.concatenate([Q] * (STRUCTURED_FROM // k + 1))
        E = _ramp_terms(P2, Q2)
        for i in range(k):
            np.testing.assert_allclose(E[i], _ramp_terms(P[i:i + 1], Q[i:i + 1])[0], rtol=1e-9,
                                       atol=1e-9 * np.max(np.abs(E[i])))
