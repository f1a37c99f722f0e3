"""Batched matrix exponentials of the linearised flow's pieces.

:func:`_expm_batch`: ``expm`` of a stack of matrices (Pade 13 with scaling
and squaring, Higham 2005); :func:`_ramp_terms`: the transition matrix of a
piece whose Jacobian changes linearly along it, with the first-order term
from Van Loan's block exponential (Van Loan 1978), taken on the block
triangular structure (:func:`_expm_van_loan`) where there are many.  Used by
:mod:`mgtool.solve.section` for the section map's Jacobian.
"""
from __future__ import annotations

import math

import numpy as np


#: Pade 13 coefficients and the norm it is accurate to (Higham 2005)
_PADE13 = (64764752532480000., 32382376266240000., 7771770303897600., 1187353796428800.,
           129060195264000., 10559470521600., 670442572800., 33522128640., 1323241920.,
           40840800., 960960., 16380., 182., 1.)


_THETA13 = 5.371920351148152


def _balance(c):
    """The diagonal ``d`` of the similarity ``D^-1 A D`` that evens the row
    and column sums of ``c`` (the largest magnitudes over a stack), 1 where
    a row or column is zero."""
    rows, cols = c.sum(axis=1), c.sum(axis=0)
    d = np.ones(c.shape[-1])
    ok = (rows > 0) & (cols > 0)
    d[ok] = np.sqrt(rows[ok] / cols[ok])
    return d


def _expm_batch(A, t=None):
    """``expm(A_i t_i)`` of a stack ``A`` ``(k, n, n)`` (``t`` default 1).

    Pade 13 with scaling and squaring (Higham 2005), one scaling for the
    whole stack, on the stack balanced by one diagonal similarity (the rows
    of angles and rates of a drive train differ by 1e5 and more: unbalanced,
    the result is off by 5e-6; balanced, 1e-11 of scipy's ``expm`` on the
    paper model's stiff pieces).  Batched numpy throughout: ~10 us a matrix
    for 8 x 8 (scipy's ``expm`` on a stiff one takes milliseconds);
    defective matrices are no special case."""
    A = np.asarray(A, float) if t is None else np.asarray(A, float) * np.asarray(t, float)[:, None, None]
    if A.shape[0] == 0:
        return A.copy()
    if not np.all(np.isfinite(A)):
        raise FloatingPointError("a linearised stiffness phase is not finite")
    n = A.shape[-1]
    d = _balance(np.max(np.abs(A), axis=0))
    B = A * d / d[:, None]  # D^-1 A D
    s = max(0, math.ceil(math.log2(max(float(np.max(np.abs(B).sum(axis=-2))), 1e-300) / _THETA13)))
    B = B / 2.0 ** s
    b = _PADE13
    eye = np.eye(n)
    B2 = B @ B
    B4 = B2 @ B2
    B6 = B4 @ B2
    U = B @ (B6 @ (b[13] * B6 + b[11] * B4 + b[9] * B2) + b[7] * B6 + b[5] * B4 + b[3] * B2 + b[1] * eye)
    V = B6 @ (b[12] * B6 + b[10] * B4 + b[8] * B2) + b[6] * B6 + b[4] * B4 + b[2] * B2 + b[0] * eye
    E = np.linalg.solve(V - U, V + U)
    for _ in range(s):
        E = E @ E
    return E / d * d[:, None]


#: a piece whose flow Jacobian changes along it by more than this (relative,
#: largest entry) gets the first-order term of the change
RAMP_CHANGE = 1e-6


def _ramp_terms(P, Q):
    """Transition matrices of pieces of ``x' = A(t) x`` with ``A`` linear
    along each: ``P = A_m h`` (the middle), ``Q = (A_b - A_a) h`` (the
    change between the ends), stacks ``(k, n, n)``.

    ``expm(P)`` plus, where ``Q`` is not negligible, the first-order
    (Dyson) term ``int_0^1 expm(P (1 - u)) (u - 1/2) Q expm(P u) du``,
    exact for the stiff modes too: the blocks (1, 3) and (1, 2) of
    ``expm([[P, Q, 0], [0, P, I], [0, 0, P]])`` (Van Loan 1978) give the
    integrals with weights ``u`` and 1.  (A Magnus series instead needs
    ``|A h| < pi``: the paper model's fast damped modes have ~200.)"""
    n = P.shape[-1]
    big = np.max(np.abs(Q), axis=(1, 2)) > RAMP_CHANGE * np.max(np.abs(P), axis=(1, 2))
    E = np.empty_like(P)
    E[~big] = _expm_batch(P[~big])  # the ramps' expm(P) is the block exponential's (1, 1) block
    r = np.flatnonzero(big)
    if r.size >= STRUCTURED_FROM:
        F11, F12, F13 = _expm_van_loan(P[r], Q[r])
        E[r] = F11 + F13 - 0.5 * F12
    elif r.size:
        Z = np.zeros((r.size, 3 * n, 3 * n))
        for j in range(3):
            Z[:, j * n:(j + 1) * n, j * n:(j + 1) * n] = P[r]
        Z[:, :n, n:2 * n] = Q[r]
        Z[:, n:2 * n, 2 * n:] = np.eye(n)
        F = _expm_batch(Z)
        E[r] = F[:, :n, :n] + F[:, :n, 2 * n:] - 0.5 * F[:, :n, n:2 * n]
    return E


#: ramp pieces from which their block exponentials are taken on the block
#: structure (:func:`_expm_van_loan`); fewer are cheaper as one 3n x 3n stack
#: (numpy's per-call overhead; a Jacobian measured: paper_4dof, 9 ramp
#: pieces a cycle, 2.3 ms on the stack, 2.7 on the structure;
#: planetary_stage, 47: 11.6 -> 9.0 ms; two_stage_reducer's train period,
#: 524: 125 -> 80 ms; a 41-cycle three-stage period, 976: 293 -> 220 ms)
STRUCTURED_FROM = 16


def _bt_mul(X, Y):
    """Product of two block upper-triangular matrices ``[[D, X12, X13], [0,
    D, X23], [0, 0, D]]`` (equal diagonal blocks), stored as ``(D, X12,
    X13, X23)``: 7 block products in place of the 27 of the full matrix."""
    D, X12, X13, X23 = X
    E, Y12, Y13, Y23 = Y
    return (D @ E, D @ Y12 + X12 @ E, D @ Y13 + X12 @ Y23 + X13 @ E, D @ Y23 + X23 @ E)


def _bt_comb(*terms):
    """``sum c_i X_i`` of block triangular matrices (``(c, X)`` pairs, the
    first ``X`` a matrix; ``X`` None: the identity)."""
    out = None
    for c, X in terms:
        if X is None:  # c I: on the diagonal block only
            out = (out[0] + c * np.eye(out[0].shape[-1]),) + out[1:]
        else:
            out = tuple(c * x for x in X) if out is None else tuple(o + c * x for o, x in zip(out, X))
    return out


def _expm_van_loan(P, Q):
    """The blocks (1, 1), (1, 2), (1, 3) of ``expm(Z)``, ``Z = [[P, Q, 0],
    [0, P, I], [0, 0, P]]`` (Van Loan 1978), for stacks ``P``, ``Q``: the
    Pade 13 with scaling and squaring of :func:`_expm_batch` (Higham 2005)
    carried out on the block triangular structure, which every power,
    product and the final solve keep (the diagonal blocks stay equal): ~4x
    fewer operations than on the 3n x 3n matrix.  Balanced by one diagonal
    similarity of ``P`` (as :func:`_expm_batch`), the same in each block."""
    P, Q = np.asarray(P, float), np.asarray(Q, float)
    if not (np.all(np.isfinite(P)) and np.all(np.isfinite(Q))):
        raise FloatingPointError("a linearised stiffness phase is not finite")
    n = P.shape[-1]
    d = _balance(np.max(np.abs(P), axis=0) + np.max(np.abs(Q), axis=0))
    Pb, Qb = P * d / d[:, None], Q * d / d[:, None]  # D^-1 (.) D; the identity block stays I
    eye = np.broadcast_to(np.eye(n), P.shape)
    # the 1-norm of the 3n x 3n matrix: its column sums, block column by block column
    aP = np.abs(Pb).sum(axis=-2)
    norm = max(float(np.max(aP)), float(np.max(np.abs(Qb).sum(axis=-2) + aP)), float(np.max(1.0 + aP)))
    s = max(0, math.ceil(math.log2(max(norm, 1e-300) / _THETA13)))
    f = 2.0 ** -s
    zero = np.zeros_like(Pb)
    B = (Pb * f, Qb * f, zero, eye * f)
    b = _PADE13
    B2 = _bt_mul(B, B)
    B4 = _bt_mul(B2, B2)
    B6 = _bt_mul(B4, B2)
    U = _bt_mul(B, _bt_comb((1.0, _bt_mul(B6, _bt_comb((b[13], B6), (b[11], B4), (b[9], B2)))),
                            (b[7], B6), (b[5], B4), (b[3], B2), (b[1], None)))
    V = _bt_comb((1.0, _bt_mul(B6, _bt_comb((b[12], B6), (b[10], B4), (b[8], B2)))),
                 (b[6], B6), (b[4], B4), (b[2], B2), (b[0], None))
    W, R = _bt_comb((1.0, V), (-1.0, U)), _bt_comb((1.0, V), (1.0, U))
    # W E = R, block by block from the bottom right (one matrix W's diagonal block)
    Dw, W12, W13, W23 = W
    De = np.linalg.solve(Dw, R[0])
    E23 = np.linalg.solve(Dw, R[3] - W23 @ De)
    E12 = np.linalg.solve(Dw, R[1] - W12 @ De)
    E13 = np.linalg.solve(Dw, R[2] - W12 @ E23 - W13 @ De)
    E = (De, E12, E13, E23)
    for _ in range(s):
        E = _bt_mul(E, E)
    undo = lambda X: X / d * d[:, None]  # noqa: E731 - D (.) D^-1
    return undo(E[0]), undo(E[1]), undo(E[2])
