"""Stability margins distinguishing the motion modes (Step 3 of TSPDR).

Reading of Sect. 3.2 implemented by default (:data:`TABLE2_READING`; the
reasoning and its check against Table 2 are in docs/margins.md):

* the reduced coordinate is CCCOI-RM with S = bodies on the driving side of
  the first mesh, A = the rest (Eq. 8 applied);
* ``K`` and ``L`` are the single-to-double and double-to-single alterations,
  logged at ``marker_position`` of the stiffness ramps (a model build option,
  default the mid-point);
* single-pair window: from an ``L`` to the next ``K``; the orbit decays around
  the single-pair focus O1.  ``C`` and ``A`` are the 1st and 2nd zeros of the
  reduced velocity from + to - (turning points in the right part) after ``L``;
* double-pair window: from ``K`` to the next ``L`` around O2; ``D`` and ``B``
  are the 2nd and 3rd maxima of the reduced velocity after ``K`` (the
  points where Table 2's margins put them; the text's "velocity zeros",
  mirroring A and C, is :data:`MIRROR_READING`);
* points 1-5: the first extrema of the reduced velocity inside the window,
  those on a stiffness ramp excluded; the energy ``E = v^2`` there is fitted
  by ``E0 exp(-decay (t - t1))`` (least squares on ``ln E``), residual
  reported;
* Eq. (9): ``eta_X = 1 - E_K/E_X = 1 - exp(-decay (t_K - t_X))`` (``L`` in
  place of ``K`` for B, D).  A point that falls after the alteration gives a
  negative value (``signed``); the fit-free lead time ``t_K - t_X`` has the
  same sign and root and is what the critical-value search follows;
* Eq. (10): when ``D`` falls after ``L`` (Fig. 8, P ahead of Q),
  ``eta_R = |v_R|`` (rad/s), the reduced velocity at the extremum after the
  first velocity zero Q following P; reported with ``uses_eta_R``.

Every point is an event located by the integrator (``Solution.events``),
never a grid sample.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import MgtoolError
from .loading import mesh_partition
from .reduce import cccoi_rm
from .simulate import OutputEvent, SolverOptions, steady_simulator, steady_state

V_ZERO, V_EXT = "v_zero", "v_extremum"


@dataclass(frozen=True)
class Point:
    """A located point of the reduced orbit."""
    name: str
    t: float
    delta: float  # rad
    velocity: float  # rad/s
    state: tuple = ()  # the model state there (rad, rad/s; Solution.state_names)

    def as_dict(self):
        return {"name": self.name, "t": self.t, "delta": self.delta, "velocity": self.velocity,
                "state": list(self.state)}


@dataclass(frozen=True)
class EnergyFit:
    """``E = E0 exp(-decay (t - t0))`` fitted to ``v^2`` at the extrema."""
    decay: float  # 1/s
    E0: float  # (rad/s)^2
    t0: float  # s
    points: tuple  # the extrema used (Point)
    residual: float  # rms of ln E residuals

    def energy(self, t):
        return self.E0 * np.exp(-self.decay * (np.asarray(t) - self.t0))

    def as_dict(self):
        return {"decay": self.decay, "E0": self.E0, "t0": self.t0, "rms_log_residual": self.residual,
                "points": [q.as_dict() for q in self.points]}


@dataclass(frozen=True)
class Margins:
    """Margins of Eqs. (9)-(10) with the located points they come from.

    ``eta`` maps ``A B C D`` to the margin (``nan`` where the point does not
    exist in the window); ``uses_eta_R`` says for which of them Eq. (10) was
    used instead of Eq. (9) (then the value is ``|v_R|`` in rad/s)."""
    eta: dict
    uses_eta_R: dict
    points: dict
    fits: dict
    notes: tuple = ()
    signed: dict = field(default_factory=dict)  # Eq. (9), negative past the alteration
    lead: dict = field(default_factory=dict)  # t_alteration - t_point (s), same sign as Eq. (9)

    def as_dict(self):
        return {"eta": self.eta, "eta_eq9_signed": self.signed, "lead_time": self.lead,
                "uses_eta_R": self.uses_eta_R,
                "points": {k: (v.as_dict() if v is not None else None) for k, v in self.points.items()},
                "fits": {k: (v.as_dict() if v is not None else None) for k, v in self.fits.items()},
                "notes": list(self.notes)}


#: The reading of Sect. 3.2 (see docs/margins.md): for each margin point,
#: ``(window, event, ordinal)``; window ``single`` runs from L to the next K
#: (alteration K), ``double`` from K to the next L (alteration L); event
#: ``zero-`` / ``zero+`` is a zero of the reduced velocity crossing from + to -
#: (right turning point) / - to + (left turning point), ``max`` / ``min`` a
#: velocity extremum; ordinal counts those events from the window's start.
MIRROR_READING = {"C": ("single", "zero-", 1), "A": ("single", "zero-", 2),
                  "D": ("double", "zero+", 1), "B": ("double", "zero+", 2)}
#: The default: A, C as in the text; B and D at the velocity maxima where
#: Table 2's eta_B, eta_D put them (docs/margins.md, "implied times": both
#: margins of a row imply the same decay rate only with this choice).
TABLE2_READING = {"C": ("single", "zero-", 1), "A": ("single", "zero-", 2),
                  "D": ("double", "max", 2), "B": ("double", "max", 3)}


@dataclass(frozen=True)
class TSPDR:
    """Configuration of the margin analysis (the reading of Sect. 3.2).

    ``points``: see :data:`MIRROR_READING` and :data:`TABLE2_READING` (default).  ``fit_skip_ramps`` drops velocity
    extrema on a stiffness ramp from the energy fit; ``max_fit_points`` keeps
    at most that many extrema, the first after the window start (Fig. 7 shows
    five).  ``eta_R_for``: points for which Eq. (10) replaces Eq. (9) when the
    point's zero comes after the alteration (the paper: D)."""
    points: dict = field(default_factory=lambda: dict(TABLE2_READING))
    fit_skip_ramps: bool = True
    max_fit_points: int = 5
    analyse_cycles: int = 2
    eta_R_for: tuple = ("D",)


def reduced_events():
    return (OutputEvent(V_ZERO, "reduced_velocity", 0),
            OutputEvent(V_EXT, "reduced_velocity", 0, extremum=True))


class MarginAnalysis:
    """Compiled once per model: steady state with the reduced outputs and the
    events the margins need; then :meth:`margins` for any parameter set."""

    def __init__(self, model, options: SolverOptions = SolverOptions(), config: TSPDR = TSPDR(),
                 partition=None):
        self.model = model
        self.options = options
        self.config = config
        self.S, self.A = partition or mesh_partition(model)
        self.reduced = cccoi_rm(model, self.S, self.A)
        self.f_red = model.output_function(self.reduced)
        self.sim = steady_simulator(model, options, reduced_events(), self.reduced)

    def steady(self, p, **kw):
        if kw.get("start") is not None:
            kw.setdefault("min_periods", 1)
        return steady_state(self.model, p, self.options, simulator=self.sim,
                            analyse_periods=self.config.analyse_cycles, **kw)

    def _point(self, name, e, sol):
        y = np.array(self.f_red(e.t, e.x, sol.params.vector(), self._d_at(sol, e.t), sol.w_ref)).ravel()
        return Point(name, e.t, float(y[0]), float(y[1]), tuple(float(v) for v in e.x))

    def orbit(self, ss, cycles: int = 1):
        """Reduced twist (rad) and velocity (rad/s) over ``cycles`` mesh
        cycles of a steady state from :meth:`steady`: ``(t, delta, v)``."""
        sol = ss.solution
        sel = sol.t <= sol.t[0] + ss.period * cycles + 1e-15
        Y = np.array(self.f_red.map(int(sel.sum()))(sol.t[sel][None, :], sol.x[sel].T,
                                                     sol.params.vector(), sol.d[sel].T, sol.w_ref))
        return sol.t[sel], Y[0], Y[1]

    @staticmethod
    def _d_at(sol, t):
        i = min(np.searchsorted(sol.t, t), len(sol.t) - 1)
        return sol.d[i]

    def margins(self, p, ss=None) -> tuple[Margins, object]:
        ss = ss or self.steady(p)
        sol = ss.solution
        ev = sol.events
        notes = []
        Ks = [e for e in ev if e.kind == "K"]
        Ls = [e for e in ev if e.kind == "L"]
        if not Ks or not Ls:
            raise MgtoolError("no K/L alteration in the analysed cycles (is the mesh turning?)")
        ramps = self._ramp_intervals(ev)
        eta, uses_R, points, fits = {}, {}, {}, {}
        signed = {}  # Eq. (9) even past the alteration (negative there)
        lead = {}  # t_alteration - t_point (s): the sign of Eq. (9), fit-free
        # window starts and their alterations, taken from the first full
        # single-pair window (L -> K) and double-pair window (K -> L)
        L0 = Ls[0]
        K0 = Ks[0]
        windows = {
            "single": (L0, next((e for e in Ks if e.t > L0.t), None), next((e for e in Ls if e.t > L0.t), None)),
            "double": (K0, next((e for e in Ls if e.t > K0.t), None), next((e for e in Ks if e.t > K0.t), None)),
        }
        kinds = {"zero-": (V_ZERO, -1), "zero+": (V_ZERO, +1), "max": (V_EXT, -1), "min": (V_EXT, +1)}
        for label, (start, alt, nxt) in windows.items():
            if alt is None:
                fits[label] = None
                notes.append(f"{label}-pair window has no closing alteration in the analysed cycles")
                continue
            exts = [e for e in ev if e.kind == V_EXT and start.t < e.t < alt.t]
            if self.config.fit_skip_ramps:
                off_ramp = [e for e in exts if not any(a <= e.t <= b for a, b in ramps)]
                if len(off_ramp) >= 2:
                    exts = off_ramp
                else:
                    notes.append(f"{label}-pair window: fewer than 2 velocity extrema off the ramps; "
                                 f"the energy fit uses the ramp extrema too")
            exts = exts[: self.config.max_fit_points]
            fits[label] = self._fit([self._point(str(i + 1), e, sol) for i, e in enumerate(exts)])
            points["K" if label == "single" else "L"] = self._point(alt.kind, alt, sol)
        for nm, (label, kind, ordinal) in self.config.points.items():
            start, alt, nxt = windows[label]
            fit = fits.get(label)
            uses_R[nm] = False
            points[nm] = None
            eta[nm] = signed[nm] = lead[nm] = math.nan
            if alt is None:
                continue
            t_end = nxt.t if nxt is not None else sol.t[-1]
            ek, ed = kinds[kind]
            cands = [e for e in ev if e.kind == ek and e.direction == ed and start.t < e.t < t_end]
            if len(cands) < ordinal:
                notes.append(f"{nm}: no {ordinal}. {kind} of the reduced velocity in the {label}-pair window")
                continue
            z = cands[ordinal - 1]
            points[nm] = self._point(nm, z, sol)
            lead[nm] = alt.t - z.t
            if fit is not None:
                signed[nm] = float(1.0 - math.exp(-fit.decay * (alt.t - z.t)))
                eta[nm] = signed[nm]
            if z.t > alt.t and nm in self.config.eta_R_for:
                # Eq. (10), Fig. 8: the alteration P precedes the point; R is the
                # velocity extremum after the first zero Q that follows P
                Q = next((e for e in ev if e.kind == V_ZERO and e.t > alt.t), None)
                R = next((e for e in ev if e.kind == V_EXT and Q is not None and e.t > Q.t), None)
                if R is not None:
                    pr = self._point("R", R, sol)
                    points["R"] = pr
                    eta[nm] = abs(pr.velocity)
                    uses_R[nm] = True
                    notes.append(f"{nm}: alteration {alt.kind} precedes the point; "
                                 f"eta_R = |v_R| (Eq. 10) used, in rad/s")
        return Margins(eta, uses_R, points, fits, tuple(notes), signed, lead), ss

    @staticmethod
    def _ramp_intervals(ev):
        out, start = [], None
        for e in ev:
            if e.kind == "ramp_start":
                start = e.t
            elif e.kind == "ramp_end" and start is not None:
                out.append((start, e.t)); start = None
        return out

    @staticmethod
    def _fit(pts):
        pts = [q for q in pts if q.velocity != 0]
        if len(pts) < 2:
            return None
        t = np.array([q.t for q in pts]); E = np.array([q.velocity ** 2 for q in pts])
        t0 = t[0]
        A = np.column_stack([np.ones_like(t), t - t0])
        coef, *_ = np.linalg.lstsq(A, np.log(E), rcond=None)
        res = np.log(E) - A @ coef
        return EnergyFit(float(-coef[1]), float(math.exp(coef[0])), float(t0), tuple(pts),
                         float(np.sqrt(np.mean(res ** 2))))
