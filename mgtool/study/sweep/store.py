"""The on-disk store of a study: one strict-JSON record per point in
``<out>.parts/`` (written atomically), resume from those records, the lock
file that keeps two sweeps off one output, the variables with their units,
and the assembly of the dataset (xarray, netCDF-4 through h5netcdf)."""
from __future__ import annotations

import hashlib
import json
import math
import os
import re
import warnings
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ...errors import ParameterError
from ...util.atomic import replacing, write_bytes
from ...util.jsonio import loads_strict
from ...util.workers import pid_alive
from .grid import Study, model_digest, model_source

FORMAT = "mgtool-sweep/1"

# quantity -> (unit, long name); flags are 0/1 (NaN where not computed)
STEADY_VARS = {
    "mesh_force_min": ("N", "minimum mesh force over the analysed cycles"),
    "mesh_force_max": ("N", "maximum mesh force over the analysed cycles"),
    "mesh_force_mean": ("N", "time mean of the mesh force"),
    "mesh_force_rms": ("N", "rms of the mesh force"),
    "separation": ("1", "tooth separation (teeth out of contact) in the analysed cycles (flag 0/1)"),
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
    "spectrum_kind": "concentrated, around, spread or constant (mgtool.analysis.spectrum.classify)",
}


# ------------------------------------------------------------------ storage
def parts_dir(out: str | Path) -> Path:
    """Where the per-point records of the study written to ``out`` live."""
    out = Path(out)
    return out.with_name(out.name + ".parts")


class RecordWarning(UserWarning):
    """A record in ``<out>.parts/`` that is not what mgtool wrote (damaged,
    edited, of another shape): its point is computed again."""


#: warnings naming a bad record one by one, at most; the rest are counted in one more
MAX_RECORD_WARNINGS = 5

_RECORD_NAME = re.compile(r"p(\d{7})\.json")


def record_digest(doc: dict) -> str:
    """The sha256 of a record's content (every member but ``"sha256"``, as
    canonical strict JSON): stored in the record, checked on resume."""
    body = {k: v for k, v in doc.items() if k != "sha256"}
    return hashlib.sha256(json.dumps(body, sort_keys=True, separators=(",", ":"),
                                     allow_nan=False).encode()).hexdigest()


def expected_values(study: Study, model) -> set:
    """The names of the values an ``ok`` record of ``study`` holds (its
    dataset's variables but the wall time)."""
    from ...analysis.margins import TSPDR
    return set(_var_table(study, tuple(TSPDR().points), tuple(m.name for m in model.meshes))) - {"wall_time"}


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _numbers(v) -> bool:
    """A (nested) list of finite numbers."""
    if isinstance(v, list):
        return all(_numbers(x) for x in v)
    return _is_number(v)


def _record_problem(rec, number: int, n: int, point, values: set | None, strings: set) -> str | None:
    """What is wrong with the record of point ``number`` (its file name),
    or None: its shape, its index and grid coordinates, its values (finite
    or null with a reason), its status, its content hash."""
    if not isinstance(rec, dict):
        return f"it holds a JSON {type(rec).__name__}, not a record (an object)"
    i = rec.get("index")
    if not (isinstance(i, int) and not isinstance(i, bool)):
        return f"its index {i!r} is not a whole number"
    if i != number:
        return f"its index {i} is not the {number} of its file name"
    if not 0 <= number < n:
        return f"its index {number} is outside the study's points 0..{n - 1}"
    status = rec.get("status")
    if status not in ("ok", "failed"):
        return f"its status {status!r} is none of 'ok', 'failed'"
    err = rec.get("error")
    if not isinstance(err, str) or (status == "ok") != (err == ""):
        return f"its error {err!r} does not fit status {status!r}"
    if not _is_number(rec.get("wall_time")) or rec["wall_time"] < 0:
        return f"its wall_time {rec.get('wall_time')!r} is not a time >= 0 s"
    pt = rec.get("point")
    if not (isinstance(pt, dict) and set(pt) == set(point)
            and all(_is_number(pt[k]) and float(pt[k]) == float(v) for k, v in point.items())):
        return f"its point {pt!r} is not the study's point {number}, {dict(point)!r}"
    vals = rec.get("values")
    if not isinstance(vals, dict):
        return f"its values are a JSON {type(vals).__name__}, not an object"
    undefined = rec.get("undefined", [])
    if not (isinstance(undefined, list) and all(isinstance(k, str) for k in undefined)):
        return f"its list of undefined values {undefined!r} is not a list of names"
    for k, v in vals.items():
        if v is None:
            if k not in undefined:
                return f"value {k} is null without a reason (not listed as undefined)"
        elif not _is_number(v):
            return f"value {k} is {v!r}, not a finite number or null"
    if values is not None:
        missing, extra = sorted(values - set(vals)), sorted(set(vals) - values)
        if extra:
            return f"value {extra[0]} is not a quantity of this study"
        if status == "ok" and missing:
            return f"value {missing[0]} is missing ({len(missing)} of {len(values)} missing)"
    strs = rec.get("strings")
    if not (isinstance(strs, dict) and all(isinstance(v, str) for v in strs.values())):
        return f"its strings {strs!r} are not an object of texts"
    if status == "ok" and not strings <= set(strs):
        return f"its text {sorted(strings - set(strs))[0]} is missing"
    warm = rec.get("warm")
    if warm is not None and not (isinstance(warm, dict) and _numbers(warm.get("twist"))
                                 and _numbers(warm.get("speed")) and _numbers(warm.get("at", []))
                                 and (warm.get("jacobian") is None or _numbers(warm["jacobian"]))):
        return "its warm start is not a section state (lists of finite numbers)"
    digest = rec.get("sha256")
    if not isinstance(digest, str):
        return "it holds no content hash (sha256): written by an older mgtool, or edited"
    if digest != record_digest(rec):
        return "its content does not match its sha256 (edited after it was written)"
    return None


def _read_parts(pdir: Path, n: int, study: Study | None = None, model=None, warn: bool = True) -> dict:
    """The usable records in ``pdir``: index -> record (a null value as NaN).
    With ``study`` (and its ``model``) each record is checked against the
    study (:func:`_record_problem`); a record that fails is left out, so its
    point is computed again, with a :class:`RecordWarning` naming the file."""
    done, bad = {}, []
    pts = study.point_values() if study is not None else None
    values = expected_values(study, model) if study is not None and model is not None else None
    strings = set()
    if study is not None:
        strings = {k for k, c in (("motion_mode", "margins"), ("spectrum_kind", "spectrum")) if c in study.compute}
    for f in sorted(pdir.glob("p*.json")):
        m = _RECORD_NAME.fullmatch(f.name)
        try:
            rec = loads_strict(f.read_text(encoding="utf-8"))
        except (OSError, ValueError) as e:
            bad.append((f, f"it is not valid strict JSON ({' '.join(str(e).split())[:80]})"))
            continue
        if m is None:
            bad.append((f, "its name is not a record's (pNNNNNNN.json); it is not used"))
            continue
        number = int(m.group(1))
        if pts is not None:
            why = _record_problem(rec, number, n, dict(zip(study.varied, pts[number])) if number < n else {},
                                  values, strings)
        else:
            ok = isinstance(rec, dict) and rec.get("index") == number and 0 <= number < n
            why = None if ok else "not a record of this study"
        if why is not None:
            bad.append((f, why))
            continue
        rec["values"] = {k: (math.nan if v is None else v) for k, v in rec["values"].items()}
        done[number] = rec
    if warn and bad:
        for f, why in bad[:MAX_RECORD_WARNINGS]:
            again = "its point is computed again" if _RECORD_NAME.fullmatch(f.name) else "left as it is"
            warnings.warn(f"sweep record {f}: {why}; {again}", RecordWarning, stacklevel=2)
        if len(bad) > MAX_RECORD_WARNINGS:
            warnings.warn(f"sweep records: {len(bad) - MAX_RECORD_WARNINGS} more records in {pdir} are damaged or "
                          f"edited ({bad[MAX_RECORD_WARNINGS][0].name}, ...); their points are computed again",
                          RecordWarning, stacklevel=2)
    return done


def lock_path(out: str | Path) -> Path:
    """The lock file that keeps two sweeps off one ``--out``."""
    out = Path(out)
    return out.with_name(out.name + ".lock")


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
                if pid is not None and not pid_alive(pid):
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


def _mismatch(study: Study, old: dict, holder: str, since: str, redo: str,
              risk: str = "resuming would mix points of two models") -> str:
    """Why the fingerprint ``old["fingerprint"]`` (of records or a dataset,
    ``holder``) is not this study's: the model file's content alone, an
    older mgtool that did not record it, or another study."""
    then = old.get("model_sha256")
    if not then:
        return (f"{holder} was written by an older mgtool, which did not record the model file's content: "
                f"it cannot be checked against this study of model {study.model}; {redo}")
    if then != model_digest(study.model) and study.fingerprint(then) == old.get("fingerprint"):
        return (f"the model file {model_source(study.model)} changed since {since} written (its sha256 "
                f"{then[:12]}... then, {model_digest(study.model)[:12]}... now): {risk}; restore the file "
                f"to go on, or, to compute the study with the changed model, {redo}")
    return f"{holder} holds another study ({_what_differs(study, old)}); {redo}"


def _what_differs(study: Study, old: dict) -> str:
    """Which of the recorded study's model, compute list, varied parameters,
    solver options and tolerance differ from ``study`` (the grid's values
    and the fixed parameters otherwise)."""
    def loads(v):
        try:
            return json.loads(v) if isinstance(v, str) else v
        except ValueError:
            return v
    diffs = []
    for key, now, then in (
            ("model", study.model, old.get("model")),
            ("--compute", sorted(study.compute), sorted(str(old.get("compute", "")).split(","))),
            ("the varied parameters", list(study.varied), str(old.get("varied", "")).split(",")),
            ("the solver options", asdict(study.options), loads(old.get("solver_options"))),
            ("--steady-tol", study.tol, old.get("steady_tol"))):
        if then is None or now == then:
            continue
        if isinstance(now, dict) and isinstance(then, dict):  # the solver options: the fields that moved
            then = {k: v for k, v in then.items() if now.get(k) != v}
            now = {k: v for k, v in now.items() if k in then}
        diffs.append(f"{key}: {then} then, {now} now")
    return "; ".join(diffs) if diffs else ("the grid's values, the points or the fixed parameters (--set, "
                                           "--params) differ")


def _read_head(head: Path) -> dict:
    """The study record ``<out>.parts/study.json``, or a clear error."""
    pdir = head.parent
    try:
        old = json.loads(head.read_text(encoding="utf-8"))
        why = "it holds no study fingerprint"
    except (OSError, ValueError) as e:
        old, why = None, f"it is not valid JSON: {e}"
    if not (isinstance(old, dict) and isinstance(old.get("fingerprint"), str)):
        raise ParameterError(
            f"{head} is damaged ({why}); it should say which study the records in {pdir.name} belong to, "
            f"so they cannot be used: delete the directory {pdir.name} to compute the study anew, "
            f"or choose another --out")
    return old


def _check_parts(study: Study, out: Path, meta: dict) -> None:
    """Refuse records of another study, or of this study with a changed
    model file, in ``<out>.parts/`` (read only; nothing is created)."""
    pdir = parts_dir(out)
    head = pdir / "study.json"
    if not head.exists():
        if pdir.is_dir() and next(pdir.glob("p*.json"), None) is not None:
            raise ParameterError(f"{pdir} holds point records but no study.json, so they cannot be matched to "
                                 f"this study: delete the directory {pdir.name} to compute the study anew, "
                                 f"or choose another --out")
        return
    old = _read_head(head)
    if old["fingerprint"] != meta["fingerprint"]:
        also = f" and {out.name}" if out.exists() else ""
        raise ParameterError(_mismatch(study, old, pdir.name, f"the records in {pdir.name} were",
                                       f"delete {pdir.name}{also} to start anew, or choose another --out"))


def _scalar(v):
    """An HDF5 attribute as Python: bytes as str, a one-element array as its element."""
    if isinstance(v, np.ndarray) and v.size == 1:
        v = v.ravel()[0]
    if isinstance(v, bytes):
        v = v.decode()
    return v.item() if isinstance(v, np.generic) else v


def _check_output(study: Study, out: Path, meta: dict) -> bool:
    """What is at ``out`` already: nothing, or a dataset of this study
    (True when it is complete and its records are gone: nothing to do).
    Anything else is refused, never overwritten: a directory, a file that
    is not netCDF-4, a netCDF file not written by mgtool sweep, a dataset
    of another study (or of this one with another model file)."""
    if not out.exists():
        return False
    if out.is_dir():
        raise ParameterError(f"--out {out} is a directory; give the dataset's file name (e.g. study.nc)")
    import h5py
    try:
        with h5py.File(out, "r") as f:
            attrs = {k: f.attrs[k] for k in ("format", "fingerprint", "model_sha256", "complete") if k in f.attrs}
    except OSError:
        raise ParameterError(f"--out {out} exists and is not a netCDF-4 file; mgtool sweep does not overwrite "
                             f"it: choose another --out, or delete the file") from None
    attrs = {k: _scalar(v) for k, v in attrs.items()}
    if attrs.get("format") != FORMAT:
        raise ParameterError(f"--out {out} is a netCDF-4 file but not a dataset of mgtool sweep (format "
                             f"{attrs.get('format', 'not given')!r}, {FORMAT!r} expected); it is not "
                             f"overwritten: choose another --out, or delete the file")
    if attrs.get("fingerprint") != meta["fingerprint"]:
        also = f" and {parts_dir(out).name}" if parts_dir(out).exists() else ""
        raise ParameterError(_mismatch(study, attrs, f"--out {out}", f"{out.name} was",
                                       f"choose another --out, or delete {out.name}{also} to start anew",
                                       risk="its points belong to the model as it was then"))
    return int(attrs.get("complete", 0)) == 1 and not parts_dir(out).exists()


def _prepare_parts(study: Study, out: Path, meta: dict) -> Path:
    _check_parts(study, out, meta)
    pdir = parts_dir(out)
    pdir.mkdir(parents=True, exist_ok=True)
    head = pdir / "study.json"
    if not head.exists():
        write_bytes(head, json.dumps(meta, indent=1).encode())
    return pdir


# ------------------------------------------------------------------ the dataset
def _var_table(study: Study, margin_names, meshes=()) -> dict:
    """Variables of the study's dataset; ``meshes`` the model's mesh names
    (the first mesh's forces are ``mesh_force_*``, another mesh's
    ``mesh_force_*_NAME`` and ``separation_NAME``)."""
    t = {}
    if "steady" in study.compute:
        t.update(STEADY_VARS)
        for name in meshes[1:]:
            for q in ("min", "max", "mean", "rms"):
                u, ln = STEADY_VARS[f"mesh_force_{q}"]
                t[f"mesh_force_{q}_{name}"] = (u, f"{ln} of mesh {name}")
            t[f"separation_{name}"] = ("1", f"tooth separation of mesh {name} in the analysed cycles (flag 0/1)")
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
    from ...model.loading import load_model
    from ...analysis.margins import TSPDR
    model = load_model(study.model)
    p0 = model.default_params().replace(**study.base)
    shape = study.shape
    n = int(np.prod(shape))
    table = _var_table(study, tuple(TSPDR().points), tuple(m.name for m in model.meshes))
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
    with replacing(out) as tmp:
        ds.to_netcdf(tmp, engine="h5netcdf")


def _metadata(study: Study, model, p0) -> dict:
    """The dataset's attributes (and ``study.json``); the model file is read
    once here, so its digest and the fingerprint agree for the whole run."""
    from ..._version import __version__
    digest = model_digest(study.model)
    return {"format": FORMAT, "title": f"mgtool parameter study of model {model.name}",
            "model": study.model, "model_name": model.name, "model_sha256": digest,
            "mgtool_version": __version__,
            "compute": ",".join(study.compute), "varied": ",".join(study.varied),
            "layout": "grid" if study.is_grid else "points",
            "params": json.dumps(dict(p0)),
            "params_units": json.dumps({k: p0.specs[k].unit for k in p0}),
            "solver_options": json.dumps(asdict(study.options)), "steady_tol": study.tol,
            "sampling": json.dumps(study.sampling), "fingerprint": study.fingerprint(digest),
            "units_note": "SI units; each variable's units attribute; flags are 0/1, NaN where not computed"}


def _write_record(pdir: Path, rec: dict) -> None:
    """One point's record, atomically, as strict JSON: an undefined value is
    null, its name listed under ``"undefined"``."""
    vals = rec["values"]
    bad = sorted(k for k, v in vals.items() if not math.isfinite(v))
    doc = dict(rec, values={k: (None if k in bad else v) for k, v in vals.items()}, undefined=bad)
    doc.pop("sha256", None)
    doc["sha256"] = record_digest(doc)
    write_bytes(pdir / f"p{rec['index']:07d}.json", json.dumps(doc, allow_nan=False).encode(), remember=False)


def open_study(path: str | Path):
    """The dataset of a study (loaded into memory, file closed)."""
    from ...util import checks
    path = checks.path("open_study", "path", path)
    if not Path(path).is_file():
        raise ParameterError(f"open_study: {path} is not a file (a dataset written by run_sweep / mgtool sweep)")
    import xarray as xr
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()
