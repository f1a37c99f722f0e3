"""Linearisation and modal analysis of a drive-train model.

The state matrix is the exact Jacobian ``A = d f / d x`` of the model's
CasADi right-hand side (``model.f_jac``, automatic differentiation) at the
operating point: the reference speed of the torque balance, the static
equilibrium, drive-side (or back-side) contact, and every mesh stiffness
frozen at a constant value through the ``k_fix`` entry of the discrete
state.  With ``x = [phi, phidot]`` and the accelerations ``torque / J``,

    A = [[0, I], [-M^-1 K, -M^-1 C]],   M = diag(J_k of the free bodies),

so ``K = -M A_21`` and ``C = -M A_22`` follow from the Jacobian without any
hand-written matrix; the same code serves every model in ``models/``.

Stiffness levels of a mesh (all in N/m, from the mesh's phase law):

``single``
    the minimum of the law (the paper's single-pair stiffness ``k_min``);
``double``
    the maximum (the paper's double-pair ``k_max``);
``mean``
    the exact time average of the piecewise-linear law over one mesh cycle,
    ``sum (end - start) (k_start + k_end) / 2`` (for Eq. 3:
    ``k_min (1.94 - eps) + k_max (eps - 0.94)``);
``paper_mean``
    the contact-ratio average ``k_min + (k_max - k_min) * (fraction of the
    cycle on the k_max plateau)``, which ignores the ramps' share of the
    double-pair stiffness (for Eq. 3: ``k_min (2 - eps) + k_max (eps - 1)``);
    the seed paper's Tables 3 and 4 are reproduced by this one (docs/modal.md).

A train with several meshes takes one level (or value) for every mesh, or
one per mesh, named as a combination: ``"mesh1=single,mesh2=double"``
(:func:`per_mesh_stiffness`, :func:`stiffness_combinations`).

Modes are numbered from 1 in ascending undamped frequency, rigid-body modes
(0 Hz) included, as in the paper's tables (its 1st mode is the rigid-body
rotation of the train).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import scipy.linalg as sla
from scipy.optimize import linear_sum_assignment

from ..errors import ArgumentTypeError, ModelError, ParameterError
from ..util.atomic import save_figure
from ..util import checks
from ..util.fastcall import fast
from ..model.elements import ND
from ..model.statics import implied_contact, static_contact_search
from ..model.params import ParameterSet
from .stiffness_levels import mesh_stiffness, stiffness_levels


#: relative size of a stiffness eigenvalue below which a mode is rigid-body
RIGID_TOL = 1e-10


# ------------------------------------------------------------------ linearisation
@dataclass(frozen=True)
class Linearisation:
    """Linear model about the operating point.

    Attributes
    ----------
    A : ndarray, shape (2n, 2n)
        State matrix ``d f / d x`` (exact, CasADi), 1/s and 1/s^2 blocks.
    M, C, K : ndarray, shape (n, n)
        Inertia (kg m^2), damping (N m s/rad) and stiffness (N m/rad) matrices
        in the co-rotating angles of the free bodies.
    bodies : tuple of str
        Free bodies, the order of the coordinates.
    stiffness : tuple of float
        Constant mesh stiffness used, per mesh (N/m).
    x0, d0 : ndarray
        Operating state (co-rotating angles in rad, rates in rad/s) and
        discrete state (with ``k_fix`` set).
    w_ref : float
        Reference speed (rad/s).
    asymmetry : float
        ``max|K - K^T| / max|K|`` (0 for the built-in elements).
    """
    A: np.ndarray
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    bodies: tuple
    stiffness: tuple
    x0: np.ndarray
    d0: np.ndarray
    w_ref: float
    asymmetry: float
    model: str = ""  # the model's name


def _free_inertias(model, p):
    J = model.inertias(p)
    return np.array([J[b] for b in model.free_bodies])


def _equilibrium(model, p, w, t, ks):
    """Static equilibrium with every mesh stiffness frozen at ``ks`` (N/m).

    Gauss-Newton on the accelerations with minimum-norm steps (a rigid-body
    rotation stays undetermined and is left at its minimum-norm value),
    with each mesh on a flank (:func:`mgtool.model.static_contact_search`);
    the contact state found must be the one assumed.  Converged when the residual is
    below ``1e-9`` of the largest single acceleration term scale (relative,
    so tiny inertias do not defeat it)."""
    n = model.nx // 2
    pv = p.vector()
    x0 = np.zeros(model.nx)
    d = np.array(model.initial_mode(x0, p, t, w), float)
    for j, k in enumerate(ks):
        d[ND * j + 3] = k
    last = [None]

    f_ode, f_jac = fast(model.f_ode, model), fast(model.f_jac, model)  # (buffered: ~1 us a call, not ~50)

    def attempt(contact):
        dc = d.copy()
        dc[2::ND] = contact
        x = x0.copy()
        for _ in range(30):
            acc = f_ode(t, x, pv, dc, w).ravel()[n:]
            Aqq = f_jac(t, x, pv, dc, w)[n:, :n]
            dq = np.linalg.lstsq(Aqq, -acc, rcond=None)[0]
            x[:n] += dq
            if np.max(np.abs(dq)) <= 1e-13 * max(1.0, float(np.max(np.abs(x[:n])))):
                break
        acc = f_ode(t, x, pv, dc, w).ravel()[n:]
        Aqq = f_jac(t, x, pv, dc, w)[n:, :n]
        ref = float(np.max(np.abs(Aqq))) * max(float(np.max(np.abs(x[:n]))), 1e-12) + 1e-300
        last[0] = float(np.max(np.abs(acc))) / ref
        if last[0] > 1e-9:
            return None, None
        dd = model.initial_mode(x, p, t, w)
        if model.meshes:
            dd[2::ND] = implied_contact(dd[2::ND], contact, model.eval_guards(t, x, p, dc, w)[0])
        dc[0::ND], dc[1::ND] = dd[0::ND], dd[1::ND]
        return (x, dc), dd[2::ND]

    found = static_contact_search(len(model.meshes), attempt) if model.meshes else attempt(())[0]
    if found is not None:
        x, dc = found
        x.setflags(write=False), dc.setflags(write=False)
        return x, dc
    last = last[0]
    raise ModelError(f"model {model.name!r}: no static equilibrium with the mesh stiffness frozen at "
                     f"{ks} N/m with each mesh on its drive or back flank (last relative residual {last:.3g}); "
                     f"is the load zero or the operating point unstable?")


def static_mesh_forces(model, p: ParameterSet, w_ref: float | None = None) -> dict[str, float]:
    """Static force (N) of every mesh: the torques carried through the train
    divided by the base radii (e.g. ``T_l / r_b`` at the last mesh).

    Computed at the equilibrium with every mesh stiffness frozen at its mean
    (:func:`_equilibrium`): the static forces follow from the torque balance
    alone, so they do not depend on the stiffness, and with frozen
    stiffness the equilibrium does not depend on the mesh phase."""
    from ..model.motor import operating_speed
    w = operating_speed(model, p) if w_ref is None else float(w_ref)
    ks = mesh_stiffness(model, p, "mean")
    x, d = _equilibrium(model, p, w, 0.0, ks)
    y = model.eval_outputs(0.0, x, p, d, w)
    return {m.name: float(y[f"{m.name}_force"]) for m in model.meshes}


#: the stiffest mesh level accepted, relative to the mesh's exact mean
#: stiffness: the static deflection load / k and the eigenvalues of the other
#: bodies are lost in 16-digit rounding well before 1e16 times (1e30 N/m
#: found no static equilibrium, 1e308 no SVD)
MAX_STIFFNESS_RATIO = 1e10


def _stiffness_item(where: str, name: str, v) -> None:
    if isinstance(v, str):
        return
    if isinstance(v, bool) or not checks._is_real(v):
        raise ArgumentTypeError(f"{where}: {name} = {checks.shown(v)} must be a stiffness level (single, mean, "
                                f"paper_mean, double) or a value in N/m")


def check_stiffness_argument(where: str, spec) -> None:
    """The type of a ``stiffness`` argument (:func:`linearise`): a level
    name, a combination ``"mesh1=single,..."``, a number (N/m, not a bool),
    a dict ``{mesh: level or value}`` or a list or tuple of one per mesh;
    the values themselves are checked where they are resolved."""
    if isinstance(spec, dict):
        checks.mapping(where, "stiffness", spec, what="a dict of mesh name -> level")
        for k, v in spec.items():
            _stiffness_item(where, f"stiffness[{k!r}]", v)
    elif isinstance(spec, (list, tuple)):
        checks.sequence(where, "stiffness", spec, item=_stiffness_item)
    else:
        _stiffness_item(where, "stiffness", spec)


def linearise(model, p: ParameterSet, stiffness: str | float = "mean", t: float = 0.0) -> Linearisation:
    """Exact linearisation about the operating point with frozen mesh stiffness.

    Parameters
    ----------
    model : HybridModel
        Any model with at least one free body.
    p : ParameterSet
        Parameter values.
    stiffness : str, float, mapping or sequence
        ``single``, ``mean``, ``paper_mean``, ``double`` or a value in N/m,
        applied to every mesh, or one per mesh, e.g.
        ``"mesh1=single,mesh2=double"`` (see :func:`per_mesh_stiffness`).
    t : float
        Time (s) of the linearisation; with frozen stiffness the Jacobian
        does not depend on it.

    Returns
    -------
    Linearisation

    Notes
    -----
    The equilibrium is solved for the frozen stiffness (``_equilibrium``:
    minimum-norm Gauss-Newton steps on the accelerations, so a rigid-body
    rotation is left alone).  Within one contact state the equations are
    linear in the angles, so ``A`` depends on the equilibrium only through
    the contact state and the speeds (the motor slope).
    """
    from ..model.hybrid import check_call
    from ..model.motor import operating_speed

    check_call(model, p, "linearise")
    check_stiffness_argument("linearise", stiffness)
    checks.number("linearise", "t", t, unit="s")
    n = model.nx // 2
    if n == 0:
        raise ModelError(f"model {model.name!r} has no free bodies: nothing to linearise")
    model.check_params(p)
    ks = mesh_stiffness(model, p, stiffness)
    for j, (m, k) in enumerate(zip(model.meshes, ks)):
        top = MAX_STIFFNESS_RATIO * stiffness_levels(model, p, j)["mean"]
        if not (math.isfinite(k) and 0 <= k <= top):
            raise ParameterError(f"mesh stiffness {k:g} N/m of mesh {m.name!r} is outside the allowed range "
                                 f"[0, {top:.4g}] N/m ({MAX_STIFFNESS_RATIO:g} times its mean stiffness): "
                                 f"beyond it the static deflection and the other modes are lost in rounding")
    w = operating_speed(model, p)
    x, d = _equilibrium(model, p, w, t, ks)
    pv = p.vector()
    A = np.array(model.f_jac(t, x, pv, d, w), float)
    if not (np.allclose(A[:n, :n], 0.0) and np.allclose(A[:n, n:], np.eye(n))):
        raise ModelError(f"model {model.name!r}: the state is not [angles, rates] "
                         "(d phi/dt = phidot fails); cannot form M, C, K")
    J = _free_inertias(model, p)
    M = np.diag(J)
    K = -M @ A[n:, :n]
    C = -M @ A[n:, n:]
    kmax = float(np.max(np.abs(K))) or 1.0
    asym = float(np.max(np.abs(K - K.T))) / kmax
    return Linearisation(A, M, C, K, tuple(model.free_bodies), tuple(ks), x, d, w, asym, model.name)


# ------------------------------------------------------------------ modes
@dataclass(frozen=True)
class Mode:
    """One mode.

    Attributes
    ----------
    number : int
        1-based, ascending undamped frequency, rigid-body modes included.
    frequency : float
        Undamped natural frequency (Hz); exactly 0 for a rigid-body mode.
    damped_frequency : float
        Imaginary part of the state-matrix eigenvalue over 2 pi (Hz); 0 for
        an overdamped or rigid-body mode.
    damping_ratio : float
        ``-Re(lambda)/|lambda|`` of the complex pair; for a pair of real
        eigenvalues ``-(l1 + l2) / (2 sqrt(l1 l2))``; NaN for a rigid-body
        mode (one eigenvalue is 0).
    shape : ndarray
        Mass-normalised undamped shape (``v^T M v = 1``, rad/sqrt(kg m^2)),
        largest entry positive.
    rigid : bool
        True for a rigid-body (zero-stiffness) mode.
    eigenvalues : tuple of complex
        State-matrix eigenvalues assigned to this mode (1/s).
    """
    number: int
    frequency: float
    damped_frequency: float
    damping_ratio: float
    shape: np.ndarray
    rigid: bool
    eigenvalues: tuple

    def as_dict(self, bodies: Sequence[str]) -> dict:
        overdamped = self.damped_frequency == 0 and not self.rigid and self.damping_ratio >= 1
        d = {"number": self.number, "frequency": self.frequency,
             "damped_frequency": None if overdamped else self.damped_frequency,
             "damping_ratio": None if math.isnan(self.damping_ratio) else self.damping_ratio,
             "rigid_body": self.rigid,
             "shape": dict(zip(bodies, (float(v) for v in self.shape))),
             "eigenvalues": [[float(np.real(e)), float(np.imag(e))] for e in self.eigenvalues]}
        if overdamped:
            d["undefined"] = {"damped_frequency": f"overdamped (zeta = {self.damping_ratio:.4g} >= 1): real "
                                                  f"eigenvalues, no damped oscillation"}
        return d


@dataclass(frozen=True)
class ModalResult:
    """Modes of a :class:`Linearisation`."""
    linearisation: Linearisation
    modes: tuple = field(default=())

    @property
    def frequencies(self) -> np.ndarray:
        """Undamped natural frequencies (Hz), mode order."""
        return np.array([m.frequency for m in self.modes])

    def mode(self, number: int) -> Mode:
        """Mode ``number`` (1-based); :class:`ParameterError` if out of range."""
        check_mode_number(number, len(self.modes))
        return self.modes[number - 1]


def check_mode_number(number: int, n_modes: int) -> int:
    """``number`` as int if ``1 <= number <= n_modes``, else ParameterError."""
    checks.whole("", "mode", number)
    if int(number) != number or not 1 <= number <= n_modes:
        raise ParameterError(f"mode number {number} is out of range: the model has {n_modes} "
                             f"mode(s), numbered 1..{n_modes} with rigid-body modes included")
    return int(number)


def _mac(a, b):
    a = np.asarray(a, complex); b = np.asarray(b, complex)
    den = np.real(np.vdot(a, a) * np.vdot(b, b))
    return float(abs(np.vdot(a, b)) ** 2 / den) if den > 0 else 0.0


def undamped_modes(M: np.ndarray, K: np.ndarray, rigid_tol: float = RIGID_TOL):
    """Generalised eigenproblem ``K v = w^2 M v``.

    Returns
    -------
    lam : ndarray
        Eigenvalues ``w^2`` (rad^2/s^2), ascending; rigid-body ones set to 0.
    V : ndarray
        Mass-normalised shapes as columns, largest entry of each positive.
    rigid : ndarray of bool
        ``|lam| <= rigid_tol * max|lam|``.
    """
    Ks = 0.5 * (K + K.T)
    lam, V = sla.eigh(Ks, M)
    order = np.argsort(lam)
    lam, V = lam[order], V[:, order]
    top = float(np.max(np.abs(lam))) if lam.size else 0.0
    rigid = np.abs(lam) <= rigid_tol * max(top, 1e-300)
    lam = np.where(rigid, 0.0, lam)
    for i in range(V.shape[1]):
        V[:, i] /= math.sqrt(float(V[:, i] @ M @ V[:, i]))
        j = int(np.argmax(np.abs(V[:, i])))
        if V[j, i] < 0:
            V[:, i] = -V[:, i]
    return lam, V, rigid


def modal_analysis(model_or_lin, p: ParameterSet | None = None, stiffness: str | float = "mean") -> ModalResult:
    """Undamped and damped modes about the operating point.

    Parameters
    ----------
    model_or_lin : HybridModel or Linearisation
        A model (then ``p`` is required) or a ready linearisation.
    p : ParameterSet, optional
        Parameter values.
    stiffness : str or float
        Mesh stiffness keyword or value (N/m), see :func:`linearise`.

    Returns
    -------
    ModalResult
        Modes in ascending undamped frequency.  Each damped eigenvalue of the
        state matrix is assigned to an undamped mode by the modal assurance
        criterion on the angle part of its eigenvector (a complex pair to
        one mode, real eigenvalues two to a mode).
    """
    if not isinstance(model_or_lin, Linearisation):
        from ..model.hybrid import check_call
        try:
            check_call(model_or_lin, p, "modal_analysis")
        except ParameterError as e:
            if "model must be" not in str(e):
                raise
            raise ArgumentTypeError(f"modal_analysis: model_or_lin = {checks.shown(model_or_lin)} must be a built "
                                    f"model (mgtool.load_model(NAME)) or a Linearisation (mgtool.analysis.modal."
                                    f"linearise)") from None
        check_stiffness_argument("modal_analysis", stiffness)
    lin = model_or_lin if isinstance(model_or_lin, Linearisation) else linearise(model_or_lin, p, stiffness)
    n = lin.M.shape[0]
    lam, V, rigid = undamped_modes(lin.M, lin.K)
    ev, EV = np.linalg.eig(lin.A)
    top = max(float(np.max(np.abs(ev))), 1e-300)
    cplx = [i for i in range(2 * n) if ev[i].imag > 1e-12 * top]
    real = [i for i in range(2 * n) if abs(ev[i].imag) <= 1e-12 * top]
    groups = {i: [] for i in range(n)}
    # complex pairs first, one undamped mode each; then the real roots, two
    # per remaining mode; both by maximum total MAC (Hungarian assignment)
    taken = set()
    if cplx:
        cost = np.array([[-_mac(EV[:n, i], V[:, c]) for c in range(n)] for i in cplx])
        for r, c in zip(*linear_sum_assignment(cost)):
            groups[int(c)].append(ev[cplx[r]])
            taken.add(int(c))
    free = [c for c in range(n) if c not in taken]
    if real and free:
        cols = free + free
        cost = np.array([[-_mac(EV[:n, i], V[:, c]) for c in cols] for i in real])
        for r, c in zip(*linear_sum_assignment(cost)):
            groups[cols[c]].append(ev[real[r]])
    modes = []
    for i in range(n):
        g = groups[i]
        cp = [e for e in g if e.imag > 0]
        if cp:
            e = cp[0]
            fd, zeta = e.imag / (2 * math.pi), -e.real / abs(e)
            eigs = (e, np.conj(e))
        elif len(g) == 2 and not rigid[i]:
            l1, l2 = sorted(float(e.real) for e in g)
            prod = l1 * l2
            fd = 0.0
            zeta = -(l1 + l2) / (2 * math.sqrt(prod)) if prod > 0 else math.nan
            eigs = tuple(g)
        else:
            fd, zeta, eigs = 0.0, math.nan, tuple(g)
        f = 0.0 if rigid[i] else math.sqrt(max(lam[i], 0.0)) / (2 * math.pi)
        shape = V[:, i].copy()
        shape.setflags(write=False)
        modes.append(Mode(i + 1, f, float(fd), float(zeta), shape, bool(rigid[i]), eigs))
    return ModalResult(lin, tuple(modes))


def natural_frequency(model, p: ParameterSet, mode: int = 2, stiffness: str | float = "mean") -> float:
    """Undamped natural frequency (Hz) of mode ``mode`` (1-based, rigid-body included)."""
    checks.whole("natural_frequency", "mode", mode, lo=1)
    lin = linearise(model, p, stiffness)
    check_mode_number(mode, lin.M.shape[0])
    lam, _, rigid = undamped_modes(lin.M, lin.K)
    return 0.0 if rigid[mode - 1] else math.sqrt(max(lam[mode - 1], 0.0)) / (2 * math.pi)


# ------------------------------------------------------------------ plot
def plot_mode_shapes(result: ModalResult, path, title: str | None = None) -> None:
    """Mass-normalised mode shapes per body, one panel per mode (PNG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    lin = result.linearisation
    n = len(result.modes)
    fig, axes = plt.subplots(1, n, figsize=(2.6 * n + 1, 3.2), sharey=True, squeeze=False)
    xs = np.arange(len(lin.bodies))
    for ax, md in zip(axes[0], result.modes):
        ax.axhline(0, color="k", lw=0.5)
        ax.plot(xs, md.shape, "o-")
        ax.set_xticks(xs, lin.bodies, rotation=30, fontsize=8)
        lab = "rigid body, 0 Hz" if md.rigid else f"{md.frequency:.1f} Hz"
        z = "" if math.isnan(md.damping_ratio) else f", zeta={md.damping_ratio:.3g}"
        ax.set_title(f"mode {md.number}: {lab}{z}", fontsize=8)
    axes[0][0].set_ylabel(r"mass-normalised shape [rad/$\sqrt{\mathrm{kg\,m^2}}$]")
    ks = ", ".join(f"{k:.4g}" for k in lin.stiffness)
    fig.suptitle(title or f"mode shapes, mesh stiffness {ks} N/m", fontsize=9)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
