"""Response curves (mgtool.study.response, mgtool response) on the
Kahraman & Singh pair, against what is computed independently here: the
linear forced response in closed form (no separation), and scipy's DOP853
at tight tolerance on the non-dimensional equation x'' + 2 zeta x' + f(x) =
F_m + F_a Omega^2 cos(Omega tau + phi) (the branch each sweep lands on, the
response values, the stability of the continued orbits by perturbed
starts); the located folds against a multiplier at +1 and against a
brute-force sweep bracketing them."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import mgtool.models.kahraman_singh as ks
from mgtool import load_model
from mgtool.errors import ParameterError
from mgtool.study.response import DEFAULT_QUANTITIES, find_jumps, response_curve
from mgtool.util.jsonio import dumps, loads_strict

ZETA, F_M, F_A = ks.CASES["A"]
Z = ks.CITED["z"]


@pytest.fixture(scope="module")
def model():
    return load_model("kahraman_singh")


def omega(p, Omega_h):
    return ks.pinion_speed(Omega_h, p)


# ------------------------------------------------------------ an independent integration
def _rhs(zeta, F_m, F_a, W, phi):
    def f(tau, y):
        x, v = y
        fx = x - 1.0 if x > 1.0 else (x + 1.0 if x < -1.0 else 0.0)
        return [v, F_m + F_a * W * W * math.cos(W * tau + phi) - 2.0 * zeta * v - fx]
    return f


def scipy_orbit(W, x0, v0, phi=0.0, periods=60, zeta=ZETA, F_m=F_M, F_a=F_A):
    """Run-in of ``periods`` forcing periods, then one period recorded: the
    state at its start and end, x's extrema (located as events of v = 0)."""
    T = 2 * math.pi / W
    f = _rhs(zeta, F_m, F_a, W, phi)
    tol = dict(method="DOP853", rtol=1e-12, atol=1e-13)
    y = np.array([x0, v0], float)
    if periods:
        y = solve_ivp(f, (0.0, periods * T), y, **tol).y[:, -1]
    t0 = periods * T
    ev = lambda t, s: s[1]  # noqa: E731
    r = solve_ivp(f, (t0, t0 + T), y, events=ev, **tol)
    xs = np.r_[r.y_events[0][:, 0] if len(r.y_events[0]) else [], r.y[0, 0], r.y[0, -1]]
    return {"start": y, "end": r.y[:, -1], "x_max": float(xs.max()), "x_min": float(xs.min())}


def nondim_state(model, p, pt):
    """The non-dimensional ``(x, x', phase)`` where a point's orbit starts:
    q from the mesh's transmission error, q' from the viscous damper's force
    (c q'), the forcing phase from the mesh position."""
    from mgtool.model.motor import operating_speed
    nd = ks.nondimensional(p)
    t, x, d = pt.state
    out = model.eval_outputs(t, x, p, d, operating_speed(model, p),
                             ["mesh_transmission_error", "viscous_force", "mesh_position"])
    return (float(out["mesh_transmission_error"]) / nd["b_c"],
            float(out["viscous_force"]) / p["c_m"] / (nd["b_c"] * nd["w_n"]),
            2 * math.pi * float(out["mesh_position"]))


# ------------------------------------------------------------ refusals before work
@pytest.mark.parametrize("kw, needle", [
    (dict(param="nope"), "param = 'nope' is outside the allowed range of model 'kahraman_singh': one of Omega"),
    (dict(lo=3000.0, hi=1000.0), "the range is empty"),
    (dict(lo=-1.0), "lo = -1.0 is outside the allowed range of Omega: (0, inf) rad/s"),
    (dict(hi=math.nan), "hi = nan is outside the allowed range finite numbers"),
    (dict(points=1), "points = 1 is outside the allowed range 2 .. 5000"),
    (dict(direction="sideways"), "direction = 'sideways' is outside the allowed range one of up, down, both"),
    (dict(quantities=["dynamic_factor", "loudness"]), "quantities = 'loudness'"),
    (dict(mesh="gearbox"), "mesh = 'gearbox' is outside the allowed range one of mesh, viscous"),
    (dict(tol=0.5), "tol = 0.5 is outside the allowed range (0, 0.01]"),
    (dict(workers=0), "workers = 0 is outside the allowed range 1 .."),
    (dict(param="z"), "a continuous parameter"),
])
def test_bad_arguments_are_refused_naming_them(model, kw, needle):
    args = dict(param="Omega", lo=1000.0, hi=2000.0, points=5) | kw
    if kw.get("param") == "z":
        args.update(lo=10.0, hi=20.0)
    with pytest.raises(ParameterError) as e:
        response_curve(model, **args)
    assert needle in str(e.value)


def _cli():
    from mgtool.cli import response as R
    from mgtool.cli.common import Parser, _check_outputs, _common
    parser = Parser(prog="mgtool")
    R.add(parser.add_subparsers(dest="cmd"), _common)

    def run(*argv):
        args = parser.parse_args(["response", *argv])
        _check_outputs(args)
        return args.func(args)
    return run


@pytest.mark.parametrize("argv, needle", [
    (("--param", "J_l", "--range", "1:2"), "--param J_l: not a parameter of model 'kahraman_singh'; allowed: Omega"),
    (("--param", "Omega", "--range", "2:1"), "--range 2:1: the range is empty"),
    (("--param", "Omega", "--range", "-5:100"), "--range -5:100: -5 is outside the allowed range of Omega, (0, inf)"),
    (("--param", "Omega", "--range", "1000:2000", "--quantity", "dynamic_factor,noise"), "--quantity"),
    (("--param", "Omega", "--range", "1000:2000", "--mesh", "m2"), "--mesh m2: not a mesh"),
    (("--param", "Omega", "--range", "1000:2000", "--tol", "1"), "--tol 1: outside the allowed range (0, 0.01]"),
    (("--param", "Omega", "--range", "1000:2000", "--out", "x.txt"), "--out x.txt: a netCDF file name"),
])
def test_cli_refuses_bad_options_in_one_line(argv, needle):
    with pytest.raises(ParameterError) as e:
        _cli()("--model", "kahraman_singh", *argv)
    assert needle in str(e.value) and "\n" not in str(e.value)


def test_cli_default_quantities_match_the_library():
    from mgtool.cli import response as R
    assert R.DEFAULT_QUANTITIES == DEFAULT_QUANTITIES


# ------------------------------------------------------------ the linear limit
def test_linear_limit_matches_the_closed_form(model):
    """A load far above the excitation (F_m = 2, F_a = 0.01, constant
    stiffness): the teeth never separate, and every point is the linear
    forced response x = 1 + F_m + X cos(...), X = F_a W^2 / |1 - W^2 + 2 i zeta W|,
    peaking at W = 1 / sqrt(1 - 2 zeta^2) (the natural frequency w_n = sqrt(k_m / m_c)
    of the model's modal analysis, with the inertial forcing's W^2)."""
    F_m, F_a = 2.0, 0.01
    p = ks.case_params(model, ZETA, F_m, F_a)
    nd = ks.nondimensional(p)
    # the linear natural frequency of the model by its modal analysis: w_n, zeta
    from mgtool.analysis.modal import modal_analysis
    mode = modal_analysis(model, p, "mean").mode(1)
    assert mode.frequency == pytest.approx(nd["w_n"] / (2 * math.pi), rel=1e-9)
    assert mode.damping_ratio == pytest.approx(ZETA, rel=1e-9)
    W = np.array([0.8, 0.95, 1.0 / math.sqrt(1 - 2 * ZETA ** 2), 1.05, 1.2])
    c = response_curve(model, "Omega", omega(p, W[0]), omega(p, W[-1]), 2, "up", base=p, continuation=False)
    from mgtool.study.response_point import Context, solve_point
    from mgtool.solve.options import SolverOptions
    ctx = Context(model, p, "Omega", SolverOptions(), 1e-8)
    pts = [solve_point(ctx, omega(p, w), "up") for w in W]
    amps = np.array([ks.linear_amplitude(ZETA, F_a, w) for w in W])
    got = np.array([q.meshes["mesh"]["dte_pp"] for q in pts]) / (2 * nd["b_c"])
    assert got == pytest.approx(amps, rel=1e-6)
    assert np.argmax(got) == 2  # the peak at the damped resonance of the W^2-forced oscillator
    for q, a, w in zip(pts, amps, W):
        m = q.meshes["mesh"]
        assert q.status == "ok" and q.periodic and m["contact"] == "no_impact" and m["separation_fraction"] == 0
        assert m["dynamic_factor"] == pytest.approx(1 + a / F_m, rel=1e-7)
        assert m["dte_rms"] == pytest.approx(a * nd["b_c"] / math.sqrt(2), rel=1e-6)
        assert m["force_1x"] == pytest.approx(p["k_m"] * nd["b_c"] * a, rel=1e-6)
        assert m["force_2x"] < 1e-5 * m["force_1x"]  # quadrature round-off: 4e-6 seen
        assert q.mesh_frequency == pytest.approx(Z * q.value / (2 * math.pi), rel=1e-12)
        assert q.floquet["stability"] == "stable"
        # the multipliers of the linear oscillator over one period: exp((-zeta +- i sqrt(1 - zeta^2)) T)
        mod = math.exp(-ZETA * 2 * math.pi / w)
        assert q.floquet["max_modulus"] == pytest.approx(mod, rel=1e-3)
    assert c.up[0].meshes["mesh"]["contact"] == "no_impact"


# ------------------------------------------------------------ the hysteresis loop of case A
@pytest.fixture(scope="module")
def case_a(model):
    p = ks.case(model, "A")
    c = response_curve(model, "Omega", omega(p, 0.5), omega(p, 0.9), 17, "both", base=p)
    return p, c


def _at(pts, value):
    return min(pts, key=lambda q: abs(q.value - value))


def test_case_a_folds_at_a_multiplier_of_one(case_a):
    p, c = case_a
    wn = ks.nondimensional(p)["w_n"]
    jumps = {f["jump"]: f for f in c.folds if f["jump"]}
    assert set(jumps) == {"up", "down"}
    lo_f, hi_f = jumps["down"], jumps["up"]
    # sanity against an earlier independent fixed-step RK4 brute-force sweep: 0.585 / 0.732
    assert lo_f["value"] * Z / wn == pytest.approx(0.585, abs=3e-3)
    assert hi_f["value"] * Z / wn == pytest.approx(0.732, abs=3e-3)
    for f in c.folds:
        assert abs(complex(*f["multiplier"]) - 1) < 1e-3
    # a fold is the parameter's extremum along the branch: the continued points near it
    # (in the response) all lie on one side of it, the lower fold's right, the upper's left
    for f, side in ((lo_f, +1), (hi_f, -1)):
        near = [q.value for b in c.branches for q in b["points"]
                if abs(q.quantity("dynamic_factor", "mesh") - f["quantities"]["dynamic_factor"]) < 0.3]
        assert len(near) >= 3 and min(side * (v - f["value"]) for v in near) > -1e-9 * f["value"]
    # the up sweep jumps up across the upper fold, the down sweep down across the lower one
    (iu, ju), = find_jumps(c.up, "dynamic_factor", "mesh")
    (id_, jd), = find_jumps(c.down, "dynamic_factor", "mesh")
    assert c.up[iu].value < hi_f["value"] < c.up[ju].value
    assert c.down[jd].value < lo_f["value"] < c.down[id_].value
    assert c.up[ju].quantity("dynamic_factor", "mesh") > c.up[iu].quantity("dynamic_factor", "mesh") + 1
    # on the continued branch stability changes at the folds: stable outside the loop, unstable inside
    lo_f, hi_f = lo_f["value"], hi_f["value"]
    inside = 0
    for b in c.branches:
        for q in b["points"]:
            x, df = q.value, q.quantity("dynamic_factor", "mesh")
            lower, upper = np.interp(x, *sorted_pair(c, "up")), np.interp(x, *sorted_pair(c, "down"))
            if lo_f < x < hi_f and lower + 0.05 < df < upper - 0.05:  # the middle branch
                assert q.floquet["max_modulus"] > 1, (x, df)
                inside += 1
    assert inside > 10
    for q in c.up + c.down:
        assert q.status == "ok" and q.floquet["max_modulus"] < 1


def sorted_pair(c, sweep):
    x, y = c.values(sweep, "dynamic_factor")
    i = np.argsort(x)
    return x[i], y[i]


def test_case_a_fold_against_a_fine_brute_force_sweep(model, case_a):
    """Brute-force up sweeps of three points 0.002 Omega_h apart around the
    located upper fold, and down sweeps around the lower: the jump lies in
    the bracket that holds the fold."""
    p, c = case_a
    wn = ks.nondimensional(p)["w_n"]
    h = 0.002 * wn / Z
    jumps = {f["jump"]: f for f in c.folds if f["jump"]}
    for direction, f in jumps.items():
        v = f["value"]
        lo, hi = v - 1.5 * h, v + 1.5 * h
        # the sweep starts on the branch the coarse sweep was on just before the jump
        pts = getattr(c, direction)
        start = max((q for q in pts if q.value < lo), key=lambda q: q.value) if direction == "up" else \
            min((q for q in pts if q.value > hi), key=lambda q: q.value)
        from mgtool.study.response import sweep
        from mgtool.study.response_point import Context
        from mgtool.solve.options import SolverOptions
        ctx = Context(model, p, "Omega", SolverOptions(), 1e-8)
        grid = np.linspace(lo, hi, 4) if direction == "up" else np.linspace(hi, lo, 4)
        fine = sweep(ctx, grid, direction, start=start)
        df = [q.quantity("dynamic_factor", "mesh") for q in fine]
        steps = np.abs(np.diff(df))
        k = int(np.argmax(steps))
        assert steps[k] > 1.0 and steps[k] > 10 * np.delete(steps, k).max()
        assert sorted((fine[k].value, fine[k + 1].value))[0] < v < sorted((fine[k].value, fine[k + 1].value))[1]


def test_case_a_both_branches_against_scipy(model, case_a):
    """Inside the loop (Omega_h = 0.65) the up sweep is on the lower (linear)
    branch and the down sweep on the upper: scipy from a start near rest and
    from a large swing lands on the same motions, the dynamic factor and the
    DTE peak-to-peak within 1e-6 of the curve's range."""
    p, c = case_a
    nd = ks.nondimensional(p)
    W = 0.65
    v = omega(p, W)
    up, down = _at(c.up, v), _at(c.down, v)
    assert up.value == pytest.approx(v, rel=1e-12) and down.value == pytest.approx(v, rel=1e-12)
    lower = scipy_orbit(W, 1.0 + F_M, 0.0)
    upper = scipy_orbit(W, 1.0 + F_M + 4.0, 0.0)
    _, dfs = c.values("up", "dynamic_factor")
    _, dfs_d = c.values("down", "dynamic_factor")
    rng = max(dfs.max(), dfs_d.max()) - min(dfs.min(), dfs_d.min())
    _, pps = c.values("down", "dte_pp")
    rng_pp = pps.max() - pps.min()
    for pt, ref in ((up, lower), (down, upper)):
        df_ref = (ref["x_max"] - 1.0) / F_M
        assert abs(pt.quantity("dynamic_factor", "mesh") - df_ref) < 1e-6 * rng
        pp_ref = (ref["x_max"] - ref["x_min"]) * nd["b_c"]
        assert abs(pt.quantity("dte_pp", "mesh") - pp_ref) < 1e-6 * rng_pp
    assert up.meshes["mesh"]["contact"] == "no_impact" and down.meshes["mesh"]["contact"] == "single_sided"
    # the lower branch is the linear response (no contact loss below the grazing at 0.7089)
    assert lower["x_max"] - lower["x_min"] == pytest.approx(2 * ks.linear_amplitude(ZETA, F_A, W), rel=1e-8)


def test_case_a_continued_orbits_are_orbits_of_the_equation_and_stability_by_perturbation(model, case_a):
    """A continued orbit inside the loop (unstable by its multipliers) and a
    sweep point (stable): from its state the independent integration closes
    after one period; perturbed by 1e-6 the unstable one leaves (to 1e-2 in
    60 periods) and the stable one returns."""
    p, c = case_a
    jumps = {f["jump"]: f["value"] for f in c.folds if f["jump"]}
    lo_f, hi_f = jumps["down"], jumps["up"]
    mid = [q for b in c.branches for q in b["points"]
           if q.floquet and q.floquet["max_modulus"] > 1.2 and lo_f < q.value < hi_f]
    assert mid, "no unstable continued point inside the loop"
    unstable = mid[len(mid) // 2]
    stable = _at(c.down, 0.5 * (lo_f + hi_f))
    for pt, grows in ((unstable, True), (stable, False)):
        pp = p.replace(Omega=pt.value)
        W = ks.nondimensional(pp)["Omega_h"]
        x0, v0, phi = nondim_state(model, pp, pt)
        one = scipy_orbit(W, x0, v0, phi, periods=0)
        assert np.max(np.abs(one["end"] - [x0, v0])) < 1e-6
        far = scipy_orbit(W, x0 + 1e-6, v0, phi, periods=60)
        near = scipy_orbit(W, x0, v0, phi, periods=60)
        # 60 periods on (the same forcing phase): the unstable orbit left (the perturbed start
        # far from the orbit), the stable one attracts (perturbed and unperturbed starts together)
        left = float(np.max(np.abs(far["start"] - [x0, v0])))
        apart = float(np.max(np.abs(far["start"] - near["start"])))
        assert (left > 1e-2) if grows else (apart < 1e-10), (pt.value, left, apart, pt.floquet["verdict"])


def test_case_a_document_is_strict_json(case_a):
    _, c = case_a
    text = dumps(c.to_json())
    doc = loads_strict(text)
    assert doc["kind"] == "response_curve" and len(doc["up"]) == len(doc["down"]) == 17
    assert {f["jump"] for f in doc["folds"]} >= {"up", "down"}
    assert [f for f in doc["folds"] if f["jump"] == "down"][0]["quantities"]["dynamic_factor"] > 4
    assert doc["up"][0]["meshes"]["viscous"]["dynamic_factor"] is None
    assert "static mesh force is 0 N" in doc["up"][0]["meshes"]["viscous"]["undefined"]["dynamic_factor"]
    assert doc["units"]["dte_pp"] == "m" and doc["branches"] and doc["branches"][0]["points"]
    assert all(q["floquet"]["stability"] in ("stable", "unstable", "marginal") for q in doc["up"])


def test_cli_writes_json_plots_and_netcdf(tmp_path, capsys):
    run = _cli()
    out = tmp_path / "r.json"
    png, wf, nc = tmp_path / "r.png", tmp_path / "w.png", tmp_path / "r.nc"
    sets = [a for k, v in (("e_1", 1e-5), ("e_2", 0), ("e_3", 0), ("alpha_1", 0), ("alpha_2", 0), ("alpha_3", 0))
            for a in ("--set", f"{k}={v}")]
    assert run("--model", "kahraman_singh", *sets, "--param", "Omega", "--range", "1600:2000", "--points", "5",
               "--direction", "up", "--no-continuation", "--json", str(out), "--plot", str(png),
               "--waterfall", str(wf), "--out", str(nc), "--no-progress") == 0
    assert "response of kahraman_singh over Omega = 1600 .. 2000 rad/s: 5 up, 0 down" in capsys.readouterr().out
    doc = loads_strict(out.read_text())
    assert len(doc["up"]) == 5 and doc["down"] == [] and doc["folds"] == []
    assert png.stat().st_size > 10_000 and wf.stat().st_size > 10_000
    import xarray as xr
    with xr.open_dataset(nc, engine="h5netcdf") as ds:
        assert ds["dynamic_factor"].sel(sweep="up", mesh="mesh").values[0] == pytest.approx(
            doc["up"][0]["meshes"]["mesh"]["dynamic_factor"], rel=1e-12)


def test_case_a2_down_jump_is_a_turn_at_a_grazing_against_scipy(model):
    """Case A2 (F_a = 0.05): the upper branch ends where it grazes, without a
    multiplier at +1; the down sweep jumps there.  Independent check of the
    turn's place: scipy from the upper-branch state of the down sweep's
    point just above, run at 2e-3 Omega_h above the turn, stays on a
    separated motion (the upper branch), and at 2e-3 below falls to the
    linear branch (its closed-form amplitude)."""
    zeta, F_m, F_a = ks.CASES["A2"]
    p = ks.case(model, "A2")
    nd = ks.nondimensional(p)
    to_h = Z / nd["w_n"]
    c = response_curve(model, "Omega", omega(p, 0.6), omega(p, 0.9), 13, "both", base=p)
    up_folds = [f for f in c.folds if f["jump"] == "up"]
    assert len(up_folds) == 1 and up_folds[0]["value"] * to_h == pytest.approx(0.829, abs=3e-3)  # RK4: 0.829
    turns = [f for f in c.turns if f["jump"] == "down"]
    assert len(turns) == 1 and not [f for f in c.folds if f["jump"] == "down"]
    t = turns[0]["value"] * to_h
    assert t == pytest.approx(0.708, abs=3e-3)  # RK4: 0.708
    assert abs(complex(*turns[0]["multiplier"]) - 1) > 0.01
    above = min((q for q in c.down if q.value * to_h > t), key=lambda q: q.value)
    assert above.meshes["mesh"]["contact"] == "single_sided"
    x0, v0, phi = nondim_state(model, p.replace(Omega=above.value), above)
    for W, separated in ((t + 2e-3, True), (t - 2e-3, False)):
        r = scipy_orbit(W, x0, v0, phi, periods=150, zeta=zeta, F_m=F_m, F_a=F_a)
        if separated:
            assert r["x_min"] < 1.0  # leaves the drive flank: the upper branch
        else:
            assert r["x_min"] > 1.0
            assert r["x_max"] - r["x_min"] == pytest.approx(2 * ks.linear_amplitude(zeta, F_a, W), rel=1e-6)


@pytest.mark.slow
def test_paper_model_loop_folds_and_lower_branch_against_the_reference():
    """paper_4dof at J_l = 7.5e-3 over omega_s: a hysteresis loop whose two
    folds carry a multiplier at +1, each inside its sweep's jump; inside
    the loop the up sweep's point (lower branch) against the independent
    numpy/scipy model of mgtool.reference from its own static equilibrium
    (LSODA at rtol 1e-11): the dynamic factor within 1e-6 of the curve's
    range."""
    from mgtool import reference
    m = load_model("paper_4dof")
    p = m.params(J_l=7.5e-3)
    c = response_curve(m, "omega_s", 100.0, 400.0, 31, "both", base=p, workers=2)
    jumps = {f["jump"]: f for f in c.folds if f["jump"]}
    assert set(jumps) == {"up", "down"}
    assert jumps["down"]["value"] == pytest.approx(153.03, abs=0.05)
    assert jumps["up"]["value"] == pytest.approx(288.89, abs=0.05)
    for f in jumps.values():
        assert abs(complex(*f["multiplier"]) - 1) < 1e-3
    v = 220.0
    up = _at(c.up, v)
    assert up.value == pytest.approx(v) and _at(c.down, v).quantity("dynamic_factor", "mesh") > \
        up.quantity("dynamic_factor", "mesh") + 2
    ref = reference.steady_mesh_force(reference.parameters(J_l=7.5e-3, omega_s=v, T_l=p["T_l"]))
    df_ref = ref["max"] / (p["T_l"] / p["r_b2"])
    _, dfs = c.values("down", "dynamic_factor")
    rng = np.nanmax(dfs) - np.nanmin(dfs)
    assert abs(up.quantity("dynamic_factor", "mesh") - df_ref) < 1e-6 * rng


def test_a_motion_without_a_period_is_recorded_by_its_sections():
    """parametric_duffing past its period doubling (Omega = 4600 rad/s: a
    period-2 motion that settles too slowly for 300 run-in sections): the
    point is not periodic, carries no multipliers (null with the reason)
    and records 32 sections, which fall in two groups as a period-2
    attractor's do."""
    from mgtool.solve.options import SolverOptions
    from mgtool.study.response_point import Context, solve_point
    m = load_model("parametric_duffing")
    ctx = Context(m, m.params(), "Omega", SolverOptions(), 1e-8)
    pt = solve_point(ctx, 4600.0, "up")
    assert pt.status == "ok" and not pt.periodic and pt.floquet is None
    df = np.asarray(pt.sections["mesh"]["dynamic_factor"])
    assert len(df) == 32
    even, odd = df[0::2], df[1::2]
    assert np.ptp(even) < 1e-3 and np.ptp(odd) < 1e-3 and abs(even.mean() - odd.mean()) > 0.1
    doc = loads_strict(dumps(pt.as_dict()))
    assert doc["floquet"] is None and "not periodic" in doc["undefined"]["floquet"]
    assert len(doc["sections"]["mesh"]["dte"]) == 32


def test_case_a_brute_force_lands_on_the_continued_branch(model, case_a):
    """Stable continued orbits of case A (the lower branch before its fold,
    the upper after the other): a brute-force steady state at the same
    parameter, started from the sweep's point on that side (the nearest in
    parameter and response: the up sweep's on the lower branch, the down
    sweep's on the upper), is the same motion (the dynamic factor and dte_pp
    within 1e-6 of the curve's range)."""
    from mgtool.solve.options import SolverOptions
    from mgtool.study.response_point import Context, solve_point
    p, c = case_a
    ctx = Context(model, p, "Omega", SolverOptions(), 1e-8)
    _, dfs = c.values("down", "dynamic_factor")
    _, pps = c.values("down", "dte_pp")
    rng, rng_pp = np.nanmax(dfs) - np.nanmin(dfs), np.nanmax(pps) - np.nanmin(pps)
    checked = 0
    for b in c.branches:
        stable = [q for q in b["points"][1:] if q.floquet["max_modulus"] < 0.9]
        for q in stable[:2] + stable[2:][-2:]:  # both ends of the branch
            span = c.up[-1].value - c.up[0].value
            df = q.quantity("dynamic_factor", "mesh")
            start = min(c.up + c.down, key=lambda s: abs(s.value - q.value) / span
                        + abs(s.quantity("dynamic_factor", "mesh") - df) / rng)
            bf = solve_point(ctx, q.value, "check", start.dev, start.jacobian)
            assert abs(bf.quantity("dynamic_factor", "mesh") - q.quantity("dynamic_factor", "mesh")) < 1e-6 * rng
            assert abs(bf.quantity("dte_pp", "mesh") - q.quantity("dte_pp", "mesh")) < 1e-6 * rng_pp
            checked += 1
    assert checked >= 3


def test_frequency_axes_extend_linearly_past_the_points():
    """The top axes' conversion past the first and last point (the plot's
    margins) continues the end slopes, so the ticks there keep distinct
    values (clamped, they all read the end value and their labels pile up),
    and it inverts exactly."""
    from mgtool.study.response_plots import _interp
    x, y = np.array([1.0, 2.0, 4.0]), np.array([10.0, 30.0, 50.0])
    assert _interp(0.0, x, y) == pytest.approx(-10.0, abs=1e-12)  # slope 20 before the first point
    assert _interp(5.0, x, y) == pytest.approx(60.0, abs=1e-12)  # slope 10 after the last
    assert _interp(3.0, x, y) == pytest.approx(40.0, abs=1e-12)
    v = np.linspace(-1.0, 6.0, 15)
    assert np.allclose(_interp(_interp(v, x, y), y, x), v, rtol=0, atol=1e-12)
    assert len(np.unique(_interp(np.array([-1.0, 0.0, 0.5]), x, y))) == 3


def test_order_harmonics_by_recurrence_match_cos_and_sin():
    """The waterfall's cos(pi k u), sin(pi k u) built by the angle-addition
    recurrence equal the exact values at every order integrated, over many
    turns of the mesh angle (u in pitches, up to ~1e4: a long run's tooth
    index), to the rounding of the angle itself (pi k u, as the direct
    cos(pi k u) has it too); the reference reduces u modulo 2 first
    (math.fmod is exact)."""
    import casadi as ca
    from mgtool.study.response_point import _harmonics, order_indices
    orders = order_indices(0, 0)
    u = ca.SX.sym("u")
    pairs = _harmonics(u, orders)
    assert [k for k, _ in pairs] == list(orders)
    f = ca.Function("h", [u], [ca.vertcat(*[c for _, (c, s) in pairs] + [s for _, (c, s) in pairs])])
    for val in (0.0, 0.3, 1.75, 123.456, 9876.54321):
        got = np.array(f(val)).ravel()
        k = np.array(orders, float)
        r = math.fmod(val, 2.0)
        want = np.r_[np.cos(np.pi * k * r), np.sin(np.pi * k * r)]
        allowed = 1e-14 + 4 * np.r_[k, k] * np.pi * abs(val) * np.finfo(float).eps
        assert np.all(np.abs(got - want) < allowed), val
    assert [k for k, _ in _harmonics(u, (2, 4, 6))] == [2, 4, 6]


def test_context_frame_is_the_operating_point_of_each_parameter_set(model):
    """A curve's context gives the frame (operating speed, section
    coordinates, cycles) of the parameter set asked for, each value its own."""
    from mgtool.model.motor import operating_speed
    from mgtool.solve.options import SolverOptions
    from mgtool.study import response_point as rp
    base = ks.case(model, "A")
    ctx = rp.Context(model, base, "Omega", SolverOptions(), 1e-8)
    values = np.linspace(1100.0, 2900.0, 11)
    for v in values:
        p = ctx.params(v)
        w, coords, ncyc = ctx.frame(p)
        assert w == pytest.approx(operating_speed(model, p), rel=1e-15)
        assert ctx.frame(p)[0] == w and ncyc >= 1
    assert ctx.frame(ctx.params(values[0]))[0] == pytest.approx(operating_speed(model, ctx.params(values[0])))


def test_the_corrector_gives_up_on_a_residual_that_does_not_fall():
    """A corrector whose residual stays put is given up after STALLS
    stalled iterates (the caller halves the step) instead of running all
    CORRECTOR_ITERATIONS maps; one that falls is followed to convergence."""
    from mgtool.study import response_branch as rb

    class Stub:
        def __init__(self, g):
            self.g, self.calls = g, 0

        def G(self, v, jac=False):
            self.calls += 1
            return np.atleast_1d(self.g(v)), None, None

        def G_u(self):
            return np.eye(1), np.eye(1)

    B = np.eye(2)
    flat = Stub(None)
    flat.g = lambda v: 1e-3 * 0.95 ** flat.calls  # falls by 5 % an iterate, wherever the step goes
    v, its = rb._correct(flat, np.zeros(2), np.array([0.0, 1.0]), B, 1e-8)
    assert v is None and its == rb.STALLS + 1 and flat.calls == rb.STALLS + 1 < rb.CORRECTOR_ITERATIONS
    lin = Stub(lambda v: v[0] - 1e-3)  # G = u - u*: Newton lands in one step
    v, its = rb._correct(lin, np.zeros(2), np.array([0.0, 1.0]), B, 1e-8)
    assert v is not None and abs(v[0] - 1e-3) < 1e-12 and its == 2
