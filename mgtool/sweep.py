"""Parameter studies at scale: grids, Monte-Carlo samples, resumable runs.

A *study* evaluates a list of parameter points (a Cartesian grid of axes, a
CSV of points, or a Latin-hypercube / random sample) with some of the
quantities ``steady``, ``margins``, ``spectrum`` and ``floquet``, and
collects them in one labelled, self-describing dataset (xarray, written as
netCDF-4 through h5netcdf): one coordinate per axis (with its unit), one
variable per quantity (with its unit), a per-point ``status`` and
``error``, and the base parameter set, model, compute list and mgtool
version in the attributes.

Nothing is lost.  Every finished point is written at once to its own small
JSON file in ``<out>.parts/`` (temporary file in the same directory, then
:func:`os.replace`, so a killed process leaves either the whole record or
none).  Rerunning the same study reads those records, computes only the
missing points and assembles the dataset again (also written atomically).
A point that fails records its error; the study goes on.

Execution.  Points run on local processes (:class:`concurrent.futures.
ProcessPoolExecutor`, one model build and one :class:`~mgtool.margins.
MarginAnalysis` per worker, built in the initializer) or on a Dask
distributed cluster (``executor="dask://HOST:PORT"``, ``"tcp://..."`` or a
scheduler file); there the same per-worker cache is built on first use.
Warm starts.  A task is a run of up to ``WARM_RUN`` neighbouring points of a
grid line (the last axis); each point's Newton steady state starts from the
one before it (its section state and Newton Jacobian, stored in the point's
record), the first of a block from the static equilibrium.  Which points form
a block is fixed by the study, never by the execution order or the executor,
and a resumed block starts from the stored record of its predecessor exactly
as the uninterrupted run did; CVODES runs single-threaded.  So a point's
values are bit-for-bit the same whichever process computes it, in whatever
order, after however many interruptions (tests/test_sweep.py); against a
cold start they differ only within the steady-state tolerance.

The xarray/h5netcdf/dask imports are deferred: ``pip install mgtool[sweep]``.
"""
from __future__ import annotations

import csv
import hashlib
import importlib
import importlib.util
import json
import math
import os
import signal
import sys
import tempfile
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from .errors import Interrupted, MgtoolError, ParameterError, SearchError
from .simulate import SolverOptions

COMPUTE = ("steady", "margins", "spectrum", "floquet")
FORMAT = "mgtool-sweep/1"

# quantity -> (unit, long name); flags are 0/1 (NaN where not computed)
STEADY_VARS = {
    "mesh_force_min": ("N", "minimum mesh force over the analysed cycles"),
    "mesh_force_max": ("N", "maximum mesh force over the analysed cycles"),
    "mesh_force_mean": ("N", "time mean of the mesh force"),
    "mesh_force_rms": ("N", "rms of the mesh force"),
    "separation": ("1", "tooth separation in the analysed cycles (flag 0/1)"),
    "periodic": ("1", "steady state found mesh-periodic (flag 0/1)"),
    "period": ("s", "period of one mesh cycle of the steady motion"),
    "period_multiple": ("1", "motion repeats after this many mesh cycles"),
    "section_mismatch": ("1", "scaled Poincare-section mismatch reached"),
}
MARGIN_VARS = {  # formatted with the margin name
    "eta_{}": ("1; rad/s where uses_eta_R_{}", "TSPDR margin of point {} (Eq. 9, or Eq. 10 |v_R|)"),
    "eta9_{}": ("1", "Eq. (9) margin of point {} continued past the alteration (negative there)"),
    "lead_{}": ("s", "lead time t_alteration - t_point of point {} (sign of Eq. 9)"),
    "uses_eta_R_{}": ("1", "margin {} given by Eq. (10) (flag 0/1)"),
}
ORBIT_VARS = {
    "intersections_right": ("1", "self-intersections of the reduced orbit, right (single-pair) part"),
    "intersections_left": ("1", "self-intersections of the reduced orbit, left (double-pair) part"),
}
SPECTRUM_VARS = {
    "dominant_harmonic": ("1", "order n of the largest harmonic n f_mesh of the mesh force"),
    "dominant_share": ("1", "share of the fluctuation energy in the dominant harmonic"),
    "band_share": ("1", "share of the fluctuation energy in harmonics n-1 .. n+1"),
    "subharmonic_share": ("1", "share of the fluctuation energy off the mesh harmonics"),
}
FLOQUET_VARS = {
    "floquet_max_modulus": ("1", "largest modulus of the Floquet multipliers"),
    "floquet_stable": ("1", "all multipliers inside the unit circle (flag 0/1)"),
}
STRING_VARS = {
    "status": "ok, failed or pending",
    "error": "error message of a failed point ('' otherwise)",
    "motion_mode": "motion mode from the intersection counts, 'R<right>L<left>'",
    "spectrum_kind": "concentrated, around, spread or constant (mgtool.spectrum.classify)",
}


# ------------------------------------------------------------------ axes and points
@dataclass(frozen=True)
class Axis:
    """One grid axis: a parameter and its values (SI)."""
    name: str
    values: tuple
    spec: str = ""


def _floats(text: str, what: str) -> list[float]:
    out = []
    for tok in text.split(","):
        tok = tok.strip()
        if not tok:
            raise ParameterError(f"{what}: empty value in {text!r}")
        try:
            out.append(float(tok))
        except ValueError:
            raise ParameterError(f"{what}: {tok!r} is not a number") from None
    return out


def parse_axis(text: str) -> Axis:
    """An axis from ``NAME=SPEC``.

    ``SPEC`` is a list ``v1,v2,...``, ``lin:A:B:N`` (``N`` equally spaced
    values from ``A`` to ``B``) or ``geom:A:B:N`` (geometric, ``A, B > 0``).
    Values are SI; they must be distinct.  Raises :class:`ParameterError`.
    """
    name, sep, spec = text.partition("=")
    name, spec = name.strip(), spec.strip()
    if not sep or not name:
        raise ParameterError(f"--grid expects NAME=SPEC (SPEC: v1,v2,... | lin:A:B:N | geom:A:B:N), got {text!r}")
    if not spec:
        raise ParameterError(f"--grid {text!r}: the axis of {name!r} is empty")
    kind = spec.split(":", 1)[0]
    if kind in ("lin", "geom"):
        parts = spec.split(":")
        if len(parts) != 4:
            raise ParameterError(f"--grid {text!r}: {kind} expects {kind}:A:B:N")
        a, b = _floats(parts[1], f"--grid {name}")[0], _floats(parts[2], f"--grid {name}")[0]
        try:
            n = int(parts[3])
        except ValueError:
            raise ParameterError(f"--grid {text!r}: N = {parts[3]!r} is not a whole number") from None
        if n < 1 or (n == 1 and a != b) or (n > 1 and a == b):
            raise ParameterError(f"--grid {text!r}: need N >= 2 points and A != B (or N = 1 and A = B)")
        if kind == "geom" and not (a > 0 and b > 0):
            raise ParameterError(f"--grid {text!r}: a geometric range needs A > 0 and B > 0")
        vals = np.geomspace(a, b, n) if kind == "geom" else np.linspace(a, b, n)
        if n > 1:  # exact end points (geomspace is off in the last digit)
            vals[0], vals[-1] = a, b
        values = [float(v) for v in vals]
    else:
        values = _floats(spec, f"--grid {name}")
    if not all(math.isfinite(v) for v in values):
        raise ParameterError(f"--grid {text!r}: values must be finite")
    if len(set(values)) != len(values):
        raise ParameterError(f"--grid {text!r}: repeated values on the axis of {name!r}")
    return Axis(name, tuple(values), text)


def read_points(path: str | Path) -> tuple[tuple[str, ...], list[tuple[float, ...]]]:
    """Points from a CSV file: a header of parameter names, one point per row (SI)."""
    path = Path(path)
    try:
        rows = list(csv.reader(path.read_text().splitlines()))
    except FileNotFoundError:
        raise ParameterError(f"points file {path} does not exist") from None
    rows = [r for r in rows if r and not r[0].lstrip().startswith("#")]
    if len(rows) < 2:
        raise ParameterError(f"points file {path}: needs a header of parameter names and at least one row")
    names = tuple(h.strip() for h in rows[0])
    if len(set(names)) != len(names) or not all(names):
        raise ParameterError(f"points file {path}: header {rows[0]} has empty or repeated names")
    pts = []
    for i, r in enumerate(rows[1:], 2):
        if len(r) != len(names):
            raise ParameterError(f"points file {path}, line {i}: {len(r)} values for {len(names)} columns")
        pts.append(tuple(_floats(",".join(r), f"points file {path}, line {i}")))
    return names, pts


def sample_points(ranges: dict, n: int, method: str = "lhs", seed: int = 0):
    """Monte-Carlo points: ``ranges`` maps a name to ``(lo, hi, log)``.

    ``method`` ``"lhs"`` (Latin hypercube, :class:`scipy.stats.qmc.
    LatinHypercube`) or ``"random"`` (independent uniform draws); ``log``
    draws uniformly in ``ln`` of the value.  Reproducible from ``seed``.
    """
    if method not in ("lhs", "random"):
        raise ParameterError(f"sampling method {method!r} unknown; use lhs or random")
    if not ranges:
        raise ParameterError("sampling needs at least one --vary NAME=LO:HI range")
    if int(n) != n or n < 1:
        raise ParameterError(f"sample size {n} must be a whole number >= 1")
    d = len(ranges)
    if method == "lhs":
        from scipy.stats import qmc
        u = qmc.LatinHypercube(d=d, seed=np.random.default_rng(seed)).random(int(n))
    else:
        u = np.random.default_rng(seed).random((int(n), d))
    cols = []
    for j, (name, (lo, hi, log)) in enumerate(ranges.items()):
        if log:
            cols.append(np.exp(np.log(lo) + u[:, j] * (np.log(hi) - np.log(lo))))
        else:
            cols.append(lo + u[:, j] * (hi - lo))
    names = tuple(ranges)
    return names, [tuple(float(c[i]) for c in cols) for i in range(int(n))]


def parse_range(text: str) -> tuple[str, tuple[float, float, bool]]:
    """``NAME=LO:HI`` or ``NAME=geom:LO:HI`` (log-uniform) for sampling."""
    name, sep, spec = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise ParameterError(f"--vary expects NAME=LO:HI or NAME=geom:LO:HI, got {text!r}")
    parts = spec.split(":")
    log = parts[0] == "geom"
    if log:
        parts = parts[1:]
    if len(parts) != 2:
        raise ParameterError(f"--vary {text!r}: expects LO:HI")
    lo, hi = (_floats(x, f"--vary {name}")[0] for x in parts)
    if not lo < hi:
        raise ParameterError(f"--vary {text!r}: the range is empty; give LO < HI")
    if log and lo <= 0:
        raise ParameterError(f"--vary {text!r}: a log-uniform range needs LO > 0")
    return name, (lo, hi, log)


# ------------------------------------------------------------------ the study
@dataclass(frozen=True)
class Study:
    """Everything that defines a study (and its fingerprint).

    Either ``axes`` (a Cartesian grid, dimensions in that order) or
    ``names`` + ``points`` (a list of points, dimension ``point``).
    ``base``: parameter overrides applied before the point's values (SI).
    """
    model: str = "paper_4dof"
    base: dict = field(default_factory=dict)
    axes: tuple = ()
    names: tuple = ()
    points: tuple = ()
    compute: tuple = ("steady",)
    options: SolverOptions = SolverOptions()
    tol: float = 1e-7
    sampling: dict = field(default_factory=dict)

    @property
    def is_grid(self) -> bool:
        return bool(self.axes)

    @property
    def varied(self) -> tuple:
        return tuple(a.name for a in self.axes) if self.is_grid else tuple(self.names)

    @property
    def shape(self) -> tuple:
        return tuple(len(a.values) for a in self.axes) if self.is_grid else (len(self.points),)

    def point_values(self) -> list[tuple]:
        """All points in C order of the grid (or the list order)."""
        if not self.is_grid:
            return [tuple(p) for p in self.points]
        mesh = np.meshgrid(*[np.array(a.values) for a in self.axes], indexing="ij")
        flat = [m.ravel() for m in mesh]
        return [tuple(float(f[i]) for f in flat) for i in range(flat[0].size)]

    def fingerprint(self) -> str:
        d = {"model": self.model, "base": sorted(self.base.items()), "varied": self.varied,
             "points": self.point_values(), "compute": sorted(self.compute),
             "options": asdict(self.options), "tol": self.tol}
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


def validate(study: Study):
    """Check a study before any work; returns ``(model, base ParameterSet)``.

    Raises :class:`ParameterError` for an unknown model parameter or
    quantity, an empty grid, a value outside a parameter's range, a
    repeated axis, or ``floquet`` without :mod:`mgtool.periodic`.
    """
    from .loading import load_model
    model = load_model(study.model)
    p0 = model.default_params().replace(**study.base)
    bad = [c for c in study.compute if c not in COMPUTE]
    if bad or not study.compute:
        raise ParameterError(f"--compute {','.join(study.compute) or '(empty)'}: unknown quantity "
                             f"{', '.join(bad) or '(none given)'}; choose from {', '.join(COMPUTE)}")
    if "floquet" in study.compute:
        _floquet_function()
    if study.is_grid == bool(study.names or study.points):
        raise ParameterError("give either grid axes (--grid) or a list of points (--points / --sample), "
                             "not both and not neither")
    varied = study.varied
    if len(set(varied)) != len(varied):
        raise ParameterError(f"parameter(s) varied twice: {sorted({v for v in varied if varied.count(v) > 1})}")
    for name in varied:
        if name not in p0:
            raise ParameterError(f"unknown parameter {name!r} of model {model.name}; "
                                 f"parameters: {', '.join(p0)}")
    if study.is_grid:
        for a in study.axes:
            if not a.values:
                raise ParameterError(f"the axis of {a.name!r} is empty")
            for v in a.values:
                p0.specs[a.name].check(v)
    else:
        if not study.points:
            raise ParameterError("the list of points is empty")
        for pt in study.points:
            p0.replace(**dict(zip(study.names, pt)))
    return model, p0


def _floquet_function():
    """The Floquet machinery of :mod:`mgtool.periodic` (issue 5), if present."""
    if importlib.util.find_spec("mgtool.periodic") is None:
        raise ParameterError("--compute floquet needs mgtool.periodic (Floquet multipliers, issue 5), "
                             "which this mgtool does not have; drop floquet from --compute")
    mod = importlib.import_module("mgtool.periodic")
    if not hasattr(mod, "PeriodicSolver"):
        raise ParameterError("--compute floquet: mgtool.periodic has no PeriodicSolver(model, options) "
                             "with shoot(p, k=, start=) -> orbit.floquet; drop floquet from --compute")
    return mod.PeriodicSolver


# ------------------------------------------------------------------ one point (worker side)
_CACHE: dict = {}
_LOCK = threading.Lock()


def _analysis(model_spec: str, options: SolverOptions):
    """The model and its MarginAnalysis, built once per worker (thread)."""
    key = (model_spec, options, threading.get_ident())
    with _LOCK:
        hit = _CACHE.get(key)
    if hit is None:
        from .loading import load_model
        from .margins import MarginAnalysis
        model = load_model(model_spec)
        hit = (model, MarginAnalysis(model, options))
        with _LOCK:
            _CACHE[key] = hit
            _CACHE["builds"] = _CACHE.get("builds", 0) + 1
    return hit


def _periodic_solver(model_spec: str, options: SolverOptions):
    """A PeriodicSolver (mgtool.periodic), built once per worker (thread)."""
    key = ("floquet", model_spec, options, threading.get_ident())
    with _LOCK:
        hit = _CACHE.get(key)
    if hit is None:
        model, _ = _analysis(model_spec, options)
        hit = _floquet_function()(model, options)
        with _LOCK:
            _CACHE[key] = hit
    return hit


def _trace(index: int):
    path = os.environ.get("MGTOOL_SWEEP_TRACE")
    if path:  # one short O_APPEND write per point: a line is never torn
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, f"{index} {os.getpid()}\n".encode())
        finally:
            os.close(fd)


def compute_point(model_spec: str, options: SolverOptions, tol: float, base: dict, names: Sequence[str],
                  values: Sequence[float], compute: Sequence[str], index: int = -1,
                  warm: dict | None = None) -> dict:
    """Evaluate one point; never raises for a computation that fails.

    Returns a record ``{"index", "status", "error", "wall_time", "values":
    {quantity: float}, "strings": {quantity: str}, "warm": ...}`` (SI units,
    see the ``*_VARS`` tables).  ``warm`` (a neighbour's record's ``"warm"``:
    its section state and Newton Jacobian) starts the steady state from the
    neighbour's orbit; the record's own ``"warm"`` is that of this point.
    With the environment variable
    ``MGTOOL_SWEEP_TRACE`` set to a file, a line ``index pid`` is appended
    when the computation starts (the tests count recomputations with it).
    """
    t0 = time.perf_counter()
    _trace(index)
    vals, strs = {}, {}
    try:
        model, an = _analysis(model_spec, options)
        p = model.default_params().replace(**dict(base)).replace(**dict(zip(names, values)))
        ss = an.steady(p, tol=tol, start=_warm_state(warm))
        warm = _warm_record(ss)
        if "steady" in compute:
            s = ss.summary(model.meshes[0].name)
            vals.update(mesh_force_min=s["min"], mesh_force_max=s["max"], mesh_force_mean=s["mean"],
                        mesh_force_rms=s["rms"], separation=float(s["separation"]),
                        periodic=float(ss.periodic), period=float(ss.period),
                        period_multiple=float(ss.k_periodic), section_mismatch=float(ss.mismatch))
        if "margins" in compute:
            vals.update(_margins(an, p, ss, strs))
        if "spectrum" in compute:
            from .spectrum import classify, mesh_force_spectrum
            c = classify(mesh_force_spectrum(model, ss))
            vals.update(dominant_harmonic=float(c["dominant"]) if c["dominant"] is not None else math.nan,
                        dominant_share=c["dominant_share"], band_share=c["band_share"],
                        subharmonic_share=c["subharmonic_share"])
            strs["spectrum_kind"] = c["kind"]
        if "floquet" in compute:
            # shooting from the steady orbit's section state, period as found
            orb = _periodic_solver(model_spec, options).shoot(p, k=ss.k_periodic, start=ss.section_state())
            vals.update(floquet_max_modulus=float(orb.floquet.max_modulus),
                        floquet_stable=float(bool(orb.floquet.stable)))
        status, err = "ok", ""
    except Exception as e:  # noqa: BLE001 - any failure is recorded, the study goes on
        status, err, warm = "failed", f"{type(e).__name__}: {e}", None
    return {"index": int(index), "status": status, "error": err, "values": vals, "strings": strs,
            "wall_time": time.perf_counter() - t0, "warm": warm}


#: points of a grid line computed in a row by one task, each warm-started
#: from the one before it (its section state and Newton Jacobian)
WARM_RUN = 8


def _warm_record(ss) -> dict | None:
    """The warm start a steady state offers its neighbour, as plain JSON
    (floats round-trip exactly), or None when not finite."""
    s = ss.section_state()
    rec = {"twist": s.twist.tolist(), "speed": s.speed.tolist(),
           "jacobian": None if s.jacobian is None else np.asarray(s.jacobian).tolist()}
    vals = np.r_[s.twist, s.speed, np.ravel(s.jacobian) if s.jacobian is not None else []]
    return rec if np.all(np.isfinite(vals)) else None


def _warm_state(warm: dict | None):
    if not warm:
        return None
    from .steady import SectionState
    J = None if warm.get("jacobian") is None else np.array(warm["jacobian"], float)
    return SectionState(np.array(warm["twist"], float), np.array(warm["speed"], float), J)


def compute_run(model_spec: str, options: SolverOptions, tol: float, base: dict, names: Sequence[str],
                values: Sequence[Sequence[float]], compute: Sequence[str], indices: Sequence[int],
                warm: dict | None = None, parts: str | None = None) -> list[dict]:
    """Consecutive points of a grid line, each warm-started from the record
    of the one before (the first from ``warm``, a done predecessor's, or
    cold).  Which points form a run depends on the study alone
    (:func:`warm_runs`), so the values do not depend on the execution order,
    the executor or an interruption: a resumed run starts from the stored
    ``warm`` of its predecessor, exactly as the uninterrupted run did.
    With ``parts`` (the study's parts directory, local workers) each record is
    written there as soon as it is computed, so a killed run loses at most
    the point in progress."""
    out = []
    for i, v in zip(indices, values):
        rec = compute_point(model_spec, options, tol, base, names, v, compute, i, warm)
        rec["point"] = dict(zip(names, v))
        if parts is not None:
            _write_record(Path(parts), rec)
        warm = rec["warm"]
        out.append(rec)
    return out


def _write_record(pdir: Path, rec: dict) -> None:
    """One point's record, atomically, as strict JSON: an undefined value is
    null, its name listed under ``"undefined"``."""
    vals = rec["values"]
    bad = sorted(k for k, v in vals.items() if not math.isfinite(v))
    doc = dict(rec, values={k: (None if k in bad else v) for k, v in vals.items()}, undefined=bad)
    _atomic_write_bytes(pdir / f"p{rec['index']:07d}.json", json.dumps(doc, allow_nan=False).encode())


def warm_runs(study: "Study", todo: Sequence[int], records: dict) -> list[tuple[list[int], dict | None]]:
    """The tasks of a study: runs of consecutive missing points within one
    block of ``WARM_RUN`` points of a grid line (the last axis), each with the
    warm start of its done predecessor in the block, if any.  A list of points
    (not a grid) has no neighbours: one point per task, cold."""
    if not study.is_grid:
        return [([i], None) for i in todo]
    L = study.shape[-1]

    def block(i):
        return i // L, (i % L) // WARM_RUN

    tasks = []
    for i in sorted(todo):
        if tasks and tasks[-1][0][-1] == i - 1 and block(i - 1) == block(i):
            tasks[-1][0].append(i)
            continue
        prev = records.get(i - 1) if i > 0 and block(i - 1) == block(i) else None
        tasks.append(([i], prev.get("warm") if prev else None))
    return tasks


def _margins(an, p, ss, strs) -> dict:
    """Margins and intersection counts from an existing steady state."""
    from .tspdr import evaluate
    ev = evaluate(an, p, ss=ss)
    if ev.error:
        raise MgtoolError(ev.error)
    out = {}
    for k in an.config.points:
        out[f"eta_{k}"] = float(ev.eta[k])
        out[f"eta9_{k}"] = float(ev.signed.get(k, math.nan))
        out[f"lead_{k}"] = float(ev.lead.get(k, math.nan))
        out[f"uses_eta_R_{k}"] = float(ev.uses_eta_R[k])
    r, l = ev.intersections
    out.update(intersections_right=float(r), intersections_left=float(l))
    strs["motion_mode"] = f"R{r}L{l}"
    return out


def die_with_parent(parent_pid: int | None = None, interval: float = 0.2) -> None:
    """Make this (worker) process end when its parent ends, also on SIGKILL
    of the parent: ``PR_SET_PDEATHSIG`` on Linux, and everywhere a daemon
    thread that polls :func:`os.getppid` every ``interval`` s (a process
    whose parent died is re-parented, so its parent PID changes)."""
    parent = os.getppid() if parent_pid is None else parent_pid
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG = 1
        except (OSError, AttributeError):
            pass

    def watch():
        while True:
            if os.getppid() != parent:
                os._exit(70)
            time.sleep(interval)
    if os.getppid() != parent:
        os._exit(70)
    threading.Thread(target=watch, name="mgtool-parent-watch", daemon=True).start()


def _local_init(model_spec, options, parent_pid=None, inherited_fds=()):
    # Ctrl-C in a terminal reaches the whole process group: the parent
    # handles it (and ends the workers), a worker must not print a traceback
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent(parent_pid)
    for fd in inherited_fds:  # the parent's lock on --out is the parent's alone
        try:
            os.close(fd)
        except OSError:
            pass
    _analysis(model_spec, options)  # build once per worker, before the first point


def _local_task(args):
    return compute_run(*args)


# ------------------------------------------------------------------ storage
def parts_dir(out: str | Path) -> Path:
    """Where the per-point records of the study written to ``out`` live."""
    out = Path(out)
    return out.with_name(out.name + ".parts")


def _atomic_write_bytes(path: Path, data: bytes):
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _read_parts(pdir: Path, n: int) -> dict:
    done = {}
    for f in pdir.glob("p*.json"):
        try:
            rec = json.loads(f.read_text())
        except (OSError, ValueError):
            continue  # cannot happen with atomic writes; recompute it if it does
        i = rec.get("index", -1)
        if 0 <= i < n:
            rec["values"] = {k: (math.nan if v is None else v) for k, v in rec.get("values", {}).items()}
            done[i] = rec
    return done


def lock_path(out: str | Path) -> Path:
    """The lock file that keeps two sweeps off one ``--out``."""
    out = Path(out)
    return out.with_name(out.name + ".lock")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class StudyLock:
    """An exclusive lock on a study's output (``<out>.lock``, holding the PID).

    ``fcntl.flock`` on the file: the kernel releases it when its holder ends
    (also on SIGKILL), so a lock left by a dead process is simply taken over
    (the PID in the file is then replaced).  A live holder gives a
    :class:`ParameterError` naming the lock file and its PID."""

    def __init__(self, out: str | Path):
        self.path = lock_path(out)
        self.fd = None

    def acquire(self):
        import fcntl
        for _ in range(5):
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                try:
                    pid = int(os.read(fd, 32).decode().split()[0])
                except (ValueError, IndexError, OSError):
                    pid = None
                os.close(fd)
                if pid is not None and not _pid_alive(pid):
                    raise ParameterError(
                        f"the study lock {self.path} is held by the workers of PID {pid}, which has ended; "
                        f"they are exiting: retry in a few seconds")
                raise ParameterError(
                    f"another sweep (PID {pid if pid is not None else 'unknown'}) is writing this study: "
                    f"lock file {self.path}; wait for it to finish or choose another --out")
            try:  # the file may have been removed and made anew since we opened it
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if not same:
                os.close(fd)
                continue
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            self.fd = fd
            return self
        raise ParameterError(f"cannot take the study lock {self.path} (it keeps being replaced)")

    def release(self):
        if self.fd is not None:
            try:
                os.unlink(self.path)
            except FileNotFoundError:
                pass
            os.close(self.fd)
            self.fd = None

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()


def _prepare_parts(study: Study, out: Path, meta: dict) -> Path:
    pdir = parts_dir(out)
    pdir.mkdir(parents=True, exist_ok=True)
    head = pdir / "study.json"
    fp = study.fingerprint()
    if head.exists():
        old = json.loads(head.read_text())
        if old.get("fingerprint") != fp:
            raise ParameterError(
                f"{pdir.name} holds the records of a different study (model, parameters, grid, compute "
                f"or solver options differ); choose another --out or delete {pdir.name} to start anew")
    else:
        _atomic_write_bytes(head, json.dumps({"fingerprint": fp, **meta}, indent=1).encode())
    return pdir


# ------------------------------------------------------------------ the dataset
def _var_table(study: Study, margin_names) -> dict:
    t = {}
    if "steady" in study.compute:
        t.update(STEADY_VARS)
    if "margins" in study.compute:
        for k in margin_names:
            for pat, (u, ln) in MARGIN_VARS.items():
                t[pat.format(k)] = (u.format(k), ln.format(k))
        t.update(ORBIT_VARS)
    if "spectrum" in study.compute:
        t.update(SPECTRUM_VARS)
    if "floquet" in study.compute:
        t.update(FLOQUET_VARS)
    t["wall_time"] = ("s", "wall time of the point")
    return t


def assemble(study: Study, records: dict, meta: dict):
    """The study's :class:`xarray.Dataset` from the per-point records
    (points without a record have ``status = "pending"``)."""
    import xarray as xr
    from .loading import load_model
    from .margins import TSPDR
    model = load_model(study.model)
    p0 = model.default_params().replace(**study.base)
    shape = study.shape
    n = int(np.prod(shape))
    table = _var_table(study, tuple(TSPDR().points))
    strings = ["status", "error"]
    if "margins" in study.compute:
        strings.append("motion_mode")
    if "spectrum" in study.compute:
        strings.append("spectrum_kind")
    num = {k: np.full(n, np.nan) for k in table}
    txt = {k: np.full(n, "", dtype=object) for k in strings}
    txt["status"][:] = "pending"
    for i, rec in records.items():
        for k, v in rec["values"].items():
            if k in num:
                num[k][i] = v
        num["wall_time"][i] = rec["wall_time"]
        txt["status"][i] = rec["status"]
        txt["error"][i] = rec["error"]
        for k, v in rec["strings"].items():
            if k in txt:
                txt[k][i] = v
    if study.is_grid:
        dims = study.varied
        coords = {a.name: (a.name, np.array(a.values),
                           {"units": p0.specs[a.name].unit, "long_name": p0.specs[a.name].description,
                            "grid": a.spec}) for a in study.axes}
    else:
        dims = ("point",)
        pts = np.array(study.points, float).reshape(n, len(study.names))
        coords = {"point": ("point", np.arange(n), {"long_name": "point index"})}
        for j, name in enumerate(study.names):
            coords[name] = ("point", pts[:, j], {"units": p0.specs[name].unit,
                                                 "long_name": p0.specs[name].description})
    data = {}
    for k, (u, ln) in table.items():
        attrs = {"units": u, "long_name": ln}
        if k in ("separation", "periodic", "floquet_stable") or k.startswith("uses_eta_R_"):
            attrs.update(flag_values="0 1", flag_meanings="no yes")
        data[k] = (dims, num[k].reshape(shape), attrs)
    for k in strings:
        data[k] = (dims, txt[k].astype(str).reshape(shape), {"long_name": STRING_VARS[k]})
    ds = xr.Dataset(data, coords=coords, attrs=meta)
    ds.attrs["points_done"] = int(sum(1 for r in records.values()))
    ds.attrs["points_failed"] = int(sum(1 for r in records.values() if r["status"] != "ok"))
    ds.attrs["points_total"] = n
    ds.attrs["complete"] = int(len(records) == n)
    return ds


def write_dataset(ds, out: str | Path):
    """Write ``ds`` to ``out`` (netCDF-4 via h5netcdf) atomically."""
    out = Path(out)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent)
    os.close(fd)
    try:
        ds.to_netcdf(tmp, engine="h5netcdf")
        os.replace(tmp, out)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _metadata(study: Study, model, p0) -> dict:
    from . import __version__
    return {"format": FORMAT, "title": f"mgtool parameter study of model {model.name}",
            "model": study.model, "model_name": model.name, "mgtool_version": __version__,
            "compute": ",".join(study.compute), "varied": ",".join(study.varied),
            "layout": "grid" if study.is_grid else "points",
            "params": json.dumps(dict(p0)),
            "params_units": json.dumps({k: p0.specs[k].unit for k in p0}),
            "solver_options": json.dumps(asdict(study.options)), "steady_tol": study.tol,
            "sampling": json.dumps(study.sampling), "fingerprint": study.fingerprint(),
            "units_note": "SI units; each variable's units attribute; flags are 0/1, NaN where not computed"}


# ------------------------------------------------------------------ executors
class _Progress:
    """Points done, failed, and the time left: a tqdm bar (mgtool.progress)
    on a terminal, nothing otherwise."""

    def __init__(self, total: int, done: int, enabled: bool):
        from .progress import bar
        self.done, self.failed = done, 0
        self._cm = bar("sweep", total=total, unit="pt", initial=done, enabled=enabled)
        self.bar = self._cm.__enter__()

    def update(self, rec):
        self.done += 1
        self.failed += rec["status"] != "ok"
        self.bar.postfix(f"failed {self.failed}")
        self.bar.update()

    def close(self):
        self._cm.__exit__(None, None, None)


def connect_dask(executor: str, timeout: float = 10.0):
    """A :class:`distributed.Client` for ``dask://HOST:PORT``, ``tcp://HOST:PORT``
    or a scheduler file (``PATH.json`` or ``scheduler-file:PATH``).

    Raises :class:`SearchError` when the scheduler cannot be reached."""
    try:
        from distributed import Client
    except ImportError:
        raise SearchError("--executor dask needs dask[distributed]: pip install mgtool[sweep]") from None
    try:
        if executor.startswith("scheduler-file:") or executor.endswith(".json"):
            path = executor.split(":", 1)[1] if executor.startswith("scheduler-file:") else executor
            if not Path(path).is_file():
                raise SearchError(f"Dask scheduler file {path} does not exist")
            return Client(scheduler_file=path, timeout=timeout)
        addr = "tcp://" + executor[len("dask://"):] if executor.startswith("dask://") else executor
        return Client(addr, timeout=timeout)
    except SearchError:
        raise
    except (OSError, TimeoutError) as e:
        raise SearchError(f"cannot reach the Dask scheduler {executor!r} within {timeout:g} s "
                          f"({type(e).__name__}: {e}); is it running, host and port right?") from None


def _check_executor(executor: str):
    if executor == "local" or executor.startswith("local:"):
        return
    if executor.startswith(("dask://", "tcp://", "tls://", "scheduler-file:")) or executor.endswith(".json"):
        return
    raise ParameterError(f"--executor {executor!r} unknown; use local, dask://HOST:PORT, tcp://HOST:PORT "
                         f"or a scheduler file (PATH.json)")


def run_sweep(study: Study, out: str | Path, *, executor: str = "local", workers: int | None = None,
              progress: bool = True, checkpoint: float = 60.0, client=None, connect_timeout: float = 10.0):
    """Run (or resume) ``study``, writing ``out`` and ``<out>.parts/``.

    Parameters
    ----------
    study : Study
    out : path
        The dataset (netCDF-4).  Written atomically at the end and every
        ``checkpoint`` seconds (s) while points finish.
    executor : str
        ``"local"`` (processes on this machine, ``workers`` of them; default
        ``min(2, cpu count)``), ``"dask://HOST:PORT"``, ``"tcp://HOST:PORT"``
        or a scheduler file.
    client : distributed.Client, optional
        An existing Dask client (overrides ``executor``).
    connect_timeout : float
        Seconds (s) to wait for the Dask scheduler before :class:`SearchError`.

    Returns
    -------
    xarray.Dataset
        The assembled dataset, also written to ``out``.

    Raises
    ------
    ParameterError, SearchError
        Bad study or unreachable scheduler, before any point is computed.
    """
    _check_executor(executor)
    try:
        import xarray  # noqa: F401
        import h5netcdf  # noqa: F401
    except ImportError:
        raise ParameterError("mgtool sweep needs xarray and h5netcdf: pip install mgtool[sweep]") from None
    model, p0 = validate(study)
    out = Path(out)
    if not out.parent.is_dir():
        raise ParameterError(f"output directory {out.parent} does not exist")
    meta = _metadata(study, model, p0)
    lock = StudyLock(out).acquire()  # before the scheduler and the parts: a second sweep stops here
    try:
        return _run_locked(study, out, meta, lock, executor, workers, progress, checkpoint, client,
                           connect_timeout)
    finally:
        lock.release()


def _run_locked(study, out, meta, lock, executor, workers, progress, checkpoint, client, connect_timeout):
    own_client = False
    if client is None and executor != "local" and not executor.startswith("local:"):
        client = connect_dask(executor, connect_timeout)  # fails before any work
        own_client = True
    pdir = _prepare_parts(study, out, meta)
    allpts = study.point_values()
    n = len(allpts)
    records = _read_parts(pdir, n)
    todo = [i for i in range(n) if i not in records]
    prog = _Progress(n, len(records), progress)
    last_ck = time.perf_counter()
    names = study.varied
    base = tuple(sorted(study.base.items()))
    # runs of neighbouring grid points, each warm-started from the one before
    args = [(study.model, study.options, study.tol, base, names, [allpts[i] for i in run],
             tuple(study.compute), run, warm, None if client is not None else str(pdir))
            for run, warm in warm_runs(study, todo, records)]

    def finish(rec):
        nonlocal last_ck
        i = rec["index"]
        rec["point"] = dict(zip(names, allpts[i]))
        _write_record(pdir, rec)  # again for a local worker's record: the same bytes
        records[i] = rec
        prog.update(rec)
        if checkpoint and time.perf_counter() - last_ck > checkpoint:
            write_dataset(assemble(study, records, meta), out)
            last_ck = time.perf_counter()

    old_handlers = {}
    if threading.current_thread() is threading.main_thread():
        def _stop(signum, frame):
            raise Interrupted("interrupted (Ctrl-C)" if signum == signal.SIGINT else "terminated (SIGTERM)",
                              signum)
        for sig in (signal.SIGINT, signal.SIGTERM):
            if signal.getsignal(sig) is not signal.SIG_IGN:
                old_handlers[sig] = signal.signal(sig, _stop)
    interrupted = None
    try:
        if todo:
            if client is not None:
                from distributed import as_completed as dask_completed
                futs = [client.submit(compute_run, *a, pure=False) for a in args]
                try:
                    for f in dask_completed(futs):
                        for rec in f.result():
                            finish(rec)
                finally:
                    client.cancel([f for f in futs if not f.done()])
            else:
                nw = int(executor.split(":", 1)[1]) if executor.startswith("local:") else \
                    (workers or min(2, os.cpu_count() or 1))
                ex = ProcessPoolExecutor(min(nw, len(args)), initializer=_local_init,
                                         initargs=(study.model, study.options, os.getpid(), (lock.fd,)))
                try:
                    futs = [ex.submit(_local_task, a) for a in args]
                    for f in as_completed(futs):
                        for rec in f.result():
                            finish(rec)
                except BaseException:
                    _stop_pool(ex)
                    raise
                ex.shutdown(wait=True)
    except KeyboardInterrupt as e:
        interrupted = e
    finally:
        for sig, h in old_handlers.items():
            signal.signal(sig, h)
        if own_client:
            client.close()
        prog.close()
    # points a local worker wrote itself before its run returned (an interruption)
    for i, rec in _read_parts(pdir, n).items():
        records.setdefault(i, rec)
    ds = assemble(study, records, meta)
    write_dataset(ds, out)
    if interrupted is not None:
        what = interrupted.message if isinstance(interrupted, Interrupted) else "interrupted (Ctrl-C)"
        signum = interrupted.signum if isinstance(interrupted, Interrupted) else signal.SIGINT
        done = len(records)
        raise Interrupted(f"sweep {what}: {done}/{n} points saved in {pdir} and {out}; "
                          f"run the same command again to compute the other {n - done}", signum)
    return ds


def _stop_pool(ex):
    """Cancel what has not started and end the worker processes now."""
    procs = list(getattr(ex, "_processes", {}).values())  # no public handle on the processes
    ex.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        try:
            p.terminate()
        except (OSError, AttributeError):
            pass
    for p in procs:
        p.join(5)


def open_study(path: str | Path):
    """The dataset of a study (loaded into memory, file closed)."""
    import xarray as xr
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()


# ------------------------------------------------------------------ plots
def plot_quantity(ds, var: str, axis: str, path, **sel):
    """``var`` over one axis (other grid axes fixed by ``sel``: nearest value)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    da = ds[var].sel(**sel, method="nearest") if sel else ds[var]
    if da.ndim != 1:
        raise ParameterError(f"{var} has dimensions {da.dims}; fix the other axes to plot it over {axis}")
    x = ds[axis].values
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.plot(x, da.values, "o-", ms=3)
    if np.all(x > 0) and x.max() / x.min() > 50:
        ax.set_xscale("log")
    ax.set_xlabel(f"{axis} [{ds[axis].attrs.get('units', '')}]")
    ax.set_ylabel(f"{var} [{ds[var].attrs.get('units', '')}]")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def critical_curves(ds, x: str, y: str, margins: Iterable[str] | None = None) -> dict:
    """Where each margin's lead time changes sign between neighbouring grid
    points: ``{name: [(x, y), ...]}`` (linear interpolation of the lead time
    between the two neighbours; along ``x`` in ``ln x`` for a geometric axis)."""
    names = margins or [v[5:] for v in ds.data_vars if v.startswith("lead_")]
    out = {}
    X, Y = ds[x].values, ds[y].values
    logx = bool(np.all(X > 0) and X.max() / X.min() > 50)
    for k in names:
        L = ds[f"lead_{k}"].transpose(y, x).values
        pts = []
        for j in range(len(Y)):
            for i in range(len(X)):
                if L[j, i] == 0:  # the grid point itself is critical
                    pts.append((float(X[i]), float(Y[j])))
            for i in range(len(X) - 1):
                a, b = L[j, i], L[j, i + 1]
                if np.isfinite(a) and np.isfinite(b) and a * b < 0:
                    s = a / (a - b)
                    xc = math.exp(math.log(X[i]) + s * (math.log(X[i + 1]) - math.log(X[i]))) if logx \
                        else X[i] + s * (X[i + 1] - X[i])
                    pts.append((float(xc), float(Y[j])))
        out[k] = pts
    return out


def _edges(v, log: bool):
    """Cell edges around grid values (geometric midpoints on a log axis)."""
    v = np.log(v) if log else np.asarray(v, float)
    if v.size == 1:
        e = np.array([v[0] - 0.5, v[0] + 0.5]) if not log else np.array([v[0] - 0.1, v[0] + 0.1])
    else:
        mid = 0.5 * (v[1:] + v[:-1])
        e = np.r_[v[0] - (mid[0] - v[0]), mid, v[-1] + (v[-1] - mid[-1])]
    return np.exp(e) if log else e


def plot_regime_map(ds, x: str, y: str, path, title: str | None = None):
    """Regime map over two grid axes: motion mode (intersection counts),
    dominant harmonic, stability; the critical curves (lead time = 0) on each."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import BoundaryNorm, ListedColormap
    X, Y = ds[x].values, ds[y].values
    logx = bool(np.all(X > 0) and X.max() / X.min() > 50)
    panels = []
    if "motion_mode" in ds:
        modes = ds["motion_mode"].transpose(y, x).values
        labels = sorted({m for m in modes.ravel() if m})
        code = np.full(modes.shape, np.nan)
        for c, lab in enumerate(labels):
            code[modes == lab] = c
        panels.append(("motion mode (R right / L left self-intersections)", code, labels))
    if "dominant_harmonic" in ds:
        panels.append(("dominant harmonic n of f_mesh", ds["dominant_harmonic"].transpose(y, x).values, None))
    if "floquet_stable" in ds:
        panels.append(("stable (Floquet)", ds["floquet_stable"].transpose(y, x).values, ["unstable", "stable"]))
    elif "periodic" in ds:
        panels.append(("steady state periodic", ds["periodic"].transpose(y, x).values, ["no", "yes"]))
    if not panels:
        raise ParameterError("regime map needs margins, spectrum, steady or floquet in the study")
    curves = critical_curves(ds, x, y) if any(v.startswith("lead_") for v in ds.data_vars) else {}
    XE, YE = _edges(X, logx), _edges(Y, False)
    fig, axs = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.2), squeeze=False)
    styles = dict(zip("ABCD", ("w-", "k--", "m-.", "c:")))
    for ax, (lab, Z, cats) in zip(axs[0], panels):
        if cats is not None:
            ncat = max(len(cats), 1)
            cmap = ListedColormap(plt.get_cmap("tab10").colors[:ncat]) if ncat <= 10 else plt.get_cmap("tab20", ncat)
            norm = BoundaryNorm(np.arange(-0.5, ncat + 0.5), ncat)
            pc = ax.pcolormesh(XE, YE, Z, cmap=cmap, norm=norm)
            cb = fig.colorbar(pc, ax=ax, ticks=range(ncat))
            cb.ax.set_yticklabels(cats)
        else:
            pc = ax.pcolormesh(XE, YE, Z, cmap="viridis")
            fig.colorbar(pc, ax=ax)
        for k, pts in curves.items():
            if not pts:
                continue
            st = styles.get(k, "w-")
            rows = [q[1] for q in pts]
            if len(set(rows)) == len(rows):  # one crossing per row: a curve through them
                xs, ys = zip(*sorted(pts, key=lambda q: q[1]))
                ax.plot(xs, ys, st + "o", ms=3, lw=1.4, label=f"lead_{k} = 0")
            else:  # several crossings in a row: the points only
                xs, ys = zip(*pts)
                ax.plot(xs, ys, st[0] + "o", ms=3, ls="none", label=f"lead_{k} = 0")
        if logx:
            ax.set_xscale("log")
        ax.set_xlabel(f"{x} [{ds[x].attrs.get('units', '')}]")
        ax.set_ylabel(f"{y} [{ds[y].attrs.get('units', '')}]")
        ax.set_title(lab, fontsize=9)
        if curves and any(curves.values()):
            ax.legend(fontsize=6, loc="best")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
