"""Command line: ``mgtool simulate | margins | critical | modal | spectrum |
sweep | periodic | continue``.

Exit codes: 0 success, 2 bad input (parameter, range, model, option),
1 a computation that failed (the message says where and what to try).
Every number printed or written is SI; JSON files carry a ``units`` table.
"""
from __future__ import annotations

import argparse
import sys

from .errors import MgtoolError, ModelError, OperatingPointError, ParameterError, SearchError
from .params import parse_assignments

BAD_INPUT = (ParameterError, ModelError, OperatingPointError, SearchError, ValueError)


def _common(sp):
    sp.add_argument("--model", default="paper_4dof",
                    help="model name in mgtool.models or path to a .py file (default paper_4dof)")
    sp.add_argument("--params", metavar="FILE.toml", help="parameter file ([params] table, SI units)")
    sp.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="override a parameter (SI units); repeatable")
    sp.add_argument("--json", metavar="PATH", help="write results as JSON ('-' for stdout)")
    sp.add_argument("--rtol", type=float, default=1e-10, help="integrator relative tolerance")
    sp.add_argument("--atol", type=float, default=1e-10, help="integrator absolute tolerance (scaled states)")
    sp.add_argument("--method", choices=("cvodes", "idas"), default="cvodes", help="SUNDIALS integrator")


def parse_pair(text: str, option: str = "--range") -> tuple[float, float]:
    """``LO:HI`` of a command-line option as two floats (SI)."""
    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise ParameterError(f"{option} expects LO:HI, got {text!r}") from None
    return lo, hi


def _setup(args):
    from .loading import load_model
    from .simulate import SolverOptions
    model = load_model(args.model)
    p = model.default_params()
    if args.params:
        p = p.load(args.params)
    if args.set:
        p = p.replace(**parse_assignments(args.set))
    opts = SolverOptions(method=args.method, rtol=args.rtol, atol=args.atol)
    return model, p, opts


def cmd_simulate(args):
    from .report import plot_steady, steady_dict, write_json
    from .simulate import steady_state
    model, p, opts = _setup(args)
    ss = steady_state(model, p, opts, analyse_periods=args.cycles)
    data = steady_dict(model, ss)
    st = data["steady_state"]
    op = data["operating_point"]
    print(f"model {model.name}: omega_m = {op['omega_m']:.6f} rad/s, f_mesh = {op['f_mesh']:.4f} Hz"
          + (f", slip = {op['slip']:.6f}" if op.get("slip") is not None else ""))
    print(f"steady state: {ss.solution.message}")
    mf = st["mesh_force"]
    print(f"mesh force [N]: min {mf['min']:.6g}  max {mf['max']:.6g}  mean {mf['mean']:.6g}  "
          f"rms {mf['rms']:.6g}; separation: {'yes' if st['separation'] else 'no'}")
    print(f"events in the analysed cycle(s): {len(data['events'])}; wall time "
          f"{data['solver']['wall_time']:.3f} s, {data['solver']['steps']} CVODES steps")
    if args.json:
        write_json(data, args.json)
    if args.plot:
        plot_steady(model, ss, args.plot)
        print(f"plot written to {args.plot}")
    if args.save_params:
        p.save(args.save_params)
    return 0 if ss.periodic else 1


def build_parser():
    ap = argparse.ArgumentParser(prog="mgtool", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    sp = sub.add_parser("simulate", help="steady-state motion with every mode change located")
    _common(sp)
    sp.add_argument("--plot", metavar="PATH.png", help="phase orbit of the reduced twist and mesh force")
    sp.add_argument("--cycles", type=int, default=3, help="mesh cycles analysed after the run-in (default 3)")
    sp.add_argument("--save-params", metavar="FILE.toml", help="write the parameter set used")
    sp.set_defaults(func=cmd_simulate)
    for extra in _EXTRA_COMMANDS:
        extra(sub, _common)
    return ap


_EXTRA_COMMANDS = []


def register(fn):
    """Decorator for modules that add sub-commands (margins, modal, ...)."""
    _EXTRA_COMMANDS.append(fn)
    return fn


def main(argv=None) -> int:
    from . import cli_extra  # noqa: F401  (registers further sub-commands)
    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        return args.func(args)
    except BAD_INPUT as e:
        print(f"mgtool: error: {e}", file=sys.stderr)
        return 2
    except MgtoolError as e:
        print(f"mgtool: failed: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
