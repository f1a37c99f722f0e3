"""Sweep values against direct calls at the same coordinates.

A 3 x 2 grid (J_l x T_l) with steady state and margins: every point of the
dataset, looked up by its coordinates, must equal ``steady_state`` /
``MarginAnalysis.margins`` called directly with those parameter values
(warm-started from the grid line's previous point, as the sweep does; the
sweep claims bit-for-bit results whichever process computes a point;
compared at 1e-12 relative).  The mean mesh force depends on T_l alone
(T_l / r_b2, a balance law), which pins the T_l coordinate of every point
independently of the code; a transposed or shuffled grid fails both checks.
"""
import math

import numpy as np
import pytest

xr = pytest.importorskip("xarray")

from mgtool.model.loading import load_model  # noqa: E402
from mgtool.analysis.margins import MarginAnalysis  # noqa: E402
from mgtool.study.sweep import Study, open_study, parse_axis, run_sweep  # noqa: E402

J_L = (3e-4, 2e-3, 7.5e-3)  # kg m^2: well inside A, between A and B, past D with separation
T_L = (16.0, 24.0)  # N m
REL = 1e-12


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "grid.nc"
    st = Study("paper_4dof", {}, (parse_axis("J_l=" + ",".join(map(repr, J_L))),
                                  parse_axis("T_l=" + ",".join(map(repr, T_L)))),
               compute=("steady", "margins"))
    run_sweep(st, out, workers=2, progress=False)
    ds = open_study(out)
    yield st, ds
    ds.close()


@pytest.fixture(scope="module")
def analysis():
    return MarginAnalysis(load_model("paper_4dof"))


def close(a, b, rel=REL):
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= rel * max(abs(a), abs(b), 1e-300)


def test_grid_layout(study):
    st, ds = study
    assert ds["mesh_force_max"].dims == ("J_l", "T_l")
    np.testing.assert_array_equal(ds["J_l"].values, J_L)
    np.testing.assert_array_equal(ds["T_l"].values, T_L)
    assert (ds["status"].values == "ok").all()
    # the balance law fixes each point's T_l: mean force = T_l / r_b2 (to the
    # sweep's periodicity tolerance 1e-7; measured 1.6e-9 at J_l = 7.5e-3)
    r_b2 = load_model("paper_4dof").default_params()["r_b2"]
    for T in T_L:
        np.testing.assert_allclose(ds["mesh_force_mean"].sel(T_l=T).values, T / r_b2, rtol=1e-8)


@pytest.mark.parametrize("J", J_L)
@pytest.mark.parametrize("T", T_L)
def test_point_equals_the_direct_call(study, analysis, J, T):
    st, ds = study
    pt = ds.sel(J_l=J, T_l=T)
    p = analysis.model.default_params().replace(J_l=J, T_l=T)
    # the sweep computes a grid line's points in a row, each warm-started from
    # the one before (mgtool.study.sweep.warm_runs): do the same, then the values
    # are bit-for-bit those of the sweep
    start = None
    for T_prev in T_L[:T_L.index(T)]:
        start = analysis.steady(p.replace(T_l=T_prev), tol=st.tol, start=start).section_state()
    ss = analysis.steady(p, tol=st.tol, start=start)
    s = ss.summary()
    for key, name in (("min", "mesh_force_min"), ("max", "mesh_force_max"), ("mean", "mesh_force_mean"),
                      ("rms", "mesh_force_rms")):
        assert close(float(pt[name]), s[key]), (J, T, name, float(pt[name]), s[key])
    assert float(pt["separation"]) == float(s["separation"])
    assert close(float(pt["period"]), ss.period)
    mg = analysis.margins(p, ss).margins
    for k in "ABCD":
        assert close(float(pt[f"eta_{k}"]), mg.eta[k]), (J, T, k)
        assert close(float(pt[f"lead_{k}"]), mg.lead[k]), (J, T, k)
        assert float(pt[f"uses_eta_R_{k}"]) == float(mg.uses_eta_R[k])


def test_a_sample_of_one_point():
    from mgtool.study.sweep import parse_range, sample_points
    for method in ("lhs", "random"):
        names, pts = sample_points(dict([parse_range("T_l=16:24")]), 1, method, seed=1)
        assert names == ("T_l",) and len(pts) == 1 and 16 <= pts[0][0] <= 24


def test_a_grid_end_point_at_infinity_is_refused():
    """One infinite end of a geometric axis is refused as one line naming it (mutant: ``and`` -> ``or``
    in the finiteness test, which passed an axis with one finite end)."""
    from mgtool.errors import ParameterError
    from mgtool.study.sweep import parse_axis
    for spec in ("J_l=geom:1e-4:inf:5", "J_l=geom:inf:1e-2:5"):
        with pytest.raises(ParameterError, match="must be finite"):
            parse_axis(spec)


def test_a_points_file_must_be_a_regular_file(tmp_path):
    """A regular CSV file is read (its comment and blank lines skipped), a device is refused (mutants: the
    regular-file test negated, which refused every regular file and read devices; 'and' -> 'or' in the
    row filter, which kept comments and failed on a blank line)."""
    import os
    from mgtool.errors import ParameterError
    from mgtool.study.sweep import read_points
    f = tmp_path / "p.csv"
    f.write_text("J_l,T_l\n# the first point\n1e-3,20\n\n2e-3,21\n")
    names, pts = read_points(f)
    assert names == ("J_l", "T_l") and [tuple(p) for p in pts] == [(1e-3, 20.0), (2e-3, 21.0)]
    if os.path.exists("/dev/null"):
        with pytest.raises(ParameterError, match="not a regular file"):
            read_points("/dev/null")


def test_the_dataset_says_it_is_complete_and_its_times(study):
    """A finished study: every point done, ``complete`` = 1; every point's wall time positive (mutants:
    ``==`` -> ``!=`` in ``complete``; ``perf_counter() + t0`` for the point's wall time)."""
    st, ds = study
    n = len(J_L) * len(T_L)
    assert ds.attrs["points_total"] == ds.attrs["points_done"] == n and ds.attrs["points_failed"] == 0
    assert ds.attrs["complete"] == 1
    if "wall_time" in ds:
        w = np.asarray(ds["wall_time"]).ravel()
        assert np.all(w > 0) and np.all(w < 600)


def test_a_bad_row_of_a_points_file_names_its_line(tmp_path):
    """(mutant: the rows counted from 3, naming the line after the bad one)"""
    from mgtool.errors import ParameterError
    from mgtool.study.sweep import read_points
    f = tmp_path / "p.csv"
    f.write_text("J_l,T_l\n1e-3,20\n2e-3\n")
    with pytest.raises(ParameterError, match="line 3: 1 values for 2 columns"):
        read_points(f)


def test_flag_variables_say_they_are_flags(study):
    """(mutant: ``or`` -> ``and`` in the flag test of assemble, which left the 0/1 variables unlabelled)"""
    st, ds = study
    for k in ("separation", "periodic"):
        assert ds[k].attrs.get("flag_values") == "0 1" and ds[k].attrs.get("flag_meanings") == "no yes"
    assert "flag_values" not in ds["mesh_force_max"].attrs


def test_a_points_file_of_one_row_is_read(tmp_path):
    """A header and a single point is a valid points file; a header alone is refused (mutant: ``len(rows)
    < 2`` -> ``<= 2``, which refused a file of one point)."""
    from mgtool.errors import ParameterError
    from mgtool.study.sweep import read_points
    f = tmp_path / "one.csv"
    f.write_text("J_l,T_l\n1e-3,20\n")
    assert read_points(f) == (("J_l", "T_l"), [(1e-3, 20.0)])
    f.write_text("J_l,T_l\n")
    with pytest.raises(ParameterError, match="at least one row"):
        read_points(f)


@pytest.mark.parametrize("method", ["lhs", "random"])
def test_samples_stay_in_their_ranges_and_a_latin_hypercube_fills_every_stratum(method):
    """Every drawn value lies in its range, linear or log-uniform; a Latin hypercube of n points has, in
    each coordinate, exactly one point in each of the n equal strata (of the value, or of its logarithm
    for a log-uniform range) -- the defining property of the design, checked here by counting (mutants:
    ``ln lo + u (ln hi - ln lo)`` with either sign flipped; ``lo + u (hi + lo)``; ``r[2] and lo <= 0``
    -> ``or``, which refused every log-uniform range)."""
    import math
    from mgtool.study.sweep import parse_range, sample_points
    n = 16
    ranges = dict([parse_range("T_l=16:24"), parse_range("J_l=geom:1e-4:1e-2")])
    names, pts = sample_points(ranges, n, method, seed=5)
    assert names == ("T_l", "J_l") and len(pts) == n
    T = np.array([q[0] for q in pts])
    J = np.array([q[1] for q in pts])
    assert np.all((16 <= T) & (T <= 24)) and np.all((1e-4 <= J) & (J <= 1e-2))
    if method == "lhs":
        u_T = (T - 16) / 8
        u_J = (np.log(J) - math.log(1e-4)) / (math.log(1e-2) - math.log(1e-4))
        for u in (u_T, u_J):
            assert sorted(np.floor(u * n).astype(int)) == list(range(n))


def test_a_model_the_margins_cannot_read_still_gets_its_steady_values_and_every_mesh():
    """kahraman_singh: no mesh that splits the train, so no MarginAnalysis; a point computing only the
    steady state is computed all the same, with the second mesh ``viscous`` under its own names; balance
    laws: the wheel's mean torque is zero, so the tooth mesh's mean force is T_drag / r_b and the viscous
    mesh's (c q' of a periodic q) is zero.  Asking for margins fails the point with the reason
    (mutants: ``"margins" in compute`` -> ``not in`` where the analysis is missing, which failed every
    steady-only point of such a model; ``model.meshes[1:]`` -> ``[2:]``, which dropped the second mesh)."""
    from mgtool.solve.options import SolverOptions
    from mgtool.study.sweep.point import compute_point
    p = load_model("kahraman_singh").default_params()
    rec = compute_point("kahraman_singh", SolverOptions(), 1e-7, {}, (), (), ("steady",))
    assert rec["status"] == "ok", rec["error"]
    v = rec["values"]
    assert v["mesh_force_mean"] == pytest.approx(p["T_drag"] / p["r_b"], rel=1e-6)
    assert abs(v["mesh_force_mean_viscous"]) < 1e-6 * v["mesh_force_rms_viscous"]
    assert v["mesh_force_min_viscous"] < 0 < v["mesh_force_max_viscous"] and v["separation_viscous"] == 0.0
    rec = compute_point("kahraman_singh", SolverOptions(), 1e-7, {}, (), (), ("steady", "margins"))
    assert rec["status"] == "failed" and "does not split the train" in rec["error"]


def test_assemble_counts_done_and_failed_records_and_keeps_the_strings():
    """Three points, one ok, one failed, one not computed: done 2, failed 1, not complete, statuses
    ok / pending / failed, the values and strings of each record in its place; the string variables
    are those of the quantities computed: motion_mode with margins, spectrum_kind with the spectrum only
    (mutants: ``sum(1 ...)`` -> ``sum(2 ...)`` for the failed count; ``"spectrum" in`` -> ``not in``;
    ``if k in txt`` -> ``not in``)."""
    from mgtool.study.sweep import Study
    from mgtool.study.sweep.store import assemble
    pts = ((1e-3,), (2e-3,), (3e-3,))

    def rec(status, strings, mean=math.nan, err=""):
        return {"status": status, "error": err, "values": {"mesh_force_mean": mean}, "strings": strings,
                "wall_time": 0.5}
    st = Study("paper_4dof", {}, names=("J_l",), points=pts, compute=("steady", "margins"))
    records = {0: rec("ok", {"motion_mode": "R1L0"}, 433.0), 2: rec("failed", {}, err="SolverError: x")}
    ds = assemble(st, records, {})
    assert ds.attrs["points_done"] == 2 and ds.attrs["points_failed"] == 1
    assert ds.attrs["points_total"] == 3 and ds.attrs["complete"] == 0
    assert list(ds["status"].values) == ["ok", "pending", "failed"]
    assert list(ds["error"].values) == ["", "", "SolverError: x"]
    assert list(ds["motion_mode"].values) == ["R1L0", "", ""]
    assert ds["mesh_force_mean"].values[0] == 433.0 and np.isnan(ds["mesh_force_mean"].values[1:]).all()
    assert "spectrum_kind" not in ds
    st = Study("paper_4dof", {}, names=("J_l",), points=pts, compute=("steady", "spectrum"))
    ds = assemble(st, {1: rec("ok", {"spectrum_kind": "periodic"}, 433.0)}, {})
    assert list(ds["spectrum_kind"].values) == ["", "periodic", ""] and "motion_mode" not in ds
    assert ds.attrs["points_failed"] == 0 and ds.attrs["points_done"] == 1


def test_an_empty_or_non_positive_log_sampling_range_is_refused():
    """lo < hi strictly, and lo > 0 for a log-uniform range (mutants: ``not lo < hi or (...)`` -> ``and``;
    ``lo < hi`` -> ``lo <= hi``; ``lo <= 0`` -> ``lo < 0``)."""
    from mgtool.errors import ParameterError
    from mgtool.study.sweep import sample_points
    for bad in ((2.0, 1.0, False), (1.0, 1.0, False), (0.0, 1.0, True), (-1.0, 1.0, True)):
        with pytest.raises(ParameterError, match="give lo < hi"):
            sample_points({"T_l": bad}, 2, "random", seed=0)
    assert len(sample_points({"T_l": (-1.0, 1.0, False)}, 2, "random", seed=0)[1]) == 2


def test_an_infinite_end_point_is_named_as_such():
    """The refusal names the end points, A and B, as given (mutant of the earlier sweep check: ``isfinite(a)
    and isfinite(b)`` -> ``or``, whose axis went on to a generic 'values must be finite')."""
    from mgtool.errors import ParameterError
    from mgtool.study.sweep import parse_axis
    for spec, ends in (("J_l=geom:1e-4:inf:5", "A = 0.0001, B = inf"), ("J_l=lin:-inf:1:5", "A = -inf, B = 1"),
                       ("J_l=lin:1:inf:5", "A = 1, B = inf")):
        with pytest.raises(ParameterError, match=f"the end points {ends} must be finite"):
            parse_axis(spec)


def test_the_points_file_limit_counts_the_data_rows(tmp_path, monkeypatch):
    """With the limit lowered to 2 points: a header and 2 rows (and a comment) is read, 3 rows are refused
    as 3 points (mutant of the earlier sweep check: ``len(rows) - 1`` -> ``- 2``, which counted one row
    too few and let a file one point above the limit through)."""
    import mgtool.study.sweep.grid as grid
    from mgtool.errors import ParameterError
    from mgtool.study.sweep import read_points
    monkeypatch.setattr(grid, "MAX_POINTS", 2)
    f = tmp_path / "p.csv"
    f.write_text("J_l\n# a comment\n1e-3\n2e-3\n")
    assert read_points(f)[1] == [(1e-3,), (2e-3,)]
    f.write_text("J_l\n1e-3\n2e-3\n3e-3\n")
    with pytest.raises(ParameterError, match="3 points, above the limit of 2 points"):
        read_points(f)
