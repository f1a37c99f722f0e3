"""Multi-stage gear trains: gear data, the train period, per-mesh results.

Independent references: the train period by brute force over tooth passes
(integer arithmetic), the static mesh forces from the torque balance by
hand (T_l / r_b through the train), a hand-built M/K eigenproblem (numpy),
the energy balance, and a plain DFT of the resampled force.
"""
from __future__ import annotations

import json
import math
from fractions import Fraction

import numpy as np
import pytest
from numpy.testing import assert_allclose

from mgtool import MgtoolError, ModelBuilder, ModelError, Parameter, ParameterError, load_model
from mgtool.cli import main
from mgtool.analysis.modal import modal_analysis, static_mesh_forces
from mgtool.analysis.stiffness_levels import stiffness_combinations
from mgtool.model import constant_stiffness, trapezoidal_stiffness, lcm_of_periods
from mgtool.io.documents import steady_dict
from mgtool.analysis.orders import order_spectrum
from mgtool.analysis.spectrum import resample
from mgtool.solve.train import train_steady_state

POS = dict(lower=0.0, lower_open=True)


@pytest.fixture(scope="module")
def reducer():
    """The shipped two-stage reducer with the motor at prescribed speed."""
    return load_model("two_stage_reducer", drive="speed")


@pytest.fixture(scope="module")
def reducer_steady(reducer):
    return train_steady_state(reducer, reducer.default_params())


def base_radii(p):
    c = math.cos(p["alpha"]) / 2
    return (p["z_1"] * p["module_1"] * c, p["z_2"] * p["module_1"] * c,
            p["z_3"] * p["module_2"] * c, p["z_4"] * p["module_2"] * c)


def static_forces_by_hand(p):
    """Mesh forces of the rigid train: T_l through the output shaft and
    wheel 2 (F2 = T_l / r_b4), then through the intermediate shaft
    (F1 r_b2 = F2 r_b3)."""
    r1, r2, r3, r4 = base_radii(p)
    F2 = p["T_l"] / r4
    return {"mesh1": F2 * r3 / r2, "mesh2": F2}


# ------------------------------------------------------------------ train period
def brute_force_cycles(teeth):
    """Smallest number N of tooth passes of mesh 1 after which every mesh of a
    chain of stages (z_a1, z_b1, z_a2, z_b2, ...) has made a whole number of
    tooth passes; returns the tooth passes of every mesh.  The driving gear of
    stage j turns N / z_b(j-1) ... revolutions: integer arithmetic only."""
    stages = list(zip(teeth[0::2], teeth[1::2]))
    for N in range(1, 100000):
        passes, num, den, ok = [N], N, 1, True
        for j in range(1, len(stages)):
            num, den = num * stages[j][0], den * stages[j - 1][1]  # passes of mesh j = N prod(z_a)/prod(z_b)
            if num % den:
                ok = False
                break
            passes.append(num // den)
        if ok:
            return passes
    raise AssertionError("no period below 100000 passes")


@pytest.mark.parametrize("teeth", [(20, 30, 23, 46), (17, 31, 13, 29), (20, 40, 20, 40), (19, 23, 29, 31),
                                   (25, 50, 10, 30), (13, 27, 11, 41), (30, 20, 46, 23)])
def test_train_period_is_exact_against_brute_force(reducer, teeth):
    z = dict(zip(("z_1", "z_2", "z_3", "z_4"), map(float, teeth)))
    p = reducer.params(**z)
    w = p["Omega"]
    tp = reducer.train_period(p, w)
    passes = brute_force_cycles(teeth)
    assert tp.rational and tp.cycles == {"mesh1": passes[0], "mesh2": passes[1]}
    assert tp.section_mesh == 0 and tp.section_cycles == passes[0]
    f1 = teeth[0] * w / (2 * math.pi)  # pinion 1 turns with the motor
    assert_allclose(tp.seconds, passes[0] / f1, rtol=1e-14)
    # every body turns an exact number of (fractional) revolutions
    assert tp.revolutions["pinion1"] == Fraction(passes[0], teeth[0])
    assert tp.revolutions["wheel1"] == tp.revolutions["pinion2"] == Fraction(passes[0], teeth[1])
    assert tp.revolutions["load"] == Fraction(passes[1], teeth[3])
    assert tp.phase_drift < 1e-9 and tp.too_long == (max(passes) > 200)


def test_train_period_of_the_issue_is_one_intermediate_revolution(reducer):
    p = reducer.default_params()
    tp = reducer.train_period(p, p["Omega"])
    assert tp.cycles == {"mesh1": 30, "mesh2": 23} and tp.revolutions["wheel1"] == 1
    assert tp.note == "" and not tp.too_long
    d = json.loads(json.dumps(tp.as_dict(), allow_nan=False))
    assert d["cycles"] == {"mesh1": 30, "mesh2": 23} and d["seconds"] == pytest.approx(2 * math.pi / 100.0)


def test_train_period_too_long_says_so(reducer):
    p = reducer.params(z_1=17.0, z_2=211.0, z_3=13.0, z_4=29.0)
    tp = reducer.train_period(p, p["Omega"])
    assert tp.too_long and tp.cycles["mesh1"] == 211
    assert "211 cycles of mesh 'mesh1'" in tp.note and "more than 200" in tp.note
    with pytest.raises(MgtoolError, match="211 cycles"):
        train_steady_state(reducer, p)


def test_a_section_that_is_not_a_whole_train_period_is_refused(reducer):
    """After fewer cycles than the train period the other mesh is in
    another stiffness phase: the motion does not return to that section,
    so such a section is refused; the too-long message offers the period."""
    from mgtool.solve.steady import steady_state, train_section_cycles
    p = reducer.default_params()
    w = p["Omega"]
    assert train_section_cycles(reducer, p, w, 60) == 60  # two train periods
    for n in (1, 23, 31):
        with pytest.raises(MgtoolError, match=f"section_cycles = {n} is not a whole multiple of the train "
                                              f"period \\(30 cycles"):
            steady_state(reducer, p, section_cycles=n)
    q = reducer.params(z_1=17.0, z_2=211.0, z_3=13.0, z_4=29.0)
    with pytest.raises(MgtoolError, match="section_cycles=211 to steady_state"):
        train_section_cycles(reducer, q, q["Omega"])


def test_single_mesh_gives_one_cycle():
    m = load_model("paper_4dof")
    p = m.default_params()
    tp = m.train_period(p, 150.0)
    assert tp.cycles == {"mesh": 1} and tp.section_cycles == 1
    assert_allclose(tp.seconds, 1.0 / m.mesh_frequency(p, 150.0), rtol=1e-15)
    # the paper gives only z_1 and the radii: z_2 = 25 * 56.38 / 46.98 = 30.002 -> 30 (assumed)
    assert m.tooth_counts(p) == [(25, 30)]


def test_lcm_of_periods_examples():
    assert lcm_of_periods([Fraction(20), Fraction(46, 3)]) == Fraction(3, 2)
    assert lcm_of_periods([Fraction(7)]) == Fraction(1, 7)
    with pytest.raises(ValueError):
        lcm_of_periods([Fraction(0)])


def three_stage(teeth=(20, 40, 20, 40, 20, 40)):
    """Motor at prescribed speed -- three stages -- load (constant torque):
    ``models/three_stage.py`` with a short train period by default."""
    from mgtool.models.three_stage import build
    return build(teeth)


def test_three_stage_period_steady_state_and_three_meshes(tmp_path):
    m = three_stage()
    p = m.default_params()
    assert [mm.name for mm in m.meshes] == ["stage1", "stage2", "stage3"]
    tp = m.train_period(p, p["Omega"])
    assert list(tp.cycles.values()) == brute_force_cycles((20, 40, 20, 40, 20, 40)) == [4, 2, 1]
    q = m.params(z_3=23.0, z_4=46.0, z_5=19.0, z_6=57.0)
    assert list(m.train_period(q, 100.0).cycles.values()) == brute_force_cycles((20, 40, 23, 46, 19, 57))
    ss = train_steady_state(m, p)
    assert ss.periodic
    data = steady_dict(m, ss)
    meshes = data["steady_state"]["meshes"]
    assert list(meshes) == ["stage1", "stage2", "stage3"]
    # torque through the train: F3 = T_l / r_b6, F2 = F3 r_b5 / r_b4, F1 = F2 r_b3 / r_b2
    r = [p[f"z_{i + 1}"] * p["module"] * 0.5 * math.cos(math.radians(20)) for i in range(6)]
    F3 = p["T_l"] / r[5]
    want = {"stage3": F3, "stage2": F3 * r[4] / r[3], "stage1": F3 * r[4] / r[3] * r[2] / r[1]}
    for name, F in want.items():
        assert not meshes[name]["separation"]
        assert_allclose(meshes[name]["force"]["mean"], F, rtol=1e-9)
        assert_allclose(meshes[name]["static_force"], F, rtol=1e-12)
        assert any(e["kind"] == f"{name}_force_max" for e in meshes[name]["events"])


# ------------------------------------------------------------------ steady state, balance
def test_mean_force_of_every_mesh_is_static_over_a_train_period(reducer, reducer_steady):
    ss, p = reducer_steady, reducer.default_params()
    assert ss.periodic
    span = ss.solution.t[-1] - ss.solution.t[0]
    tp = reducer.train_period(p, ss.operating_speed)
    assert_allclose(span, tp.seconds, rtol=1e-9)  # one whole train period analysed
    want = static_forces_by_hand(p)
    got = static_mesh_forces(reducer, p)
    for name, F in want.items():
        s = ss.summary(mesh=name)
        assert not s["separation"]
        assert_allclose(s["mean"], F, rtol=1e-9)
        assert_allclose(got[name], F, rtol=1e-12)
        assert s["min"] < F < s["max"] and s["rms"] > F


def test_plain_steady_state_analyses_a_train_period(reducer):
    """``steady_state`` takes the train period (30 cycles of mesh1) as its
    section by itself: Newton shooting over one train period."""
    from mgtool import steady_state
    p = reducer.default_params()
    ss = steady_state(reducer, p, max_periods=200)
    span = ss.solution.t[-1] - ss.solution.t[0]
    n = span / reducer.train_period(p, ss.operating_speed).seconds
    assert ss.periodic and n >= 1 and abs(n - round(n)) < 1e-9
    assert_allclose(ss.summary(mesh="mesh2")["mean"], static_forces_by_hand(p)["mesh2"], rtol=1e-9)


def test_power_balance_with_prescribed_motor_speed(reducer, reducer_steady):
    """mean(power_external - power_dissipated + power_parametric) = 0 over a
    train period: the work of the torque that holds the motor speed is in
    power_external (it was missing: -2250 W external against 0.17 W dissipated)."""
    ss, p = reducer_steady, reducer.default_params()
    M = ss.means
    assert M["power_dissipated"] > 0
    gross = p["T_l"] * p["Omega"] * (p["z_1"] * p["z_3"]) / (p["z_2"] * p["z_4"])  # load power, 2250 W
    resid = M["power_external"] - M["power_dissipated"] + M["power_parametric"]
    assert abs(resid) < 1e-6 * M["power_dissipated"] and abs(resid) < 1e-12 * gross
    sol = ss.solution
    y = sol.outputs(["power_constraint", "power_applied", "power_external"])
    assert_allclose(y["power_external"], y["power_constraint"] + y["power_applied"], rtol=1e-12)
    assert_allclose(np.trapezoid(y["power_constraint"], sol.t) / (sol.t[-1] - sol.t[0]), gross, rtol=1e-3)


def test_steady_dict_per_mesh_table_and_strict_json(reducer, reducer_steady, tmp_path):
    from mgtool.io.documents import plot_steady, write_json
    p = reducer.default_params()
    data = steady_dict(reducer, reducer_steady)
    st = data["steady_state"]
    assert st["mesh_force"]["mean"] == st["meshes"]["mesh1"]["force"]["mean"]  # first mesh kept
    assert st["train_period"]["cycles"] == {"mesh1": 30, "mesh2": 23}
    assert_allclose(st["meshes"]["mesh2"]["force"]["mean"], static_forces_by_hand(p)["mesh2"], rtol=1e-9)
    n_own = {k: len(v["events"]) for k, v in st["meshes"].items()}
    assert all(n > 0 for n in n_own.values()) and sum(n_own.values()) <= len(data["events"])
    assert all("mesh1" not in e["kind"] for e in st["meshes"]["mesh2"]["events"])
    # K and L markers go to their own mesh: 30 of each for mesh1, 23 for mesh2
    kinds = lambda name, k: sum(e["kind"] == k for e in st["meshes"][name]["events"])  # noqa: E731
    assert (kinds("mesh1", "K"), kinds("mesh2", "K"), kinds("mesh1", "L"), kinds("mesh2", "L")) == (30, 23, 30, 23)
    path = tmp_path / "s.json"
    write_json(data, path)
    json.loads(path.read_text(), parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
    plot_steady(reducer, reducer_steady, tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 10000


def test_order_spectrum_labels_and_mean(reducer, reducer_steady):
    p = reducer.default_params()
    sp = order_spectrum(reducer, reducer_steady, "mesh2", n_orders=6, grid_points=512)
    assert sp.train_periods == 1 and sp.mesh_cycles == {"mesh1": 30, "mesh2": 23}
    assert sp.shaft_revolutions["intermediate_shaft"] == 1
    assert_allclose(sp.mean, static_forces_by_hand(p)["mesh2"], rtol=1e-9)
    assert_allclose(sp.frequency("mesh2"), 23 * 100.0 / (2 * math.pi), rtol=1e-9)
    assert sp.label(23) == "1 f_mesh2" and sp.label(30) == "1 f_mesh1" and sp.label(46) == "2 f_mesh2"
    assert sp.label(45) == "2 f_mesh2 - 1 f_intermediate_shaft" and sp.label(7) == "1 f_mesh1 - 1 f_mesh2"
    assert sp.orders(30)["mesh2"] == Fraction(30, 23)
    assert_allclose(sp.harmonics(3), sp.amplitudes[[23, 46, 69]])
    # against a plain DFT of the force resampled uniformly over the span
    sol = reducer_steady.solution
    N = 30 * 512
    tu = sol.t[0] + np.arange(N) * (sol.t[-1] - sol.t[0]) / N
    F = resample(sol, tu, ("mesh2_force",))["mesh2_force"]
    c = np.fft.rfft(F) / N
    top = sp.amplitudes[1:].max()
    for line in (23, 30, 46, 115):
        assert abs(2 * abs(c[line]) - sp.amplitudes[line]) < 5e-3 * top
    with pytest.raises(ParameterError, match="meshes: mesh1, mesh2"):
        order_spectrum(reducer, reducer_steady, "gear")


# ------------------------------------------------------------------ modal
def test_modal_per_mesh_levels_against_hand_built_eigenproblem(reducer):
    p = reducer.default_params()
    r1, r2, r3, r4 = base_radii(p)
    J = np.array([p["J_1"], p["J_2"], p["J_3"], p["J_4"], p["J_l"]])
    for spec, (k1, k2) in (("mesh1=single,mesh2=double", (p["k_min_1"], p["k_max_2"])),
                           ("mesh1=double,mesh2=single", (p["k_max_1"], p["k_min_2"]))):
        K = np.zeros((5, 5))
        K[0, 0] += p["k_s1"]  # input shaft to the motor, whose speed is prescribed
        for (i, j), (ra, rb, k) in (((0, 1), (r1, r2, k1)), ((2, 3), (r3, r4, k2))):
            K[np.ix_([i, j], [i, j])] += k * np.array([[ra * ra, -ra * rb], [-ra * rb, rb * rb]])
        for i, j, k in ((1, 2, p["k_s2"]), (3, 4, p["k_s3"])):
            K[np.ix_([i, j], [i, j])] += k * np.array([[1, -1], [-1, 1]])
        w2 = np.sort(np.linalg.eigvals(np.linalg.solve(np.diag(J), K)).real)
        res = modal_analysis(reducer, p, spec)
        assert res.linearisation.stiffness == (k1, k2)
        assert_allclose(res.linearisation.K, K, rtol=1e-12, atol=1e-12 * np.abs(K).max())
        assert_allclose(res.frequencies, np.sqrt(w2) / (2 * math.pi), rtol=1e-10)
    assert stiffness_combinations(reducer) == ["mesh1=single,mesh2=single", "mesh1=single,mesh2=double",
                                               "mesh1=double,mesh2=single", "mesh1=double,mesh2=double"]


def test_cli_modal_per_mesh(tmp_path, capsys):
    out = tmp_path / "m.json"
    assert main(["modal", "--model", "two_stage_reducer", "--stiffness", "mesh2=double",
                 "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    p = load_model("two_stage_reducer").default_params()
    assert d["stiffness_spec"] == "mesh1=mean,mesh2=double"
    assert d["stiffness_by_mesh"]["mesh2"] == p["k_max_2"]
    assert_allclose(d["stiffness_by_mesh"]["mesh1"], d["stiffness_levels_by_mesh"]["mesh1"]["mean"])
    assert main(["modal", "--model", "two_stage_reducer", "--stiffness-grid", "single,double",
                 "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert [c["stiffness_spec"] for c in d["combinations"]][1] == "mesh1=single,mesh2=double"
    assert main(["modal", "--model", "two_stage_reducer", "--stiffness", "mesh3=single"]) == 2
    assert "meshes: mesh1, mesh2" in capsys.readouterr().err


# ------------------------------------------------------------------ bad gear data
def _pair(**mesh):
    b = ModelBuilder("pair", [Parameter("k", "N/m", 1e8, **POS)])
    b.body("pinion", 1e-3)
    b.body("wheel", 2e-3)
    args = dict(r_a=0.04, r_b=0.06, teeth=20, teeth_b=None)
    args.update(mesh)
    b.mesh("gears", "pinion", "wheel", args["r_a"], args["r_b"], args["teeth"], constant_stiffness(b.p["k"]),
           0.0, teeth_b=args["teeth_b"])
    return b.build()


@pytest.mark.parametrize("mesh, message", [
    (dict(teeth_b=25), r"r_b / r_a = 0.06 / 0.04 = 1.5 differs from the tooth ratio z_b / z_a = 25 / 20 = 1.25"),
    (dict(teeth=0), r"tooth count teeth = 0 is outside the allowed range \[1, inf\)"),
    (dict(teeth=-3), r"tooth count teeth = -3 is outside"),
    (dict(teeth=20.5), r"tooth count teeth = 20.5 must be a whole number"),
    (dict(teeth_b=0), r"teeth_b = 0 is outside"),
    (dict(teeth_b=30.4), r"teeth_b = 30.4 must be a whole number"),
    (dict(r_b=0.0613), r"teeth \* r_b / r_a = 20 \* 0.0613 / 0.04 = 30.65 is not a whole number"),
    (dict(r_a=-0.04), r"base radius r_a = -0.04 m is outside"),
])
def test_bad_gear_data_is_a_clear_error(mesh, message):
    with pytest.raises(ModelError, match=message):
        _pair(**mesh)


def test_derived_tooth_count_and_matching_ratio_are_accepted():
    m = _pair()
    assert m.tooth_counts(m.default_params()) == [(20, 30)]
    m = _pair(teeth_b=30, r_b=0.06001)  # within 1e-3 relative: accepted
    assert m.tooth_counts(m.default_params()) == [(20, 30)]


def test_bad_gear_data_from_parameters_checked_when_bound():
    pars = [Parameter("z_a", "1", 20.0, lower=0.0), Parameter("z_b", "1", 30.0, lower=0.0),
            Parameter("r_b", "m", 0.06, **POS), Parameter("eps", "1", 1.6, lower=0.0, upper=5.0)]
    b = ModelBuilder("symbolic_pair", pars)
    P = b.p
    b.body("pinion", 1e-3, kinematic_speed=100.0)
    b.body("wheel", 2e-3)
    b.mesh("gears", "pinion", "wheel", 0.04, P["r_b"], P["z_a"], trapezoidal_stiffness(1e8, 2e8, P["eps"]),
           10.0, 1e-4, teeth_b=P["z_b"])
    b.torque("load", "wheel", lambda w: -5.0)
    m = b.build()
    p = m.default_params()
    assert m.train_period(p, 100.0).cycles == {"gears": 1}
    with pytest.raises(ModelError, match="differs from the tooth ratio z_b / z_a = 46 / 20"):
        m.params(z_b=46.0)
    bad = p.replace(z_b=46.0)  # a set built around the model's checks ...
    with pytest.raises(ModelError, match="differs from the tooth ratio"):
        m.train_period(bad, 100.0)  # ... is caught when the period is asked for
    with pytest.raises(ModelError, match="tooth count teeth = 20.5 must be a whole number"):
        m.check_params(p.replace(z_a=20.5))
    with pytest.raises(ModelError, match=r"epsilon \(contact ratio\) = 1.9 is outside the allowed range \(1, 1.88\)"):
        m.params(eps=1.9)
    from mgtool.analysis.modal import linearise
    with pytest.raises(ModelError, match="epsilon"):
        linearise(m, p.replace(eps=0.5))


@pytest.mark.parametrize("build, message", [
    (lambda b: b.body("x", 0.0), r"body 'x': inertia = 0 kg m\^2 is outside the allowed range \(0, inf\)"),
    (lambda b: b.body("x", -1e-3), r"body 'x': inertia = -0.001"),
    (lambda b: b.shaft("s", "a", "b", -1.0, 0.0), r"shaft 's': stiffness = -1 N m/rad is outside .*\[0, inf\)"),
    (lambda b: b.shaft("s", "a", "b", 1e4, -0.5), r"shaft 's': damping = -0.5 N m s/rad"),
    (lambda b: b.mesh("m", "a", "b", 0.04, 0.04, 20, constant_stiffness(1e8), -3.0), r"mesh 'm': damping = -3"),
    (lambda b: b.mesh("m", "a", "b", 0.04, 0.04, 20, constant_stiffness(1e8), 0.0, -1e-4),
     r"mesh 'm': backlash = -0.0001 m"),
    (lambda b: trapezoidal_stiffness(1e8, 2e8, 2.0), r"epsilon \(contact ratio\) = 2 is outside .*\(1, 1.88\)"),
    (lambda b: trapezoidal_stiffness(1e8, 2e8, 1.0), r"epsilon \(contact ratio\) = 1 is outside"),
    (lambda b: trapezoidal_stiffness(1e8, 2e8, 1.7, ramp=0.2), r"= 1.7 is outside the allowed range \(1, 1.6\)"),
    (lambda b: trapezoidal_stiffness(2e8, 1e8, 1.5), r"k_max - k_min = -1e\+08 N/m"),
    (lambda b: trapezoidal_stiffness(-1e8, 2e8, 1.5), r"k_min = -1e\+08 N/m"),
    (lambda b: constant_stiffness(0.0), r"constant_stiffness: k = 0 N/m"),
])
def test_bad_literal_values_are_clear_errors(build, message):
    b = ModelBuilder("lits", [])
    b.body("a", 1e-3)
    b.body("b", 1e-3)
    with pytest.raises(ModelError, match=message):
        build(b)


BAD_MODEL = '''
from mgtool.model import ModelBuilder, constant_stiffness
def build():
    b = ModelBuilder("bad_reducer", [])
    b.body("pinion", 1e-3, kinematic_speed=100.0)
    b.body("wheel", 4e-3)
    b.mesh("stage1", "pinion", "wheel", 0.04, 0.08, 20, constant_stiffness(1e8), 100.0, teeth_b={teeth_b})
    b.torque("load", "wheel", lambda w: -5.0)
    return b.build()
'''


@pytest.mark.parametrize("teeth_b, message", [(30, "differs from the tooth ratio z_b / z_a = 30 / 20"),
                                              (0, "teeth_b = 0 is outside"),
                                              (39.5, "teeth_b = 39.5 must be a whole number")])
def test_cli_bad_gear_model_file_exit_2(tmp_path, capsys, teeth_b, message):
    path = tmp_path / f"bad_gears_{str(teeth_b).replace('.', '_')}.py"
    path.write_text(BAD_MODEL.format(teeth_b=teeth_b))
    assert main(["modal", "--model", str(path)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
