"""Figures of a response curve: the curve itself (the up and the down sweep
in two colours, the continued branch solid where stable and dashed where
unstable, the jumps as arrows at the located folds, the separation and
back-side impact regions shaded, the parameter axis with the mesh
frequency and the speed beside it) and the run-up waterfall (the mesh
force's line spectrum in orders against the parameter)."""
from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError
from ..util.atomic import save_figure

COLOURS = {"up": "tab:blue", "down": "tab:red"}


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _regions(pts, mesh):
    """Stretches ``(lo, hi, contact)`` of a sweep where the mesh leaves
    contact (each point's half-spacing either side)."""
    pts = sorted((q for q in pts if q.status == "ok"), key=lambda q: q.value)
    out = []
    for i, q in enumerate(pts):
        c = q.meshes.get(mesh, {}).get("contact", "no_impact")
        if c == "no_impact":
            continue
        left = 0.5 * (q.value + pts[i - 1].value) if i > 0 else q.value
        right = 0.5 * (q.value + pts[i + 1].value) if i + 1 < len(pts) else q.value
        if out and out[-1][2] == c and abs(out[-1][1] - left) < 1e-12 * max(1.0, abs(left)):
            out[-1] = (out[-1][0], right, c)
        else:
            out.append((left, right, c))
    return out


def _interp(v, x, y):
    """``y(v)`` interpolated on the increasing ``x``, extended linearly past
    its ends by the end intervals' slopes (the axes' margins lie outside the
    points: clamped there, the top axes' ticks would pile up at the ends)."""
    v = np.asarray(v, float)
    out = np.interp(v, x, y)
    lo, hi = v < x[0], v > x[-1]
    out = np.where(lo, y[0] + (v - x[0]) * (y[1] - y[0]) / (x[1] - x[0]), out)
    return np.where(hi, y[-1] + (v - x[-1]) * (y[-1] - y[-2]) / (x[-1] - x[-2]), out)


def _frequency_axes(ax, curve):
    """Top axes: mesh frequency (Hz) and speed (rpm), where they change
    monotonically with the parameter (interpolated between the points)."""
    pts = sorted((q for q in curve.up + curve.down if q.status == "ok" and math.isfinite(q.mesh_frequency)),
                 key=lambda q: q.value)
    if len(pts) < 2:
        return False
    x = np.array([q.value for q in pts])
    f = np.array([q.mesh_frequency for q in pts])
    r = np.array([q.speed_rpm for q in pts])
    x, idx = np.unique(x, return_index=True)
    f, r = f[idx], r[idx]
    if len(x) < 2 or not (np.all(np.diff(f) > 0) and np.all(np.diff(r) > 0)):
        return False
    top = ax.secondary_xaxis("top", functions=(lambda v: _interp(v, x, f), lambda v: _interp(v, f, x)))
    top.set_xlabel("mesh frequency [Hz]")
    rpm = ax.secondary_xaxis(1.16, functions=(lambda v: _interp(v, x, r), lambda v: _interp(v, r, x)))
    rpm.set_xlabel("speed of the driving gear [rpm]")
    return True


def plot_response(curve, path, quantity: str = "dynamic_factor", mesh: str | None = None) -> None:
    """The response curve of ``quantity`` (module docstring) to ``path``."""
    from .response_point import QUANTITIES
    if quantity not in QUANTITIES:
        raise ParameterError(f"quantity {quantity!r} unknown; allowed: {', '.join(QUANTITIES)}")
    mesh = mesh or curve.mesh
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 5.2))
    for kind, colour, text in (("single_sided", "0.88", "tooth separation (a sweep)"),
                               ("double_sided", "0.7", "back-side impact (a sweep)")):
        spans = sorted((lo, hi) for label in ("up", "down") for lo, hi, c in _regions(getattr(curve, label), mesh)
                       if c == kind or (kind == "single_sided" and c == "double_sided"))
        merged = []
        for lo, hi in spans:  # the union over both sweeps
            if merged and lo <= merged[-1][1]:
                merged[-1][1] = max(merged[-1][1], hi)
            else:
                merged.append([lo, hi])
        for k, (lo, hi) in enumerate(merged):
            ax.axvspan(lo, hi, color=colour, lw=0, zorder=0, label=text if k == 0 else None)
    for label in ("up", "down"):
        pts = getattr(curve, label)
        if not pts:
            continue
        per = [q for q in pts if q.status == "ok" and q.periodic and q.period_multiple == 1]
        x = np.array([q.value for q in per])
        y = np.array([q.quantity(quantity, mesh) for q in per])
        ax.plot(x, y, "o", ms=3.5, color=COLOURS[label], label=f"{label} sweep", zorder=3,
                mfc=COLOURS[label] if label == "up" else "none")
        other = [q for q in pts if q.status == "ok" and not (q.periodic and q.period_multiple == 1)]
        for q in other:  # period-k and non-periodic motion: its sections as points
            s = q.sections.get(mesh, {}).get(quantity if quantity in ("dynamic_factor", "dte_pp") else "dte_pp")
            if s is not None and quantity in ("dynamic_factor", "dte_pp"):
                ax.plot(np.full(len(s), q.value), s, ".", ms=2, color=COLOURS[label], zorder=3)
            else:
                ax.plot(q.value, q.quantity(quantity, mesh), "s", ms=3, color=COLOURS[label], zorder=3)
    labelled = set()
    for br in curve.branches:  # runs of equal stability as one line each (dashes across the points)
        pts = [q for q in br["points"] if q.floquet]
        runs = []
        for q in pts:
            st = q.floquet["max_modulus"] < 1.0
            if runs and runs[-1][0] == st:
                runs[-1][1].append(q)
            else:
                if runs:
                    runs[-1][1].append(q)  # the runs meet at the point where stability changes
                runs.append((st, [q]))
        for st, run in runs:
            lab = "continued, stable" if st else "continued, unstable"
            ax.plot([q.value for q in run], [q.quantity(quantity, mesh) for q in run], "-" if st else "--",
                    color="k", lw=1.0, zorder=2, label=None if lab in labelled else lab)
            labelled.add(lab)
    for label in ("up", "down"):  # jumps: arrows at the located folds
        from .response import find_jumps
        pts = getattr(curve, label)
        for i, j in find_jumps(pts, "dynamic_factor", curve.mesh):
            a, b = pts[i], pts[j]
            lo, hi = sorted((a.value, b.value))
            fx = [f["value"] for f in curve.folds if lo <= f["value"] <= hi]
            x0 = fx[0] if fx else 0.5 * (lo + hi)
            ax.annotate("", xy=(x0, b.quantity(quantity, mesh)), xytext=(x0, a.quantity(quantity, mesh)),
                        arrowprops=dict(arrowstyle="->", color=COLOURS[label], lw=1.5), zorder=4)
    if curve.folds:
        ax.plot([f["value"] for f in curve.folds],
                [f["quantities"].get(quantity, math.nan) for f in curve.folds], "kx", ms=8, label="fold", zorder=5)
    ax.set_xlabel(f"{curve.param} [{curve.unit}]")
    unit = QUANTITIES[quantity][0]
    ax.set_ylabel(f"{quantity} [{unit}]" + (f", mesh '{mesh}'" if len(curve.mesh_names) > 1 else ""))
    ax.set_xlim(curve.lo, curve.hi)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    axes = _frequency_axes(ax, curve)
    fig.suptitle(f"{curve.model_name}: {quantity} over {curve.param}" + (
        "" if axes else " (mesh frequency not monotone in the parameter: no frequency axis)"), fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, dpi=130)
    plt.close(fig)


def plot_waterfall(curve, path, sweep: str | None = None) -> None:
    """The first mesh's line spectrum (orders 0.5 .. 8 of the mesh angle) at
    every point of a sweep (default the up sweep), in dB re 1 N."""
    sweep = sweep or ("up" if curve.up else "down")
    pts = sorted((q for q in getattr(curve, sweep) if q.status == "ok" and q.orders is not None),
                 key=lambda q: q.value)
    if not pts:
        raise ParameterError(f"the {sweep} sweep has no converged point: no waterfall")
    from .response_point import ORDERS
    plt = _pyplot()
    orders = 0.5 * np.arange(1, 2 * ORDERS + 1)
    fig, ax = plt.subplots(figsize=(8, 4.8))
    A = np.array([q.orders for q in pts])
    top = max(float(A.max()), 1e-300)
    x = np.array([q.value for q in pts])
    for k, o in enumerate(orders):
        a = A[:, k]
        db = 20 * np.log10(np.maximum(a, top * 1e-6))
        sc = ax.scatter(x, np.full(len(x), o), c=db, s=4 + 60 * (a / top) ** 0.5, cmap="viridis",
                        vmin=20 * math.log10(top) - 80, vmax=20 * math.log10(top))
    fig.colorbar(sc, ax=ax, label="mesh force amplitude [dB re 1 N]")
    ax.set_xlabel(f"{curve.param} [{curve.unit}]")
    ax.set_ylabel("order of the mesh frequency")
    ax.set_yticks(orders[1::2])
    ax.set_title(f"{curve.model_name}: mesh force spectrum over the {sweep} sweep, mesh '{curve.mesh_names[0]}'",
                 fontsize=10)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path, dpi=130)
    plt.close(fig)
