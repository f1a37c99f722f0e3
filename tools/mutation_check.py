"""Mutation check of the TSPDR and sweep code: does a single-line bug fail a test?

Copies the committed tree (``git archive HEAD``) to a temporary directory,
and for each mutant rewrites one module *in the copy* and runs a fast test
subset there (``PYTHONPATH=<copy>``; the copy's ``mgtool`` is imported, which
is checked before the first mutant).  The working tree is never touched.

Mutants:

* the four named in issue 13 (text patches; the check fails if one no
  longer applies, or survives):
  lead time +20 us in the critical-value search, B and D at the next velocity
  maximum, Eq. (10)'s R after P instead of after Q, the sweep grid transposed;
* generated single-node mutations (AST) in the computing functions of
  ``margins``, ``search``, ``tspdr``, ``reduce``, ``sweep``: arithmetic and
  comparison operators, ``and``/``or``, numeric constants (``n -> n + 1``,
  ``x -> 2 x``, ``0 -> 1``), constant indices (``[k] -> [k + 1]``), negation
  dropped, the two first arguments of a call swapped.  Docstrings, strings
  and error messages are not mutated.  ``--per-module N`` draws N of them per
  module (deterministic sample, ``--seed``); ``--per-module 0`` runs all.

A mutant is *killed* when the subset fails (or exceeds ``--timeout``, or the
module no longer imports), *survived* when it passes.  The report (markdown,
``--out``) lists every mutant with its outcome; the kill rate is the share of
killed among the run mutants.

Usage (from the repository root)::

    python tools/mutation_check.py --per-module 30 --out mutation_report.md   # ~40-60 min on 2 cores
    python tools/mutation_check.py --named-only                               # the four named, ~2 min
"""
from __future__ import annotations

import argparse
import ast
import copy
import os
import random
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: the fast test subset of the sweep's modules (grid, point, store)
SWEEP_TESTS = ["tests/test_sweep_values.py",
               "tests/test_cli_success.py::test_sweep_points_file_with_spectrum_and_floquet",
               "tests/test_cli_success.py::test_sweep_sample_with_plot", "tests/test_sweep.py",
               "-k", "not kill_midway and not dask_local_cluster"]

#: the steady state and its phase-by-phase integration
STEADY_TESTS = ["tests/test_mutants_steady.py", "tests/test_phaseflow.py", "tests/test_periodic.py",
                "tests/test_multistage.py", "tests/test_mutants.py", "tests/test_physics.py"]
#: the train period of a multi-mesh model
TRAIN_TESTS = ["tests/test_mutants_train_account.py", "tests/test_multistage.py", "tests/test_train_variants.py",
               "tests/test_mutants.py", "tests/test_planetary.py"]

#: per module: the functions whose bodies are mutated, the fast test subset
TARGETS = {
    "mgtool/analysis/margins.py": (
        ("MarginAnalysis.margins", "MarginAnalysis._fit", "MarginAnalysis._point", "MarginAnalysis.orbit",
         "MarginAnalysis._ramp_intervals", "MarginAnalysis._d_at", "MarginAnalysis.steady"),
        ["tests/test_margins.py", "tests/test_pinned.py::test_table2_margins_are_pinned",
         "tests/test_pinned.py::test_eta_R_applies_where_L_precedes_D", "tests/test_pinned.py::test_motion_modes_of_fig6",
         "tests/test_readings.py"]),
    "mgtool/analysis/search.py": (
        ("find_zero", "_interpolate", "_x", "_q"),
        ["tests/test_search.py", "tests/test_search_interpolation.py",
         "tests/test_cli_success.py::test_critical_narrow_range_with_plot",
         "tests/test_pinned.py::test_critical_values_are_pinned"]),
    "mgtool/analysis/tspdr.py": (
        ("evaluate", "motion_mode", "focus_split", "_eval_at", "_search_task", "critical_values",
         "count_changes", "_regimes"),
        ["tests/test_cli_success.py::test_critical_narrow_range_with_plot",
         "tests/test_pinned.py::test_critical_values_are_pinned",
         "tests/test_pinned.py::test_intersection_count_changes_and_consistency", "tests/test_margins.py"]),
    "mgtool/analysis/reduce.py": (
        ("cccoi_rm", "cap", "cpp", "partition_trajectories", "partitions", "_check_partition"),
        ["tests/test_reduce.py", "tests/test_pinned.py::test_table2_margins_are_pinned"]),
    "mgtool/study/sweep/grid.py": (
        ("Study.point_values", "Study.shape", "parse_axis", "sample_points", "parse_range", "read_points",
         "_floats"),
        SWEEP_TESTS),
    "mgtool/study/sweep/point.py": (("compute_point", "_margins"), SWEEP_TESTS),
    "mgtool/study/sweep/store.py": (("assemble", "_var_table"), SWEEP_TESTS),
    "mgtool/study/sweep/executor.py": (
        ("run_sweep", "_run_locked", "connect_dask", "_scheduler_file_address", "_probe_scheduler",
         "_check_executor"),
        SWEEP_TESTS[:-2] + ["tests/test_sweep_parts.py", "tests/test_sweep_probe.py", "tests/test_sweep_guards.py",
                            "tests/test_mutants_sweep_io.py", "-k", "not kill_midway and not dask_local_cluster"]),
    "mgtool/solve/steady.py": (
        ("steady_state", "train_section_cycles", "_periodic_over_cycles", "_analyse", "_tooth_passes",
         "periodic_extension", "_result", "_free_flight", "_slow_mode", "SteadyState.summary"),
        STEADY_TESTS),
    "mgtool/solve/phaseflow.py": (
        ("PhaseFlow.run", "PhaseFlow._integrate", "PhaseFlow._qscale", "PhaseFlow._grid", "_crossed_at_end"),
        STEADY_TESTS),
    "mgtool/solve/train.py": (("train_steady_state",), TRAIN_TESTS),
    "mgtool/model/train_period.py": (("train_cycles_limit", "TrainPeriod.as_dict", "lcm_of_periods"), TRAIN_TESTS),
    "mgtool/study/window_account.py": (
        ("WindowAccount.half_period", "WindowAccount.in_half_periods", "WindowAccount.as_dict", "window_account",
         "account_over", "required_at"),
        ["tests/test_mutants_train_account.py", "tests/test_report.py::test_page_has_every_section_and_table"]),
    "mgtool/util/jsonio.py": (
        ("_generic_reason", "_plain", "strict", "_walk", "_is_null_at", "_reject_constant", "loads_strict",
         "dumps", "write_json"),
        ["tests/test_mutants_sweep_io.py", "tests/test_json_schemas.py", "tests/test_atomic.py",
         "tests/test_hardening.py", "tests/test_hardening_leftovers.py"]),
}

#: the four mutations of issue 13: (module, original text, mutated text)
NAMED = {
    "lead time +20 us in the critical-value search": (
        "mgtool/analysis/tspdr.py", "        return ev.lead[name]\n", "        return ev.lead[name] + 2e-5\n"),
    "B and D at the next velocity maximum": (
        "mgtool/analysis/margins.py", '"D": ("double", "max", 2), "B": ("double", "max", 3)}',
        '"D": ("double", "max", 3), "B": ("double", "max", 4)}'),
    "Eq. (10): R after P instead of after Q": (
        "mgtool/analysis/margins.py", "Q is not None and e.t > Q.t), None)", "Q is not None and e.t > alt.t), None)"),
    "sweep grid transposed": (
        # the grid's points enumerated with the first axis fastest (Fortran order) instead of the last:
        # the values at each point stay right, their places in the dataset's array are transposed
        "mgtool/study/sweep/grid.py",
        "for pt in itertools.product(*[a.values for a in self.axes])]",
        "for pt in (q[::-1] for q in itertools.product(*[a.values for a in self.axes][::-1]))]"),
}
#: the subsets the named mutants run against (the CI tests that must catch them)
NAMED_TESTS = {
    "mgtool/analysis/tspdr.py": ["tests/test_pinned.py::test_critical_values_are_pinned"],
    "mgtool/analysis/margins.py": ["tests/test_pinned.py::test_table2_margins_are_pinned"],
    "mgtool/study/sweep/grid.py": ["tests/test_sweep_values.py"],
}


#: the commit checked, resolved once at the start: the mutants' sources, the
#: copy and the report are of this commit even if another lands meanwhile
COMMIT = None


def commit() -> str:
    global COMMIT
    if COMMIT is None:
        COMMIT = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                                check=True).stdout.strip()
    return COMMIT


def head_text(module: str) -> str:
    """The committed text of ``module`` (what the copy holds)."""
    return subprocess.run(["git", "show", f"{commit()}:{module}"], cwd=ROOT, capture_output=True, text=True,
                          check=True).stdout


@dataclass
class Mutant:
    module: str
    line: int
    description: str
    source: str  # the whole mutated module
    named: bool = False


# ------------------------------------------------------------------ generating mutants
_SWAP_BIN = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult,
             ast.FloorDiv: ast.Div, ast.Pow: ast.Mult, ast.Mod: ast.FloorDiv}
_SWAP_CMP = {ast.Lt: ast.LtE, ast.LtE: ast.Lt, ast.Gt: ast.GtE, ast.GtE: ast.Gt, ast.Eq: ast.NotEq,
             ast.NotEq: ast.Eq, ast.In: ast.NotIn, ast.NotIn: ast.In, ast.Is: ast.IsNot, ast.IsNot: ast.Is}


def _functions(tree, wanted):
    """The function nodes named ``f`` or ``Class.f`` in ``wanted``."""
    out = []
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name in wanted:
            out.append(node)
        elif isinstance(node, ast.ClassDef):
            for sub in node.body:
                if isinstance(sub, (ast.FunctionDef, ast.AsyncFunctionDef)) and \
                        f"{node.name}.{sub.name}" in wanted:
                    out.append(sub)
    return out


def _skip_nodes(fn):
    """Nodes inside docstrings, f-strings, raise statements (messages)."""
    skip = set()
    for node in ast.walk(fn):
        if isinstance(node, (ast.JoinedStr, ast.Raise)):
            skip.update(id(n) for n in ast.walk(node))
    return skip


def _edits(node):
    """Possible single mutations of one node: (description, function mutating a deep copy)."""
    out = []
    if isinstance(node, ast.BinOp) and type(node.op) in _SWAP_BIN:
        new = _SWAP_BIN[type(node.op)]
        out.append((f"{type(node.op).__name__} -> {new.__name__}", lambda n, new=new: setattr(n, "op", new())))
    elif isinstance(node, ast.Compare):
        for i, op in enumerate(node.ops):
            if type(op) in _SWAP_CMP:
                new = _SWAP_CMP[type(op)]
                out.append((f"{type(op).__name__} -> {new.__name__}",
                            lambda n, i=i, new=new: n.ops.__setitem__(i, new())))
    elif isinstance(node, ast.BoolOp):
        new = ast.Or if isinstance(node.op, ast.And) else ast.And
        out.append((f"{type(node.op).__name__} -> {new.__name__}", lambda n, new=new: setattr(n, "op", new())))
    elif isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.Not)):
        out.append((f"drop {type(node.op).__name__}", "unwrap"))
    elif isinstance(node, ast.Constant) and type(node.value) in (int, float) and not isinstance(node.value, bool):
        v = node.value
        if isinstance(v, int):
            nv = v + 1
        else:
            nv = 1.0 if v == 0 else 2 * v
        out.append((f"constant {v!r} -> {nv!r}", lambda n, nv=nv: setattr(n, "value", nv)))
    elif isinstance(node, ast.Call) and len(node.args) >= 2 and not any(isinstance(a, ast.Starred) for a in node.args[:2]):
        if ast.dump(node.args[0]) != ast.dump(node.args[1]):
            out.append(("swap the first two arguments",
                        lambda n: n.args.__setitem__(slice(0, 2), [n.args[1], n.args[0]])))
    return out


class _Replace(ast.NodeTransformer):
    def __init__(self, target, action):
        self.target, self.action = target, action

    def visit(self, node):
        if node is self.target:
            if self.action == "unwrap":
                return node.operand
            self.action(node)
            return node
        return super().visit(node)


def generated_mutants(module: str, functions) -> list[Mutant]:
    text = head_text(module)
    tree = ast.parse(text)
    out = []
    for fn_index, fn in enumerate(_functions(tree, set(functions))):
        skip = _skip_nodes(fn)
        body = fn.body[1:] if (fn.body and isinstance(fn.body[0], ast.Expr)
                               and isinstance(getattr(fn.body[0], "value", None), ast.Constant)) else fn.body
        nodes = [n for stmt in body for n in ast.walk(stmt) if id(n) not in skip]
        for k, node in enumerate(nodes):
            for desc, action in _edits(node):
                t2 = copy.deepcopy(tree)
                fn2 = _functions(t2, {fn.name} | {f"{c.name}.{fn.name}" for c in t2.body
                                                  if isinstance(c, ast.ClassDef)})
                fn2 = [f for f in fn2 if f.lineno == fn.lineno][0]
                body2 = fn2.body[1:] if body is not fn.body else fn2.body
                skip2 = _skip_nodes(fn2)
                nodes2 = [n for stmt in body2 for n in ast.walk(stmt) if id(n) not in skip2]
                target = nodes2[k]
                _Replace(target, action).visit(t2)
                try:
                    src = ast.unparse(ast.fix_missing_locations(t2))
                except Exception:  # noqa: BLE001 - an edit that cannot be written is skipped
                    continue
                line = text.splitlines()[node.lineno - 1].strip()
                out.append(Mutant(module, node.lineno, f"{fn.name}: {desc} in `{line[:70]}`", src))
    return out


def named_mutants() -> list[Mutant]:
    out = []
    for name, (module, old, new) in NAMED.items():
        text = head_text(module)
        if text.count(old) != 1:
            raise SystemExit(f"named mutation {name!r}: the text {old!r} occurs {text.count(old)} times "
                             f"in {module}; update tools/mutation_check.py")
        line = text[: text.index(old)].count("\n") + 1
        out.append(Mutant(module, line, name, text.replace(old, new), named=True))
    return out


# ------------------------------------------------------------------ running
def make_copy() -> Path:
    tmp = Path(tempfile.mkdtemp(prefix="mgtool-mutants-"))
    arch = subprocess.run(["git", "archive", "--format=tar", commit()], cwd=ROOT, capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", str(tmp)], input=arch.stdout, check=True)
    (tmp / "mgtool" / "models").symlink_to(tmp / "models", target_is_directory=True)
    env = _env(tmp)
    where = subprocess.run([sys.executable, "-c", "import mgtool, mgtool.models.paper_4dof as m; "
                            "print(mgtool.__file__); print(m.__file__)"],
                           cwd=tmp, env=env, capture_output=True, text=True, check=True).stdout.split()
    if not all(Path(w).resolve().is_relative_to(tmp.resolve()) for w in where):
        raise SystemExit(f"the copy's mgtool is not the one imported: {where}")
    print(f"copy of {commit()[:10]} in {tmp}; imports {where[0]}", flush=True)
    return tmp


def _env(tmp):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(tmp) + os.pathsep + env.get("PYTHONPATH", "")
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


def run_tests(tmp: Path, tests, timeout: float) -> tuple[str, float, str]:
    t0 = time.perf_counter()
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "--no-header", *tests]
    try:
        r = subprocess.run(cmd, cwd=tmp, env=_env(tmp), capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return "killed (timeout)", time.perf_counter() - t0, ""
    tail = (r.stdout.strip().splitlines() or [""])[-1]
    if r.returncode == 0:
        return "survived", time.perf_counter() - t0, tail
    if r.returncode == 5:
        return "error (no tests ran)", time.perf_counter() - t0, tail
    first = next((ln for ln in r.stdout.splitlines() if ln.startswith(("FAILED", "ERROR"))), tail)
    return "killed", time.perf_counter() - t0, first[:160]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-module", type=int, default=30, help="generated mutants per module (0: all)")
    ap.add_argument("--seed", type=int, default=13)
    ap.add_argument("--modules", nargs="*", default=list(TARGETS))
    ap.add_argument("--named-only", action="store_true")
    ap.add_argument("--timeout", type=float, default=300.0, help="s per mutant")
    ap.add_argument("--out", default="mutation_report.md")
    ap.add_argument("--keep", action="store_true", help="keep the temporary copy")
    ap.add_argument("--rerun", metavar="REPORT.md",
                    help="run again only the generated mutants that survived in an earlier report")
    args = ap.parse_args(argv)
    mutants = named_mutants()
    counts = {}
    if args.rerun:
        survived = set()
        for ln in Path(args.rerun).read_text().splitlines():
            cells = [c.strip() for c in ln.strip("|").split(" | ")]
            if len(cells) >= 2 and cells[1] == "survived" and "**named**" not in cells[0]:
                mod_line, desc = cells[0].split(" ", 1)
                survived.add((mod_line.split(":")[0], desc.replace("\\|", "|")))
        for mod in sorted({m for m, _ in survived}):
            allm = generated_mutants(mod, TARGETS[mod][0])
            counts[mod] = len(allm)
            mutants += [m for m in allm if (m.module, m.description) in survived]
        print(f"{len(survived)} survivors in {args.rerun}, {len(mutants) - len(NAMED)} found again", flush=True)
    elif not args.named_only:
        rng = random.Random(args.seed)
        picks = []
        for mod in args.modules:
            allm = generated_mutants(mod, TARGETS[mod][0])
            counts[mod] = len(allm)
            picks.append(allm if args.per_module <= 0 or len(allm) <= args.per_module else
                         sorted(rng.sample(allm, args.per_module), key=lambda m: m.line))
        # round robin over the modules: a run stopped early still covers all of them
        for i in range(max(map(len, picks), default=0)):
            mutants += [p[i] for p in picks if i < len(p)]
    tmp = make_copy()
    t_base = 0.0
    for mod in sorted({m.module for m in mutants}):  # each subset exactly as its mutants run it
        for tests in {tuple(TARGETS[mod][1])} | ({tuple(NAMED_TESTS[mod])} if mod in NAMED_TESTS else set()):
            base = run_tests(tmp, list(tests), 1800)
            t_base += base[1]
            if base[0] != "survived":
                raise SystemExit(f"the unmutated copy fails the test subset of {mod}: {base}")
    print(f"unmutated subsets pass ({t_base:.0f} s); {len(mutants)} mutants", flush=True)
    rows, t_all = [], time.perf_counter()
    try:
        for i, m in enumerate(mutants):
            path = tmp / m.module
            orig = path.read_text()
            path.write_text(m.source)
            tests = NAMED_TESTS[m.module] if m.named else TARGETS[m.module][1]
            try:
                outcome, dt, detail = run_tests(tmp, tests, args.timeout)
            finally:
                path.write_text(orig)
            rows.append((m, outcome, dt, detail))
            write_report(rows, counts, args, time.perf_counter() - t_all, quiet=True)
            print(f"[{i + 1}/{len(mutants)}] {outcome:17s} {dt:6.1f} s  {m.module}:{m.line} {m.description}",
                  flush=True)
    finally:
        if not args.keep:
            shutil.rmtree(tmp, ignore_errors=True)
    write_report(rows, counts, args, time.perf_counter() - t_all)
    named_ok = all(o.startswith("killed") for m, o, _, _ in rows if m.named)
    return 0 if named_ok else 1


def write_report(rows, counts, args, wall, quiet=False):
    gen = [r for r in rows if not r[0].named]
    killed = [r for r in gen if r[1].startswith("killed")]
    lines = ["# Mutation check", "",
             f"Committed tree ({commit()[:10]}), {len(rows)} mutants, wall time {wall / 60:.1f} min; "
             f"generated mutants per module: {args.per_module or 'all'} of "
             + ", ".join(f"{Path(k).name} {v}" for k, v in counts.items()) + f" (seed {args.seed}).", ""]
    if gen:
        lines.append(f"**Kill rate (generated): {len(killed)}/{len(gen)} = {100 * len(killed) / len(gen):.1f} %**")
        for mod in args.modules:
            g = [r for r in gen if r[0].module == mod]
            if g:
                k = sum(r[1].startswith("killed") for r in g)
                lines.append(f"* {mod}: {k}/{len(g)}")
        lines.append("")
    lines += ["| mutant | outcome | time (s) | first failing test |", "|---|---|---|---|"]
    for m, o, dt, detail in rows:
        desc = ("**named**: " if m.named else "") + m.description.replace("|", "\\|")
        lines.append(f"| {m.module}:{m.line} {desc} | {o} | {dt:.0f} | {detail.replace('|', '/')} |")
    Path(args.out).write_text("\n".join(lines) + "\n")
    if not quiet:
        print("\n".join(lines[:12]))


if __name__ == "__main__":
    sys.exit(main())
