"""Building torsional drive-train models as explicit hybrid systems.

A model is a set of rigid rotating bodies joined by shafts (spring-dampers)
and gear meshes (time-varying stiffness, backlash, gear error), driven by
torque laws (an induction motor, a constant load).  :class:`ModelBuilder`
collects these elements and :meth:`ModelBuilder.build` turns them into a
:class:`HybridModel`: CasADi SX equations with *explicit modes* (mesh phase and
contact state of every mesh), guard functions with directions, and named
outputs.

Coordinates.  Every body ``k`` turns, in steady operation, at ``g_k * w_ref``
where ``g_k`` is its kinematic ratio (1 for the reference side, ``r_1/r_2``
behind a mesh) and ``w_ref`` the reference speed (the operating point).  The
states are the angles *in that co-rotating frame*, ``phi_k = theta_k -
g_k w_ref t``, and their rates.  They stay small, so absolute tolerances mean
something, while ``theta_k`` itself (which sets the mesh phase) is recovered
exactly as ``phi_k + g_k w_ref t``.  Twists, mesh deflections and the
reduced coordinates of the TSPDR method do not depend on the frame.

References
----------
The paper model is Eqs. (1)-(4) of the seed paper, with the mesh force
multiplied by the base radii in the torque equations (see docs/model.md).
"""
from __future__ import annotations

import contextlib
import itertools
import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Callable, Sequence

import casadi as ca
import numpy as np

from .errors import ModelError, ParameterError
from .fastcall import fast
from .params import Parameter, ParameterSet

DRIVE, SEPARATED, BACK = 1, 0, -1
#: entries of the discrete state per mesh: tooth index, phase, contact, and a
#: stiffness override (N/m; 0 = use the phase law) used by linearisation
ND = 4
CONTACT_NAMES = {DRIVE: "drive", SEPARATED: "separated", BACK: "back"}
#: relative tolerance of the involute condition ``r_b / r_a = z_b / z_a`` and
#: of a tooth count derived from the radii (``teeth * r_b / r_a``)
GEAR_RATIO_RTOL = 1e-3
#: cycles of the fastest mesh per train period above which the period is "too long"
LONG_TRAIN_CYCLES = 200
#: the most a user may raise it to (``train_cycles_limit``; the command-line
#: option ``--max-train-cycles``): each cycle of a section is integrated per
#: Newton map and recorded in the analysis (~0.2 MB a cycle)
MAX_TRAIN_CYCLES = 20_000


@contextlib.contextmanager
def train_cycles_limit(limit: int | None):
    """Within the block, a train period of up to ``limit`` cycles of its
    fastest mesh is run rather than refused (:data:`LONG_TRAIN_CYCLES`;
    ``None``: unchanged).  A hunting-tooth train (co-prime counts such as
    17:41, 23:37, 19:53) has a period of ~1500 cycles: minutes of work."""
    global LONG_TRAIN_CYCLES
    if limit is None:
        yield
        return
    if isinstance(limit, bool) or not isinstance(limit, int) or not 1 <= limit <= MAX_TRAIN_CYCLES:
        raise ParameterError(f"train cycles limit {limit!r} is outside the allowed range 1..{MAX_TRAIN_CYCLES:,}")
    old, LONG_TRAIN_CYCLES = LONG_TRAIN_CYCLES, limit
    try:
        yield
    finally:
        LONG_TRAIN_CYCLES = old


# ---------------------------------------------------------------- elements
@dataclass(frozen=True)
class Body:
    name: str
    inertia: ca.SX
    kinematic: bool = False  # speed prescribed (= g * w_ref), no state


@dataclass(frozen=True)
class Shaft:
    name: str
    a: str
    b: str
    stiffness: ca.SX
    damping: ca.SX
    cubic: ca.SX = ca.SX(0.0)  # hardening coefficient (N m/rad^3)


@dataclass(frozen=True)
class MeshPhase:
    """One piece of a periodic piecewise-linear mesh stiffness.

    ``start``/``end`` are fractions of the mesh pitch (symbolic), ``k_start``
    and ``k_end`` the stiffness at those ends (N/m)."""
    name: str
    start: ca.SX
    end: ca.SX
    k_start: ca.SX
    k_end: ca.SX


@dataclass(frozen=True)
class Marker:
    """A named point of the mesh cycle logged as an event (e.g. K, L)."""
    kind: str
    position: ca.SX  # fraction of the pitch


@dataclass(frozen=True)
class Mesh:
    name: str
    a: str  # driving body
    b: str  # driven body
    r_a: ca.SX
    r_b: ca.SX
    teeth: ca.SX  # tooth number of body a (sets the pitch 2 pi / teeth)
    phases: tuple[MeshPhase, ...]
    damping: ca.SX
    backlash: ca.SX
    error: ca.SX
    markers: tuple[Marker, ...] = ()
    #: tooth number of body b; None: derived as ``teeth * r_b / r_a``, rounded
    teeth_b: ca.SX | None = None


@dataclass(frozen=True)
class Check:
    """A range condition on the value of a model element (an inertia, a
    stiffness, a contact ratio, ...).  Checked when the model is built if the
    value is a literal, and by :meth:`HybridModel.check_params` for a value
    that depends on parameters."""
    what: str  # e.g. "body 'gear1': inertia"
    expr: ca.SX
    unit: str
    lower: float = -math.inf
    upper: float = math.inf
    lower_open: bool = False
    upper_open: bool = False
    integer: bool = False

    def range_text(self) -> str:
        lo = "(" if self.lower_open or self.lower == -math.inf else "["
        hi = ")" if self.upper_open or self.upper == math.inf else "]"
        return f"{lo}{self.lower:g}, {self.upper:g}{hi} {self.unit}".rstrip()

    def test(self, v: float, model: str | None = None) -> None:
        """Raise :class:`ModelError` if the value ``v`` violates the condition."""
        where = f"model {model!r}, " if model else ""
        bad = (not math.isfinite(v) or v < self.lower or v > self.upper
               or (self.lower_open and v == self.lower) or (self.upper_open and v == self.upper))
        if bad:
            unit = f" {self.unit}" if self.unit else ""
            raise ModelError(f"{where}{self.what} = {v:g}{unit} is outside the "
                             f"allowed range {self.range_text()}")
        if self.integer and not _whole(v):
            raise ModelError(f"{where}{self.what} = {v:g} must be a whole number "
                             f"(range {self.range_text()})")

    def prefixed(self, prefix: str) -> "Check":
        from dataclasses import replace
        return replace(self, what=f"{prefix}{self.what}")


class StiffnessLaw(tuple):
    """``(phases, markers)`` of a mesh stiffness law (unpacks as that pair),
    with the range :class:`Check` s of the law's arguments in ``checks``."""

    def __new__(cls, phases, markers, checks=()):
        law = super().__new__(cls, (tuple(phases), tuple(markers)))
        law.checks = tuple(checks)
        return law


def _checked(checks):
    """Test the literal ones of ``checks`` now; return the symbolic ones."""
    rest = []
    for c in checks:
        v = _literal(c.expr)
        if v is None:
            rest.append(c)
        else:
            c.test(v)
    return tuple(rest)


def _whole(v: float, rtol: float = 1e-9) -> bool:
    return math.isfinite(v) and abs(v - round(v)) <= rtol * max(1.0, abs(v))


def _literal(expr) -> float | None:
    """The value of a constant expression, ``None`` if it depends on symbols."""
    e = ca.SX(expr)
    if e.numel() != 1:
        raise ModelError(f"expected a scalar, got an expression of shape {e.shape}")
    return float(ca.DM(e)) if e.is_constant() else None


#: relative mismatch of the speed ratios around a closed loop above which
#: the train cannot turn (round-off of the radii's products: ~1e-16)
LOOP_RATIO_TOL = 1e-9

#: how far (fraction of the pitch) a stiffness phase may start from the end
#: of the one before, the first from 0 and the last end from 1 (round-off)
PHASE_TILE_TOL = 1e-12

#: meshes up to which a static equilibrium tries every combination of flanks
#: (2^10 linear solves) after the guided tries
STATIC_CONTACT_MESHES = 10


def implied_contact(implied, contact, guards):
    """The contact of each mesh that a static solution implies (``implied``,
    from its twists), except where the flank assumed (``contact``) just
    touches (no load through the mesh: the guard within 1e-15 of 0): that
    contact stays."""
    c = np.asarray(contact)
    touching = np.abs(np.where(c == DRIVE, guards[2::4], guards[3::4])) < 1e-15
    return np.where(touching, c, implied)


def static_contact_search(n_meshes: int, attempt):
    """The loaded flank of every mesh at a static equilibrium.

    ``attempt(c)`` solves the statics with mesh ``j`` in contact ``c[j]``
    (``DRIVE`` or ``BACK``) and returns ``(result, implied)``: the solution
    and the contact of every mesh its twists imply (``None`` where the solve
    failed).  Tried in turn: every mesh on its drive flank, the sides a try
    implies (a mesh declared from its driven gear, or a reversed stage, runs
    on its back flank; a mesh left within its backlash moves to its other
    flank), every mesh on its back flank (a reversed load), then every
    combination (up to :data:`STATIC_CONTACT_MESHES` meshes).  Returns the
    first result whose implied contact is the one assumed, or ``None``."""
    n = n_meshes
    pending = [(DRIVE,) * n, (BACK,) * n]
    rest = itertools.product((DRIVE, BACK), repeat=n) if n <= STATIC_CONTACT_MESHES else iter(())
    tried = set()
    while True:
        c = pending.pop(0) if pending else next(rest, None)
        if c is None:
            return None
        if c in tried:
            continue
        tried.add(c)
        result, implied = attempt(c)
        if implied is None:
            continue
        implied = tuple(int(v) for v in implied)
        if implied == c:
            return result
        pending.insert(0, tuple(-c[j] if implied[j] == SEPARATED else implied[j] for j in range(n)))


#: the most teeth a gear may have (the largest ring gears have a few hundred)
MAX_TEETH = 100_000


def gear_tooth_counts(name: str, r_a: float, r_b: float, teeth: float, teeth_b: float | None,
                      model: str = "?") -> tuple[int, int]:
    """Tooth counts ``(z_a, z_b)`` of a mesh from its numeric gear data.

    Checks the involute condition: the gears turn at the ratio of their base
    radii, which must equal the tooth ratio, ``r_b / r_a = z_b / z_a`` within
    :data:`GEAR_RATIO_RTOL` (relative).  Without ``teeth_b`` the driven
    gear's count is *assumed* to be ``teeth * r_b / r_a`` rounded, and that
    product must be a whole number within the same tolerance.

    Raises
    ------
    ModelError
        Zero, negative or fractional tooth counts; radii that are not
        positive; a base-radius ratio that differs from the tooth ratio.
    """
    where = f"model {model!r}, mesh {name!r}"
    for label, r in (("r_a", r_a), ("r_b", r_b)):
        if not (math.isfinite(r) and r > 0):
            raise ModelError(f"{where}: base radius {label} = {r:g} m must be > 0")
    for label, z in (("teeth", teeth), ("teeth_b", teeth_b)):
        if z is None:
            continue
        if not (math.isfinite(z) and 1 <= z <= MAX_TEETH):
            raise ModelError(f"{where}: tooth count {label} = {z:g} must be a whole number in 1..{MAX_TEETH:,} "
                             f"(a mesh cycle is 1 / teeth of a revolution: more teeth only cost time)")
        if not _whole(z):
            raise ModelError(f"{where}: tooth count {label} = {z:g} is fractional; "
                             f"a gear has a whole number (>= 1) of teeth")
    z_a = int(round(teeth))
    ratio_r = r_b / r_a
    if teeth_b is None:
        zb = teeth * ratio_r
        if not (math.isfinite(zb) and zb <= MAX_TEETH):
            raise ModelError(f"{where}: the driven gear's tooth count teeth * r_b / r_a = {zb:.6g} is outside "
                             f"1..{MAX_TEETH:,}")
        z_b = int(round(zb))
        if z_b < 1 or abs(zb - z_b) > GEAR_RATIO_RTOL * z_b:
            raise ModelError(
                f"{where}: the driven gear's tooth count is not given and teeth * r_b / r_a = "
                f"{z_a} * {r_b:g} / {r_a:g} = {zb:.6g} is not a whole number within "
                f"{GEAR_RATIO_RTOL:g} relative; pass teeth_b= to mesh()")
        return z_a, z_b
    z_b = int(round(teeth_b))
    ratio_z = z_b / z_a
    if abs(ratio_r / ratio_z - 1) > GEAR_RATIO_RTOL:
        raise ModelError(
            f"{where}: base-radius ratio r_b / r_a = {r_b:g} / {r_a:g} = {ratio_r:.6g} differs from "
            f"the tooth ratio z_b / z_a = {z_b} / {z_a} = {ratio_z:.6g} by "
            f"{abs(ratio_r / ratio_z - 1):.3g} relative (allowed {GEAR_RATIO_RTOL:g}: involute "
            f"gears turn at the ratio of their base radii, which equals the tooth ratio)")
    return z_a, z_b


@dataclass(frozen=True)
class TorqueLaw:
    """External torque on a body: ``torque(omega_body) -> SX``.

    ``stable_speed`` gives the speed range (rad/s, in the body's own speed)
    where the law is a stable driver, used to pick the operating point."""
    name: str
    body: str
    torque: Callable[[ca.SX], ca.SX]
    stable_speed: Callable[[], tuple[ca.SX, ca.SX]] | None = None
    outputs: Callable[[ca.SX], dict[str, ca.SX]] | None = None


def trapezoidal_stiffness(k_min, k_max, epsilon, ramp=0.06, marker_position=0.5) -> StiffnessLaw:
    """Eq. (3) of the paper: single/ramp-up/double/ramp-down phases.

    With ``x`` the mesh position in [0, 1): ``k_min`` on [0, 1.88-eps),
    ramp up on [1.88-eps, 1.94-eps), ``k_max`` on [1.94-eps, 1-ramp), ramp
    down on [1-ramp, 1).  Markers ``K`` (single-to-double alteration) and
    ``L`` (double-to-single) sit at ``marker_position`` of each ramp (0.5: the
    mid-point; see docs/margins.md for why).

    Parameters
    ----------
    k_min, k_max : float or SX
        Single- and double-pair stiffness (N/m), ``0 < k_min <= k_max``.
    epsilon : float or SX
        Contact ratio, ``1 < epsilon < 2 - 2 ramp`` (every phase has a
        positive length).
    ramp : float
        Length of each ramp (fraction of the pitch), ``0 < ramp < 0.5``.
    marker_position : float
        Place of K and L on their ramps, in [0, 1].

    Raises
    ------
    ModelError
        A literal argument out of its range (now); a parameter-dependent one
        is checked by :meth:`HybridModel.check_params`.
    """
    for label, v, ok, rng in (("ramp", ramp, lambda r: 0 < r < 0.5, "(0, 0.5)"),
                              ("marker_position", marker_position, lambda r: 0 <= r <= 1, "[0, 1]")):
        lit = _literal(v)
        if lit is None or not ok(lit):
            raise ModelError(f"trapezoidal_stiffness: {label} = {v} must be a number in {rng}")
    ramp = float(ramp)
    checks = _checked((
        Check("trapezoidal_stiffness: k_min", ca.SX(k_min), "N/m", 0.0, lower_open=True),
        Check("trapezoidal_stiffness: k_max", ca.SX(k_max), "N/m", 0.0, lower_open=True),
        Check("trapezoidal_stiffness: k_max - k_min", ca.SX(k_max) - k_min, "N/m", 0.0),
        Check("trapezoidal_stiffness: epsilon (contact ratio)", ca.SX(epsilon), "", 1.0,
              2.0 - 2.0 * ramp, lower_open=True, upper_open=True),
    ))
    up0 = 2.0 - 2.0 * ramp - epsilon  # = 1.88 - eps for the paper's ramp 0.06
    up1 = up0 + ramp
    dn0 = 1.0 - ramp
    phases = (
        MeshPhase("single", 0.0, up0, k_min, k_min),
        MeshPhase("ramp_up", up0, up1, k_min, k_max),
        MeshPhase("double", up1, dn0, k_max, k_max),
        MeshPhase("ramp_down", dn0, 1.0, k_max, k_min),
    )
    markers = (Marker("K", up0 + marker_position * ramp),
               Marker("L", dn0 + marker_position * ramp))
    return StiffnessLaw(phases, markers, checks)


def constant_stiffness(k) -> StiffnessLaw:
    """A single phase of constant stiffness ``k`` > 0 (N/m), for tests and linear models."""
    checks = _checked((Check("constant_stiffness: k", ca.SX(k), "N/m", 0.0, lower_open=True),))
    return StiffnessLaw((MeshPhase("constant", 0.0, 1.0, k, k),), (), checks)


# ---------------------------------------------------------------- builder
class ModelBuilder:
    """Collects bodies, shafts, meshes and torque laws of a model.

    Examples
    --------
    >>> b = ModelBuilder("two_mass", [Parameter("J", "kg m^2", 1.0, 0, lower_open=True)])
    >>> p = b.p
    >>> _ = b.body("a", p["J"]); _ = b.body("b", p["J"])
    >>> _ = b.shaft("s", "a", "b", 100.0, 0.1)
    """

    def __init__(self, name: str, parameters: Sequence[Parameter], description: str = ""):
        self.name = name
        self.description = description
        self.parameters = parameters if isinstance(parameters, tuple) else tuple(parameters)  # keeps a ParameterTable's constraints
        names = [s.name for s in self.parameters]
        if len(set(names)) != len(names):
            raise ModelError(f"model {name!r}: duplicate parameter names")
        self._p = ca.SX.sym("p", len(names))
        self.p = {n: self._p[i] for i, n in enumerate(names)}
        self.bodies: list[Body] = []
        self.shafts: list[Shaft] = []
        self.meshes: list[Mesh] = []
        self.torques: list[TorqueLaw] = []
        self.extra_outputs: dict[str, Callable] = {}
        self.reference: str | None = None
        self.reference_speed: ca.SX | None = None  # for kinematic drives
        #: range conditions that depend on parameters (HybridModel.check_params)
        self.checks: list[Check] = []

    def _check_body(self, name):
        if name not in {b.name for b in self.bodies}:
            raise ModelError(f"model {self.name!r}: unknown body {name!r}")

    def _new_name(self, kind: str, name, taken) -> None:
        """An element's name: a non-empty string used once among its kind
        (two meshes of one name shared one set of outputs, one lost)."""
        if not (isinstance(name, str) and name.strip()):
            raise ModelError(f"model {self.name!r}: a {kind} name must be a non-empty string, got {name!r}")
        if name in taken:
            raise ModelError(f"model {self.name!r}: {kind} {name!r} defined twice")

    def _two_bodies(self, kind: str, name: str, a, b) -> None:
        self._check_body(a), self._check_body(b)
        if a == b:
            raise ModelError(f"model {self.name!r}: {kind} {name!r} connects body {a!r} to itself")

    @staticmethod
    def _numeric(what: str, v, model: str):
        """A literal number or a CasADi expression of the parameters."""
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating, ca.SX, ca.DM)):
            raise ModelError(f"model {model!r}: {what} = {v!r} must be a number or an expression of the "
                             f"parameters (b.p[NAME]), got {type(v).__name__}")

    def _require(self, what, value, unit, lower=-math.inf, upper=math.inf, lower_open=False,
                 upper_open=False, integer=False):
        """A range condition on an element's value: tested now for a literal,
        kept for :meth:`HybridModel.check_params` if it depends on parameters."""
        c = Check(what, ca.SX(value), unit, lower, upper, lower_open, upper_open, integer)
        v = _literal(c.expr)
        if v is None:
            self.checks.append(c)
        else:
            c.test(v, self.name)

    def body(self, name: str, inertia, kinematic_speed=None) -> str:
        """Add a rigid body of ``inertia`` (kg m^2, > 0).  With ``kinematic_speed``
        (rad/s) its speed is prescribed and it carries no state (its inertia,
        then >= 0, does not enter the equations).

        Raises
        ------
        ModelError
            A name used twice, a second kinematic body, or a literal inertia
            out of range (a parameter-dependent one: :meth:`HybridModel.check_params`).
        """
        self._new_name("body", name, {b.name for b in self.bodies})
        self._numeric(f"body {name!r}: inertia", inertia, self.name)
        kin = kinematic_speed is not None
        self._require(f"body {name!r}: inertia", inertia, "kg m^2", 0.0, lower_open=not kin)
        self.bodies.append(Body(name, ca.SX(inertia), kin))
        if self.reference is None or kin:
            if kin and self.reference_speed is not None:
                raise ModelError("only one kinematic (speed-prescribed) body is supported")
            self.reference = name
            if kin:
                self.reference_speed = ca.SX(kinematic_speed)
        return name

    def shaft(self, name, a, b, stiffness, damping, cubic=0.0) -> str:
        """Torsional spring-damper between bodies ``a`` and ``b``: torque
        ``k tw + k3 tw^3 + c tw'`` (k >= 0 in N m/rad, c >= 0 in N m s/rad,
        the optional ``cubic`` k3 in N m/rad^3: > 0 hardening, < 0 softening)."""
        self._new_name("shaft", name, {s.name for s in self.shafts})
        self._two_bodies("shaft", name, a, b)
        for what, v in (("stiffness", stiffness), ("damping", damping), ("cubic stiffness", cubic)):
            self._numeric(f"shaft {name!r}: {what}", v, self.name)
        self._require(f"shaft {name!r}: stiffness", stiffness, "N m/rad", 0.0)
        self._require(f"shaft {name!r}: damping", damping, "N m s/rad", 0.0)
        self._require(f"shaft {name!r}: cubic stiffness", cubic, "N m/rad^3")
        self.shafts.append(Shaft(name, a, b, ca.SX(stiffness), ca.SX(damping), ca.SX(cubic)))
        return name

    def mesh(self, name, a, b, r_a, r_b, teeth, stiffness, damping,
             backlash=0.0, error=0.0, *, teeth_b=None) -> str:
        """Gear mesh between driving body ``a`` and driven body ``b``.

        Parameters
        ----------
        name : str
            Mesh name (outputs ``{name}_force``, ...).
        a, b : str
            Driving and driven body.
        r_a, r_b : float or SX
            Base radii (m), > 0.
        teeth : float or SX
            Tooth count of the driving gear (sets the pitch ``2 pi / teeth``).
        stiffness : StiffnessLaw
            ``(phases, markers)`` from :func:`trapezoidal_stiffness` or
            :func:`constant_stiffness`.
        damping : float or SX
            Mesh damping (N s/m), >= 0.
        backlash, error : float or SX
            Total backlash (m, >= 0) and gear error (m) of Eq. (2).
        teeth_b : float or SX, optional
            Tooth count of the driven gear.  When absent it is **assumed** to
            be ``teeth * r_b / r_a`` rounded to the nearest whole number, which
            must lie within :data:`GEAR_RATIO_RTOL` of it (the paper's data:
            25 * 56.38 / 46.98 = 30.002 -> 30).

        Notes
        -----
        Involute gears turn at the ratio of their base radii, which equals the
        tooth ratio: ``r_b / r_a`` must equal ``teeth_b / teeth`` within
        :data:`GEAR_RATIO_RTOL` (relative).  The kinematics follow the radii;
        the tooth counts set the train's period (:meth:`HybridModel.train_period`).

        When the checks run: tooth counts, radii, damping and backlash given
        as numbers are checked here, at once; values that depend on
        parameters are checked by :meth:`HybridModel.check_params` (called by
        :meth:`HybridModel.train_period`, :meth:`HybridModel.default_params`,
        :meth:`HybridModel.params` and the modal analysis).

        Raises
        ------
        ModelError
            Unknown body; zero, negative or fractional teeth; radii not
            positive; a base-radius ratio that is not the tooth ratio; a
            negative damping or backlash; a stiffness law out of range.
        """
        self._new_name("mesh", name, {m.name for m in self.meshes})
        self._two_bodies("mesh", name, a, b)
        where = f"mesh {name!r}: "
        for what, v in (("r_a", r_a), ("r_b", r_b), ("teeth", teeth), ("damping", damping),
                        ("backlash", backlash), ("error", error)) + ((("teeth_b", teeth_b),) if teeth_b is not None else ()):
            self._numeric(where + what, v, self.name)
        if not (isinstance(stiffness, tuple) and len(stiffness) == 2):
            raise ModelError(f"model {self.name!r}, {where}stiffness must be a stiffness law (phases, markers): "
                             f"trapezoidal_stiffness(...), constant_stiffness(k) or your own StiffnessLaw, got "
                             f"{type(stiffness).__name__} {stiffness!r:.40}")
        self._require(where + "base radius r_a", r_a, "m", 0.0, lower_open=True)
        self._require(where + "base radius r_b", r_b, "m", 0.0, lower_open=True)
        self._require(where + "tooth count teeth", teeth, "", 1.0, integer=True)
        if teeth_b is not None:
            self._require(where + "tooth count teeth_b", teeth_b, "", 1.0, integer=True)
        self._require(where + "damping", damping, "N s/m", 0.0)
        self._require(where + "backlash", backlash, "m", 0.0)
        self._require(where + "gear error", error, "m")
        lits = [_literal(v) for v in (r_a, r_b, teeth)] + [None if teeth_b is None else _literal(teeth_b)]
        if None not in lits[:3] and (teeth_b is None or lits[3] is not None):
            gear_tooth_counts(name, *lits, model=self.name)
        phases, markers = stiffness
        for c in getattr(stiffness, "checks", ()):
            self.checks.append(c.prefixed(where))
        if not phases:
            raise ModelError(f"model {self.name!r}, {where}the stiffness law has no phases")
        # the phases tile one pitch, [0, 1), in order: the mode machinery steps
        # through them by index (out of order gave impossible force statistics,
        # short of 1 a shortened pitch or an IndexError, a gap the next phase)
        tile = "fraction of the pitch; the phases must tile [0, 1) contiguously and in order"
        self._require(f"{where}start of the first stiffness phase {phases[0].name!r} ({tile})",
                      phases[0].start, "", -PHASE_TILE_TOL, PHASE_TILE_TOL)
        for prev, ph in zip(phases, phases[1:]):
            self._require(f"{where}start of stiffness phase {ph.name!r} minus the end of {prev.name!r} ({tile})",
                          ca.SX(ph.start) - prev.end, "", -PHASE_TILE_TOL, PHASE_TILE_TOL)
        self._require(f"{where}end of the last stiffness phase {phases[-1].name!r} ({tile})",
                      phases[-1].end, "", 1.0 - PHASE_TILE_TOL, 1.0 + PHASE_TILE_TOL)
        for mk in markers:
            self._require(f"{where}position of marker {mk.kind!r} (fraction of the pitch)", mk.position, "",
                          0.0, 1.0)
        for ph in phases:
            self._require(f"{where}length of stiffness phase {ph.name!r} (fraction of the pitch)",
                          ca.SX(ph.end) - ph.start, "", 0.0, lower_open=True)
            self._require(f"{where}stiffness at the start of phase {ph.name!r}", ph.k_start, "N/m", 0.0)
            self._require(f"{where}stiffness at the end of phase {ph.name!r}", ph.k_end, "N/m", 0.0)
        self.meshes.append(Mesh(name, a, b, ca.SX(r_a), ca.SX(r_b), ca.SX(teeth),
                                tuple(phases), ca.SX(damping), ca.SX(backlash),
                                ca.SX(error), tuple(markers),
                                None if teeth_b is None else ca.SX(teeth_b)))
        return name

    def torque(self, name, body, law, stable_speed=None, outputs=None) -> str:
        """External torque ``law(omega_body)`` (N m) on ``body``."""
        self._new_name("torque", name, {t.name for t in self.torques})
        self._check_body(body)
        for what, f in (("law", law), ("stable_speed", stable_speed)):
            if f is not None and not callable(f):
                raise ModelError(f"model {self.name!r}: torque {name!r}: {what} must be a function (of the "
                                 f"body's speed omega for the law: lambda omega: ...), got {type(f).__name__}")
        self.torques.append(TorqueLaw(name, body, law, stable_speed, outputs))
        return name

    def output(self, name: str, fn: Callable[["Symbols"], ca.SX]) -> None:
        """Register an output ``fn(symbols) -> SX`` evaluated after the solve."""
        self._new_name("output", name, self.extra_outputs)
        if not callable(fn):
            raise ModelError(f"model {self.name!r}: output {name!r} must be a function of the symbols "
                             f"(lambda s: ...), got {type(fn).__name__}")
        self.extra_outputs[name] = fn

    def build(self) -> "HybridModel":
        return HybridModel(self)


# ---------------------------------------------------------------- train period
@dataclass(frozen=True)
class TrainPeriod:
    """The fundamental period of a gear train: the least common multiple of
    the mesh periods, exact from the tooth counts.

    Attributes
    ----------
    cycles : dict
        Mesh name -> mesh cycles (tooth passes) in one train period (int).
        Not rational: the cycles of each mesh during ``section_cycles`` = 1
        cycle of the section mesh (float).
    seconds : float
        The period (s) at the reference speed: ``section_cycles`` divided by
        the section mesh's tooth-pass frequency (the frequency the simulation
        runs at, from the base radii).
    section_mesh : int
        Index of the mesh whose cycles define the Poincare section (its
        tooth passes are the section crossings).
    section_cycles : int
        Cycles of the section mesh per train period.
    revolutions : dict
        Body name -> revolutions in one train period (``Fraction``; float
        when not rational).
    rational : bool
        False when a tooth count is not a whole number (only possible with
        ``check=False``): the train then has no common period.
    too_long : bool
        More than :data:`LONG_TRAIN_CYCLES` cycles of the fastest mesh.
    phase_drift : float
        Largest mismatch (in mesh cycles) over one period between the tooth-
        count cycles and the cycles at the simulated speeds (from the base
        radii): 0 up to round-off when the radii are exactly in tooth ratio;
        for radii in tooth ratio only to :data:`GEAR_RATIO_RTOL` the motion
        is not exactly periodic over ``seconds``.
    note : str
        One line with the numbers (empty when nothing is to say).
    """
    cycles: dict
    seconds: float
    section_mesh: int
    section_cycles: int
    revolutions: dict
    rational: bool = True
    too_long: bool = False
    phase_drift: float = 0.0
    note: str = ""

    def as_dict(self) -> dict:
        """JSON-ready: seconds (s), cycles per mesh, revolutions per body (as floats)."""
        return {"seconds": self.seconds, "cycles": {k: (int(v) if self.rational else float(v))
                                                    for k, v in self.cycles.items()},
                "section_mesh": self.section_mesh, "section_cycles": self.section_cycles,
                "revolutions": {k: float(v) for k, v in self.revolutions.items()},
                "rational": self.rational, "too_long": self.too_long,
                "phase_drift": self.phase_drift, "note": self.note}


def lcm_of_periods(rates: Sequence[Fraction]) -> Fraction:
    """Smallest ``R > 0`` with ``R q`` whole for every rate ``q`` (exact):
    ``lcm(denominators) / gcd(numerators)`` of the reduced fractions."""
    rates = [Fraction(q) for q in rates]
    if not rates or any(q <= 0 for q in rates):
        raise ValueError(f"rates must be positive, got {rates}")
    return Fraction(math.lcm(*(q.denominator for q in rates)), math.gcd(*(q.numerator for q in rates)))


# ---------------------------------------------------------------- compiled model
@dataclass
class Symbols:
    """Symbolic handles passed to output functions."""
    t: ca.SX
    x: ca.SX
    p: dict
    d: ca.SX
    w_ref: ca.SX
    theta: dict
    omega: dict
    alpha: dict  # angular accelerations (from the equations of motion)
    phi: dict
    phidot: dict
    ratio: dict  # kinematic ratios g_k
    inertia: dict
    values: dict  # the outputs built so far


def check_call(model, p, what: str) -> None:
    """Refuse, before any work, a ``model`` that is not a built model or a
    ``p`` that is not its parameter set (``what`` names the function)."""
    if not isinstance(model, HybridModel):
        raise ParameterError(f"{what}: model must be a built model (mgtool.load_model(NAME) or a "
                             f"ModelBuilder's build()), got {type(model).__name__} {model!r:.60}")
    model._param_vector(p)


class HybridModel:
    """A built model: CasADi equations, modes, guards and outputs.

    Discrete state ``d`` (a float vector): for each mesh ``[tooth, phase,
    contact, k_fix]`` with ``tooth`` the tooth-pass index n (the mesh position is
    ``theta_a / pitch - n``), ``phase`` the index into the mesh's phases and
    ``contact`` +1 (drive side), 0 (separated), -1 (back side); ``k_fix`` > 0
    replaces the mesh stiffness law by that constant (N/m), for linearisation.
    """

    def __init__(self, b: ModelBuilder):
        self.name = b.name
        self.description = b.description
        self.parameters = b.parameters
        self.builder = b
        self.bodies = list(b.bodies)
        self.meshes = list(b.meshes)
        self.shafts = list(b.shafts)
        self.torques = list(b.torques)
        if not self.bodies:
            raise ModelError(f"model {self.name!r} has no bodies")
        self._ratios()
        free = [bd for bd in self.bodies if not bd.kinematic]
        self.free_bodies = [bd.name for bd in free]
        n = len(free)
        self.state_names = [f"phi_{nm}" for nm in self.free_bodies] + \
                           [f"phidot_{nm}" for nm in self.free_bodies]
        self.nx = 2 * n
        self.nd = ND * len(self.meshes)
        self._t = ca.SX.sym("t")
        self._x = ca.SX.sym("x", self.nx)
        self._d = ca.SX.sym("d", max(self.nd, 1))
        self._w = ca.SX.sym("w_ref")
        self._p = b._p
        self._equations()
        self._compile()

    # -- kinematics
    def _ratios(self):
        g = {self.builder.reference: ca.SX(1.0)}
        edges = [(s.a, s.b, None) for s in self.shafts] + [(m.a, m.b, m) for m in self.meshes]
        changed = True
        while changed:
            changed = False
            for a, bb, m in edges:
                ra = 1.0 if m is None else m.r_a / m.r_b
                if a in g and bb not in g:
                    g[bb] = g[a] * ra; changed = True
                elif bb in g and a not in g:
                    g[a] = g[bb] / ra; changed = True
        missing = [bd.name for bd in self.bodies if bd.name not in g]
        if missing:
            raise ModelError(f"model {self.name!r}: bodies {missing} are not connected "
                             f"to the reference body {self.builder.reference!r}")
        self.ratio_expr = g
        # a closed loop (two paths between two bodies: a split torque path, an
        # idler's two meshes into one shaft line) must give every body one
        # speed ratio; each element's relative mismatch, checked per parameter
        # set (check_params): a shaft twist is phi_a - phi_b, so a mismatch
        # would wind it up without limit and be silently dropped
        self._loop_names = [("shaft " + s.name) for s in self.shafts] + [("mesh " + m.name) for m in self.meshes]
        self._loop_ends = [(a, bb) for a, bb, _ in edges]
        self._loop_expr = ca.vertcat(*[(g[bb] - g[a] * (1.0 if m is None else m.r_a / m.r_b)) / g[bb]
                                       for a, bb, m in edges]) if edges else ca.SX(0, 1)

    def _equations(self):
        t, x, d, w = self._t, self._x, self._d, self._w
        n = len(self.free_bodies)
        phi, phid, theta, omega = {}, {}, {}, {}
        for bd in self.bodies:
            g = self.ratio_expr[bd.name]
            if bd.kinematic:
                phi[bd.name] = ca.SX(0.0); phid[bd.name] = ca.SX(0.0)
            else:
                i = self.free_bodies.index(bd.name)
                phi[bd.name] = x[i]; phid[bd.name] = x[n + i]
            theta[bd.name] = phi[bd.name] + g * w * t
            omega[bd.name] = phid[bd.name] + g * w
        torque = {bd.name: ca.SX(0.0) for bd in self.bodies}
        out = {}
        diss, param, energy, p_ext = [], [], [], []
        for s in self.shafts:
            tw = phi[s.a] - phi[s.b]  # = theta_a - theta_b (same kinematic ratio)
            T = s.stiffness * tw + s.cubic * tw ** 3 + s.damping * (phid[s.a] - phid[s.b])
            torque[s.a] -= T; torque[s.b] += T
            out[f"{s.name}_twist"] = phi[s.a] - phi[s.b]
            out[f"{s.name}_torque"] = T
            diss.append(s.damping * (phid[s.a] - phid[s.b]) ** 2)
            energy.append(0.5 * s.stiffness * tw ** 2 + 0.25 * s.cubic * tw ** 4)
        self.guard_info = []  # (mesh index, kind of guard) per guard entry
        guards, markers = [], []
        for j, m in enumerate(self.meshes):
            n_tooth, ph, ct, k_fix = d[ND * j], d[ND * j + 1], d[ND * j + 2], d[ND * j + 3]
            pitch = 2 * ca.pi / m.teeth
            pos = theta[m.a] / pitch - n_tooth  # mesh position in [0, 1)
            ks = ca.SX(0.0); start = ca.SX(0.0); end = ca.SX(0.0)
            for i, phs in enumerate(m.phases):
                lin = phs.k_start + (phs.k_end - phs.k_start) * (pos - phs.start) / (phs.end - phs.start)
                ks = ca.if_else(ph == i, lin, ks)
                start = ca.if_else(ph == i, phs.start, start)
                end = ca.if_else(ph == i, phs.end, end)
            ks = ca.if_else(k_fix > 0, k_fix, ks)
            # Eq. (2): dead zone of half-width b/2 around the gear error
            dr = m.r_a * phi[m.a] - m.r_b * phi[m.b] - m.error  # frame-free
            drdot = m.r_a * phid[m.a] - m.r_b * phid[m.b]
            defl = ca.if_else(ct > 0, dr - m.backlash / 2,
                              ca.if_else(ct < 0, dr + m.backlash / 2, 0.0))
            defl_dot = ca.if_else(ct == 0, 0.0, drdot)
            F = ks * defl + m.damping * defl_dot
            torque[m.a] -= m.r_a * F
            torque[m.b] += m.r_b * F
            out[f"{m.name}_force"] = F
            out[f"{m.name}_force_squared"] = F * F
            diss.append(m.damping * defl_dot ** 2)
            param.append((ks, defl))
            energy.append(0.5 * ks * defl ** 2)
            out[f"{m.name}_elastic_force"] = ks * defl
            out[f"{m.name}_stiffness"] = ks
            out[f"{m.name}_deflection"] = defl
            out[f"{m.name}_transmission_error"] = dr
            out[f"{m.name}_position"] = pos
            # guards: phase end (crossing up), phase start (crossing down),
            # drive-side flank (dr - b/2), back-side flank (dr + b/2)
            guards += [pos - end, pos - start, dr - m.backlash / 2, dr + m.backlash / 2]
            self.guard_info += [(j, "phase_end"), (j, "phase_start"),
                                (j, "flank_drive"), (j, "flank_back")]
            for mk in m.markers:
                markers.append((mk.kind, pos - mk.position, m.name))
        for tq in self.torques:
            T = tq.torque(omega[tq.body])
            torque[tq.body] += T
            out[f"{tq.name}_torque"] = T
            p_ext.append(T * omega[tq.body])
            if tq.outputs is not None:
                out.update(tq.outputs(omega[tq.body]))
        # a speed-prescribed body is held by the torque that cancels the
        # others on it (its acceleration is zero); that torque does work
        p_con = ca.SX(0.0)
        for bd in self.bodies:
            if bd.kinematic:
                T_c = -torque[bd.name]
                out[f"{bd.name}_constraint_torque"] = T_c
                p_con += T_c * omega[bd.name]
        # equations of motion in the co-rotating frame (w_ref constant)
        acc = [torque[nm] / bd.inertia for nm, bd in
               ((bd.name, bd) for bd in self.bodies if not bd.kinematic)]
        self._ode = ca.vertcat(*[phid[nm] for nm in self.free_bodies], *acc)
        alpha = {bd.name: ca.SX(0.0) for bd in self.bodies}
        for i, nm in enumerate(self.free_bodies):
            alpha[nm] = acc[i]
        # energy balance: d(energy)/dt = power_external - power_dissipated
        # + power_parametric, the last from the time-varying mesh stiffness
        # (Eq. 1 has no torque from dk/dtheta, so k'(t) delta^2 / 2 is injected)
        # power_external: the torque laws plus the constraint torque of a
        # speed-prescribed body (power_applied + power_constraint)
        out["power_applied"] = sum(p_ext, ca.SX(0.0))
        out["power_constraint"] = p_con
        out["power_external"] = out["power_applied"] + p_con
        out["power_dissipated"] = sum(diss, ca.SX(0.0))
        out["power_parametric"] = sum((0.5 * self.total_derivative(k) * dl ** 2 for k, dl in param),
                                      ca.SX(0.0))
        out["energy"] = sum(energy, ca.SX(0.0)) + sum(
            (0.5 * bd.inertia * omega[bd.name] ** 2 for bd in self.bodies if not bd.kinematic), ca.SX(0.0))
        for bd in self.bodies:
            out[f"theta_{bd.name}"] = theta[bd.name]
            out[f"omega_{bd.name}"] = omega[bd.name]
            out[f"alpha_{bd.name}"] = alpha[bd.name]
        self.sym = Symbols(t, x, self.builder.p, d, w, theta, omega, alpha, phi, phid,
                           dict(self.ratio_expr), {bd.name: bd.inertia for bd in self.bodies}, out)
        for name, fn in self.builder.extra_outputs.items():
            out[name] = fn(self.sym)
        self._guards = ca.vertcat(*guards) if guards else ca.SX(0, 1)
        self._markers = markers
        self.output_exprs = dict(out)

    def _fn(self, name, exprs):
        args = [self._t, self._x, self._p, self._d, self._w]
        return ca.Function(name, args, [ca.cse(exprs)], ["t", "x", "p", "d", "w_ref"], ["out"])

    def total_derivative(self, e):
        """d e / d t along the flow (for guards and output events)."""
        return ca.jtimes(e, self._x, self._ode) + ca.jacobian(e, self._t)

    def _compile(self):
        self.f_ode = self._fn("ode", self._ode)
        self.f_jac = self._fn("jac_x", ca.jacobian(self._ode, self._x))
        self.output_names = list(self.output_exprs)
        self.f_out = self._fn("outputs", ca.vertcat(*self.output_exprs.values()))
        self.f_guard = self._fn("guards", ca.vertcat(self._guards, self.total_derivative(self._guards)))
        #: d(guards)/dx, for saltation matrices
        self.f_guard_jac = self._fn("guards_jac_x", ca.jacobian(self._guards, self._x))
        self.marker_kinds = [k for k, _, _ in self._markers]
        self.marker_exprs = [e for _, e, _ in self._markers]
        ratios = ca.vertcat(*[self.ratio_expr[bd.name] for bd in self.bodies])
        self.f_ratio = ca.Function("ratios", [self._p], [ratios])
        self.f_inertia = ca.Function("inertias", [self._p],
                                     [ca.vertcat(*[bd.inertia for bd in self.bodies])])
        self._checks = tuple(self.builder.checks)
        self.f_checks = ca.Function("checks", [self._p], [ca.vertcat(*[c.expr for c in self._checks])
                                                           if self._checks else ca.SX(0, 1)])
        gear = [e for m in self.meshes
                for e in (m.r_a, m.r_b, m.teeth, ca.SX(-1.0) if m.teeth_b is None else m.teeth_b)]
        self.f_gear = ca.Function("gear_data", [self._p], [ca.vertcat(*gear) if gear else ca.SX(0, 1)])
        self.f_loops = ca.Function("loop_ratio_mismatch", [self._p], [self._loop_expr])

    # -- public helpers
    def default_params(self) -> ParameterSet:
        """The default parameter set, checked with :meth:`check_params`."""
        p = ParameterSet(self.parameters)
        self.check_params(p)
        return p

    def params(self, values=None, /, **changes) -> ParameterSet:
        """A parameter set from the defaults, ``values`` and ``changes`` on top.

        ``values`` is a mapping name -> value (SI numbers or quantity
        strings) or a :class:`ParameterSet` of this model, checked as by
        :func:`mgtool.params.as_params` (unknown names, ranges, constraints,
        a set made for another model; a name no equation uses warns);
        ``changes`` are keyword values.  Checked with :meth:`check_params`.
        """
        if values is None:
            p = ParameterSet(self.parameters, changes)
        else:
            from .params import as_params
            p = as_params(self, values, **changes)
        self.check_params(p)
        return p

    def _param_vector(self, p: ParameterSet) -> np.ndarray:
        if not isinstance(p, ParameterSet):
            raise ParameterError(f"model {self.name!r}: parameters must be a ParameterSet "
                                 f"(model.params(...)), got {type(p).__name__}")
        v = np.asarray(p.vector(), float)
        if v.size != len(self.parameters) or list(p) != [s.name for s in self.parameters]:
            raise ParameterError(f"model {self.name!r}: the parameter set holds {sorted(p)}, "
                                 f"not this model's parameters; use model.params(...)")
        return v

    def check_params(self, p: ParameterSet) -> None:
        """Check the element values that depend on parameters.

        Literal values are checked when the model is built; this checks the
        others for the values in ``p``: inertias, stiffness, damping,
        backlash and the stiffness laws' arguments (e.g. ``1 < epsilon <
        2 - 2 ramp``), and the gear data of every mesh (whole tooth counts
        >= 1, base-radius ratio = tooth ratio, see :func:`gear_tooth_counts`).
        Called by :meth:`train_period`, :meth:`default_params`,
        :meth:`params` and the modal analysis.

        Raises
        ------
        ModelError
            Naming the element, the value and the allowed range.
        ParameterError
            ``p`` is not a parameter set of this model.
        """
        pv = self._param_vector(p)
        if self._checks:
            vals = np.array(self.f_checks(pv)).ravel()
            for c, v in zip(self._checks, vals):
                c.test(float(v), self.name)
        loops = np.array(fast(self.f_loops, self)(pv)).ravel()
        bad = np.flatnonzero(~(np.abs(loops) <= LOOP_RATIO_TOL))
        if bad.size:
            j = int(bad[np.argmax(np.abs(np.nan_to_num(loops[bad], nan=np.inf)))])
            a, b = self._loop_ends[j]
            g = self.ratios(p)
            raise ModelError(
                f"model {self.name!r}: the speed ratios around a closed loop disagree at "
                f"{self._loop_names[j]} ({a!r} to {b!r}): by the other path {b!r} turns at {g[b]:.12g} "
                f"times the reference speed, by this element at {g[b] * (1.0 - loops[j]):.12g} (relative "
                f"mismatch {loops[j]:.3g}); every path between two bodies must give the same ratio (tooth "
                f"counts / base radii), else the train cannot turn")
        self.tooth_counts(p)

    def tooth_counts(self, p: ParameterSet, check: bool = True) -> list[tuple]:
        """Tooth counts ``(z_a, z_b)`` of every mesh (ints), see :func:`gear_tooth_counts`.

        With ``check=False`` nothing is raised: the counts are the values as
        given (floats, ``z_b = teeth * r_b / r_a`` when not given)."""
        g = np.array(self.f_gear(self._param_vector(p))).ravel().reshape(-1, 4) if self.meshes else []
        out = []
        for m, (r_a, r_b, z_a, z_b) in zip(self.meshes, g):
            z_b = None if m.teeth_b is None else float(z_b)
            if check:
                out.append(gear_tooth_counts(m.name, float(r_a), float(r_b), float(z_a), z_b, self.name))
            else:
                out.append((float(z_a), float(z_a * r_b / r_a) if z_b is None else z_b))
        return out

    def tooth_ratios(self, p: ParameterSet) -> dict[str, Fraction]:
        """Kinematic ratio of every body from the tooth counts (exact
        ``Fraction``; 1 for the reference body): the counterpart of
        :meth:`ratios`, which follows the base radii."""
        z = self.tooth_counts(p)
        g = {self.builder.reference: Fraction(1)}
        edges = [(s.a, s.b, Fraction(1)) for s in self.shafts] + \
                [(m.a, m.b, Fraction(za, zb)) for m, (za, zb) in zip(self.meshes, z)]
        changed = True
        while changed:
            changed = False
            for a, bb, q in edges:
                if a in g and bb not in g:
                    g[bb] = g[a] * q; changed = True
                elif bb in g and a not in g:
                    g[a] = g[bb] / q; changed = True
        return g

    def train_period(self, p: ParameterSet, w_ref: float, section_mesh: int = 0,
                     check: bool = True) -> TrainPeriod:
        """The fundamental period of the whole train, exact from the tooth counts.

        Every mesh ``j`` makes ``q_j = z_j g_j`` tooth passes per revolution
        of the reference body (``z_j`` the teeth of its driving gear, ``g_j``
        that gear's kinematic ratio from the tooth counts, a fraction).  The
        motion of the train repeats after ``R`` reference revolutions, the
        least ``R`` for which every ``R q_j`` is whole (the least common
        multiple of the mesh periods, :func:`lcm_of_periods`).  Example:
        20:30 then 23:46 gives 30 cycles of mesh 1 = 23 cycles of mesh 2 =
        one revolution of the intermediate shaft.  A single mesh gives 1
        cycle.

        Parameters
        ----------
        p : ParameterSet
            Parameter values; checked first (:meth:`check_params`) unless
            ``check=False``.
        w_ref : float
            Reference speed (rad/s), nonzero (the operating speed).
        section_mesh : int
            Mesh whose tooth passes are the Poincare section (default the
            first, as :meth:`mgtool.simulate.Simulator.run` counts sections).
        check : bool
            ``False`` skips the checks: tooth counts that are not whole then
            give ``rational=False`` (one cycle of the section mesh).

        Returns
        -------
        TrainPeriod
            ``too_long`` (and a note with the numbers) when the fastest mesh
            makes more than :data:`LONG_TRAIN_CYCLES` cycles per period.

        Raises
        ------
        ModelError
            No mesh, bad gear data (with ``check``).
        ParameterError
            ``w_ref`` not a finite nonzero speed, ``section_mesh`` out of range.
        """
        if not self.meshes:
            raise ModelError(f"model {self.name!r} has no gear mesh: no train period")
        if not (isinstance(section_mesh, (int, np.integer)) and 0 <= section_mesh < len(self.meshes)):
            raise ParameterError(f"section_mesh = {section_mesh!r} must be a mesh index "
                                 f"0..{len(self.meshes) - 1} of model {self.name!r}")
        w_ref = float(w_ref)
        if not (math.isfinite(w_ref) and w_ref != 0):
            raise ParameterError(f"w_ref = {w_ref:g} rad/s must be a finite, nonzero speed")
        if check:
            self.check_params(p)
        names = [m.name for m in self.meshes]
        f = [abs(self.mesh_frequency(p, w_ref, j)) for j in range(len(self.meshes))]
        sec = names[section_mesh]
        try:
            z = self.tooth_counts(p)
        except ModelError:
            if check:
                raise
            z = None
        if z is None:
            z = self.tooth_counts(p, check=False)
            cyc = {n: f[j] / f[section_mesh] for j, n in enumerate(names)}
            r_rad = self.ratios(p)
            t_sec = 1.0 / f[section_mesh]
            revs = {b: abs(g * w_ref) * t_sec / (2 * math.pi) for b, g in r_rad.items()}
            note = f"tooth counts {z} are not whole numbers in tooth ratio: the train has no common period"
            return TrainPeriod(cyc, t_sec, section_mesh, 1, revs, rational=False, note=note)
        g = self.tooth_ratios(p)
        q = [Fraction(z[j][0]) * abs(g[m.a]) for j, m in enumerate(self.meshes)]
        R = lcm_of_periods(q)
        cycles = {n: int(R * q[j]) for j, n in enumerate(names)}
        n_sec = cycles[sec]
        seconds = n_sec / f[section_mesh]
        drift = max(abs(cycles[n] - seconds * f[j]) for j, n in enumerate(names))
        revs = {b: R * abs(gb) for b, gb in g.items()}
        fastest = max(names, key=lambda n: cycles[n])
        too_long = cycles[fastest] > LONG_TRAIN_CYCLES
        notes = []
        if too_long:
            notes.append(f"the train period is {cycles[fastest]} cycles of mesh {fastest!r} "
                         f"({seconds:.6g} s), more than {LONG_TRAIN_CYCLES} (on the command line "
                         f"--max-train-cycles {cycles[fastest]} runs it: each Newton map integrates one "
                         f"period)")
        if drift > 1e-9:
            notes.append(f"the base radii are in tooth ratio only to {drift:.3g} cycles per "
                         f"period: the motion is not exactly periodic over {seconds:.6g} s")
        return TrainPeriod(cycles, seconds, section_mesh, n_sec, revs, True, too_long,
                           float(drift), "; ".join(notes))

    def phase_table(self, p: ParameterSet):
        """Numeric tooth count and phases of every mesh: ``[(teeth, [(start,
        end, k_start, k_end), ...]), ...]`` (one compiled call, compiled once)."""
        f = self.__dict__.get("_phase_table_fn")
        if f is None:
            ex = []
            for m in self.meshes:
                ex.append(ca.SX(m.teeth))
                for ph in m.phases:
                    ex += [ca.SX(ph.start), ca.SX(ph.end), ca.SX(ph.k_start), ca.SX(ph.k_end)]
            f = self.__dict__["_phase_table_fn"] = ca.Function("phase_table", [self._p],
                                                               [ca.vertcat(*ex) if ex else ca.SX(0, 1)])
        v = fast(f, self)(p.vector()).ravel()
        out, i = [], 0
        for m in self.meshes:
            n = len(m.phases)
            out.append((v[i], v[i + 1:i + 1 + 4 * n].reshape(n, 4)))
            i += 1 + 4 * n
        return out

    def outputs_fn(self, names) -> ca.Function:
        """The compiled function of the named model outputs only (cached per
        tuple of names): reading one output costs that output, not all."""
        names = tuple(names)
        cache = self.__dict__.setdefault("_outputs_fns", {})
        f = cache.get(names)
        if f is None:
            f = cache[names] = self._fn(f"outputs_{len(cache)}",
                                        ca.vertcat(*[self.output_exprs[n] for n in names]))
        return f

    def outputs_at(self, names, t, X, p, D, w_ref) -> np.ndarray:
        """The named outputs at many states (columns of ``X``, modes ``D``
        one per column or one for all): rows in the order of ``names``.  One
        mapped call, the map compiled once per size class (4, 8, 16, ...)."""
        return self.eval_mapped(self.outputs_fn(names), t, X, p.vector(), D, w_ref)

    def mapped(self, fn: ca.Function, k: int) -> ca.Function:
        """``fn`` mapped over ``k`` points, built once per function and size."""
        cache = self.__dict__.setdefault("_maps", {})
        key = (fn.name(), id(fn), int(k))
        F = cache.get(key)
        if F is None:
            F = cache[key] = (fn, fn.map(int(k)))  # fn kept alive: its id stays its own
        return F[1]

    def eval_mapped(self, fn: ca.Function, t, X, *args) -> np.ndarray:
        """``fn(t, x, *args)`` at many points (times ``t``, columns of ``X``;
        an argument with one column per point is mapped along, any other is
        shared) in one call, the map built once per size class (4, 8, 16,
        ...): rows the outputs, one column per point (``c`` columns per
        point for an output of ``c`` columns, such as a Jacobian)."""
        t = np.atleast_1d(np.asarray(t, float))
        k = len(t)
        size = 4
        while size < k:
            size *= 2
        F = self.mapped(fn, size)
        X = np.asarray(X, float)
        args = [np.asarray(a, float) for a in args]
        if size > k:
            t = np.concatenate((t, np.full(size - k, t[-1])))
            X = np.column_stack([X, np.repeat(X[:, -1:], size - k, axis=1)])
            args = [np.column_stack([a, np.repeat(a[:, -1:], size - k, axis=1)])
                    if a.ndim == 2 and a.shape[1] == k else a for a in args]
        return fast(F, self)(t[None, :], X, *args)[:, :k * fn.size2_out(0)]

    def output_function(self, exprs: dict[str, ca.SX]) -> ca.Function:
        """Compile extra output expressions of the model's symbols."""
        return self._fn("extra", ca.vertcat(*exprs.values()))

    def value(self, expr, p: ParameterSet) -> float:
        """Numeric value of a parameter expression (e.g. a mesh's tooth number).

        The expression is compiled once (cached by identity: the model's own
        expressions live as long as the model), so a call costs ~10 us, not
        a symbolic substitution."""
        if isinstance(expr, (int, float, np.integer, np.floating)):
            return float(expr)
        if not isinstance(expr, ca.SX):
            return float(ca.evalf(ca.substitute(ca.SX(expr), self._p, ca.DM(p.vector()))))
        cache = self.__dict__.setdefault("_value_fns", {})
        hit = cache.get(id(expr))
        if hit is None or hit[0] is not expr:
            hit = cache[id(expr)] = (expr, ca.Function("value", [self._p], [ca.SX(expr)]))
        return float(fast(hit[1], self)(p.vector())[0, 0])

    def mesh_frequency(self, p: ParameterSet, w_ref: float, mesh: int = 0) -> float:
        """Tooth-pass frequency (Hz) of a mesh at reference speed ``w_ref``."""
        m = self.meshes[mesh]
        return self.value(m.teeth, p) * self.ratios(p)[m.a] * w_ref / (2 * np.pi)

    def ratios(self, p: ParameterSet) -> dict[str, float]:
        v = fast(self.f_ratio, self)(p.vector()).ravel()
        return {bd.name: float(v[i]) for i, bd in enumerate(self.bodies)}

    def inertias(self, p: ParameterSet) -> dict[str, float]:
        v = fast(self.f_inertia, self)(p.vector()).ravel()
        return {bd.name: float(v[i]) for i, bd in enumerate(self.bodies)}

    def mode_name(self, d) -> str:
        parts = []
        for j, m in enumerate(self.meshes):
            ph, ct = d[ND * j + 1], d[ND * j + 2]
            # (a state gone non-finite is named, not an IndexError of the error path)
            phase = m.phases[int(ph)].name if math.isfinite(ph) and 0 <= int(ph) < len(m.phases) else f"phase {ph}"
            contact = CONTACT_NAMES.get(int(ct), f"contact {ct}") if math.isfinite(ct) else f"contact {ct}"
            parts.append(f"{m.name}:{phase}/{contact}")
        return ",".join(parts) or "single-mode"

    def far_parameters(self, p: ParameterSet, factor: float = 1e6) -> str:
        """The parameters of ``p`` more than ``factor`` away from their
        defaults (for the message of a computation that overflowed), as
        ``"NAME = VALUE UNIT (default D)"``, or ``""``."""
        out = []
        for spec in self.parameters:
            v, d0 = p[spec.name], spec.default
            if d0 and v and not (abs(d0) / factor <= abs(v) <= abs(d0) * factor):
                out.append(f"{spec.name} = {v:g} {spec.unit} (default {d0:g})")
        return ", ".join(out)

    def active_guards(self, d):
        """Guards of mode ``d``: list of ``(index, direction, kinds, new_d)``.

        ``direction`` is +1 for a crossing from - to +, -1 for + to -."""
        act = []
        for j, m in enumerate(self.meshes):
            n_t, ph, ct = int(d[ND * j]), int(d[ND * j + 1]), int(d[ND * j + 2])
            nph = len(m.phases)
            nd = list(d)
            if ph + 1 < nph:
                nd[ND * j + 1] = ph + 1
            else:
                nd[ND * j], nd[ND * j + 1] = n_t + 1, 0
            act.append((4 * j, +1, self._phase_kind(m, ph, +1), nd))
            nd = list(d)
            if ph > 0:
                nd[ND * j + 1] = ph - 1
            else:
                nd[ND * j], nd[ND * j + 1] = n_t - 1, nph - 1
            act.append((4 * j + 1, -1, self._phase_kind(m, ph, -1), nd))
            def with_contact(c):
                e = list(d); e[ND * j + 2] = c; return e
            if ct == DRIVE:
                act.append((4 * j + 2, -1, f"{m.name}:separation", with_contact(SEPARATED)))
            elif ct == SEPARATED:
                act.append((4 * j + 2, +1, f"{m.name}:contact", with_contact(DRIVE)))
                act.append((4 * j + 3, -1, f"{m.name}:back_contact", with_contact(BACK)))
            else:
                act.append((4 * j + 3, +1, f"{m.name}:back_separation", with_contact(SEPARATED)))
        return act

    @staticmethod
    def _phase_kind(m, ph, direction):
        names = [p.name for p in m.phases]
        if direction > 0:
            nxt = names[(ph + 1) % len(names)]
            cur = names[ph]
        else:
            nxt = names[(ph - 1) % len(names)]
            cur = names[ph]
        if nxt.startswith("ramp"):
            return "ramp_start"
        if cur.startswith("ramp"):
            return "ramp_end"
        return f"{cur}->{nxt}"

    def initial_mode(self, x0, p: ParameterSet, t0=0.0, w_ref=0.0):
        """The discrete state consistent with the continuous state ``x0``."""
        d = np.zeros(max(self.nd, 1))
        for j, m in enumerate(self.meshes):
            d[ND * j + 2] = DRIVE
        if not self.meshes:
            return d
        # tooth and phase from the mesh position; contact from the flank guards
        table = self.phase_table(p)
        for _ in range(2):
            y = self.eval_outputs(t0, x0, p, d, w_ref, [f"{m.name}_position" for m in self.meshes])
            for j, m in enumerate(self.meshes):
                pos = y[f"{m.name}_position"]
                d[ND * j] += np.floor(pos)
                pos -= np.floor(pos)
                d[ND * j + 1] = int(np.searchsorted(table[j][1][:, 1], pos, side="right"))
                g = self.eval_guards(t0, x0, p, d, w_ref)[0]
                if g[4 * j + 2] > 0:
                    d[ND * j + 2] = DRIVE
                elif g[4 * j + 3] < 0:
                    d[ND * j + 2] = BACK
                else:
                    d[ND * j + 2] = SEPARATED
        return d

    def eval_outputs(self, t, x, p, d, w_ref, names=None) -> dict[str, float]:
        """The model outputs (all, or ``names``) at one state."""
        if names is not None:
            names = tuple(names)
            v = fast(self.outputs_fn(names), self)(t, x, p.vector(), d, w_ref).ravel()
            return dict(zip(names, v))
        v = fast(self.f_out, self)(t, x, p.vector(), d, w_ref).ravel()
        return dict(zip(self.output_names, v))

    def eval_guards(self, t, x, p, d, w_ref):
        v = fast(self.f_guard, self)(t, x, p.vector(), d, w_ref).ravel()
        ng = v.size // 2
        return v[:ng], v[ng:]
