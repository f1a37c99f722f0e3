"""Command line: ``mgtool simulate | margins | critical | modal | spectrum |
sweep | periodic | continue``.

Exit codes: 0 success, 2 bad input (parameter, range, model, option),
1 a computation that failed (the message says where and what to try).
Every number printed or written is SI; JSON files carry a ``units`` table.
"""
from __future__ import annotations

import argparse
import contextlib
import math
import os
import re
import signal
import sys
import tempfile
import threading
from pathlib import Path

from .errors import (Interrupted, MgtoolError, ModelError, OperatingPointError, ParameterError,
                     SearchError, SolverError)
from .params import parse_assignments

BAD_INPUT = (ParameterError, ModelError, OperatingPointError, SearchError, ValueError)
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports Ctrl-C

#: names in solver messages -> the command-line option that sets them
CLI_HINTS = {
    "rtol/atol": "--rtol / --atol",
    "angle_scale/rate_scale": "--solver angle_scale=VALUE / --solver rate_scale=VALUE",
    "max_events_per_period": "--solver max_events_per_period=N",
    "max_periods": "--max-periods N",
}


# ------------------------------------------------------------------ option types
def _number(text, what="a number"):
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number; give {what}") from None


def positive_float(text):
    """A finite number > 0 (argparse type)."""
    v = _number(text, "a finite number > 0")
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{text} is not allowed; give a finite number > 0")
    return v


def nonnegative_float(text):
    """A finite number >= 0 (argparse type)."""
    v = _number(text, "a finite number >= 0")
    if not (math.isfinite(v) and v >= 0):
        raise argparse.ArgumentTypeError(f"{text} is not allowed; give a finite number >= 0")
    return v


def unit_interval(text):
    """A number in [0, 1] (argparse type)."""
    v = _number(text, "a number in [0, 1]")
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"{text} is outside the allowed range [0, 1]")
    return v


def int_at_least(lo: int):
    """argparse type: a whole number >= ``lo``."""
    def parse(text):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number; give an integer >= {lo}") \
                from None
        if v < lo:
            raise argparse.ArgumentTypeError(f"{v} is not allowed; give a whole number >= {lo}")
        return v
    parse.__name__ = f"int>={lo}"
    return parse


_NEGATIVE_VALUE = re.compile(r"^-(\d|\.\d|inf|nan)", re.IGNORECASE)


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``mgtool: error: <what> (mgtool CMD --help)``,
    and values such as ``-1e-3``, ``-1e-3:3e-2`` or ``-inf`` taken as values,
    not options (argparse's own rule knows only ``-1`` and ``-1.5``)."""

    def __init__(self, *args, **kw):
        super().__init__(*args, **kw)
        self._negative_number_matcher = _NEGATIVE_VALUE  # no mgtool option starts with a digit

    def error(self, message):
        self.exit(2, f"mgtool: error: {message} (see {self.prog} --help)\n")



def _common(sp):
    sp.add_argument("--model", default="paper_4dof",
                    help="model name in mgtool.models or path to a .py file (default paper_4dof)")
    sp.add_argument("--params", metavar="FILE.toml", help="parameter file ([params] table, SI units)")
    sp.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="override a parameter (SI units); repeatable")
    sp.add_argument("--json", metavar="PATH",
                    help="write results as strict JSON ('-': to stdout, human lines then go to stderr)")
    sp.add_argument("--rtol", type=positive_float, default=1e-10, help="integrator relative tolerance")
    sp.add_argument("--atol", type=positive_float, default=1e-10,
                    help="integrator absolute tolerance (scaled states)")
    sp.add_argument("--method", choices=("cvodes", "idas"), default="cvodes", help="SUNDIALS integrator")
    sp.add_argument("--solver", action="append", default=[], metavar="NAME=VALUE",
                    help="further solver option (mgtool.simulate.SolverOptions: angle_scale, rate_scale, "
                         "max_events_per_period, ...); repeatable")
    sp.add_argument("--quiet", action="store_true", help="no human-readable lines (errors still on stderr)")
    sp.add_argument("--no-progress", action="store_true",
                    help="no progress bar on stderr (there is none when stderr is not a terminal)")


def parse_pair(text: str, option: str = "--range", increasing: bool = True) -> tuple[float, float]:
    """``LO:HI`` of a command-line option as two finite floats (SI)."""
    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise ParameterError(f"{option} expects LO:HI (two numbers, SI), got {text!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ParameterError(f"{option} {text}: both ends must be finite numbers")
    if increasing and not lo < hi:
        raise ParameterError(f"{option} {text}: the range is empty; give LO < HI")
    if not increasing and lo == hi:
        raise ParameterError(f"{option} {text}: the range is empty; give START != STOP")
    return lo, hi


def solver_options(args):
    """The :class:`~mgtool.simulate.SolverOptions` of the common options."""
    import dataclasses
    from .simulate import SolverOptions
    fields = {f.name: f for f in dataclasses.fields(SolverOptions)}
    extra = {}
    for item in getattr(args, "solver", []) or []:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or name not in fields or name in ("method", "rtol", "atol"):
            allowed = ", ".join(n for n in fields if n not in ("method", "rtol", "atol"))
            raise ParameterError(f"--solver {item!r}: expects NAME=VALUE with NAME one of {allowed} "
                                 f"(method, rtol, atol have their own options)")
        kind = type(fields[name].default)
        try:
            v = kind(value)
        except ValueError:
            raise ParameterError(f"--solver {name}={value!r}: expects a {kind.__name__}") from None
        if kind is float and not math.isfinite(v):
            raise ParameterError(f"--solver {name}={value}: must be finite")
        if kind is int and v < 1:
            raise ParameterError(f"--solver {name}={value}: must be >= 1")
        extra[name] = v
    try:
        return SolverOptions(method=args.method, rtol=args.rtol, atol=args.atol, **extra)
    except ValueError as e:
        raise ParameterError(f"--solver: {e}") from None


OUTPUT_OPTIONS = ("json", "plot", "save_params", "out")


def check_output_path(path: str, option: str) -> None:
    """Fail now, before any work, if ``path`` cannot be written."""
    if option == "--json" and path == "-":
        return
    p = Path(path)
    if p.is_dir():
        raise ParameterError(f"{option} {path}: is a directory; give a file name")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.exists():
        raise ParameterError(f"{option} {path}: the directory {parent} does not exist")
    if not parent.is_dir():
        raise ParameterError(f"{option} {path}: {parent} is not a directory")
    try:  # a real probe: os.access says yes to root everywhere
        with tempfile.NamedTemporaryFile(dir=parent, prefix=".mgtool-probe-"):
            pass
    except OSError as e:
        raise ParameterError(f"{option} {path}: the directory {parent} is not writable "
                             f"({e.strerror})") from None
    if p.exists():
        try:
            with open(p, "ab"):
                pass
        except OSError as e:
            raise ParameterError(f"{option} {path}: the file exists and cannot be written ({e.strerror})") \
                from None


def _check_outputs(args):
    for name in OUTPUT_OPTIONS:
        v = getattr(args, name, None)
        if v:
            check_output_path(v, "--" + name.replace("_", "-"))


def _setup(args):
    from .loading import load_model
    model = load_model(args.model)
    p = model.default_params()
    if args.params:
        p = p.load(args.params)
    if args.set:
        from .contract import warn_unused
        assigned = parse_assignments(args.set, model.parameters)  # SI floats, names checked
        warn_unused(model, assigned, "--set")
        p = p.replace(**assigned)
    return model, p, solver_options(args)


def cmd_simulate(args):
    from .progress import activity
    from .report import plot_steady, steady_dict, write_json
    from .simulate import steady_state
    model, p, opts = _setup(args)
    with activity("simulate: steady state", enabled=not args.no_progress):
        ss = steady_state(model, p, opts, analyse_periods=args.cycles, max_periods=args.max_periods)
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
    if not ss.periodic:
        print(f"mgtool: failed: {ss.solution.message}{_hint_suffix(ss.solution.message)}", file=sys.stderr)
        return 1
    return 0


def build_parser():
    ap = Parser(prog="mgtool", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    sp = sub.add_parser("simulate", help="steady-state motion with every mode change located")
    _common(sp)
    sp.add_argument("--plot", metavar="PATH.png", help="phase orbit of the reduced twist and mesh force")
    sp.add_argument("--cycles", type=int_at_least(1), default=3,
                    help="mesh cycles analysed after the run-in (default 3)")
    sp.add_argument("--max-periods", type=int_at_least(1), default=3000,
                    help="mesh cycles of run-in at most before giving up (default 3000)")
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


def _hint_suffix(message: str) -> str:
    """The command-line options for the settings a solver message names."""
    opts = [cli for name, cli in CLI_HINTS.items() if name in message]
    return f" (on the command line: {'; '.join(opts)})" if opts else ""


class _Signals:
    """Ctrl-C and SIGTERM during a command: raise :class:`Interrupted` in
    the main thread.  A library may catch that exception inside a callback
    (CasADi turns it into a solver failure, or carries on); so the signal is
    also recorded, any outcome after it is reported as the interruption, and
    if the command has not ended ``grace`` s after the first signal the
    process ends with the one-line message (exit 128 + signal)."""

    def __init__(self, grace: float = 5.0):
        self.grace, self.seen, self.timer, self.old, self.stream = grace, None, None, {}, None

    @staticmethod
    def describe(signum):
        return "interrupted (Ctrl-C)" if signum == signal.SIGINT else f"terminated ({signal.Signals(signum).name})"

    def handler(self, signum, frame):
        if self.seen is None:
            self.seen = signum
            self.timer = threading.Timer(self.grace, self._force_exit, (signum,))
            self.timer.daemon = True
            self.timer.start()
        raise Interrupted(self.describe(signum), signum)

    def _force_exit(self, signum):
        msg = (f"\rmgtool: {self.describe(signum)}; the run did not stop within {self.grace:g} s (inside the "
               f"solver library or waiting for worker processes) and was ended; nothing was written\n")
        try:
            (self.stream or sys.__stderr__).write(msg)
            (self.stream or sys.__stderr__).flush()
        finally:
            os._exit(128 + signum)

    def install(self):
        if threading.current_thread() is not threading.main_thread():
            return self
        for sig in (signal.SIGINT, signal.SIGTERM):
            if signal.getsignal(sig) is signal.SIG_IGN:
                continue  # started with the signal ignored (nohup, a background job): keep it so
            self.old[sig] = signal.signal(sig, self.handler)
        return self

    def restore(self):
        if self.timer is not None:
            self.timer.cancel()
        for sig, h in self.old.items():
            signal.signal(sig, h)


@contextlib.contextmanager
def _streams_with_library_output_captured():
    """Keep what libraries print (SUNDIALS through CasADi writes to
    ``sys.stderr``; C code to file descriptors 1 and 2) out of the user's
    streams: during the command ``sys.stderr`` and, where they are real,
    file descriptors 1 and 2 go to a temporary file.  Yields ``(out, err,
    captured)``: the user's standard output and error and a function
    returning the captured text (mgtool puts it into its own message)."""
    old_out, old_err = sys.stdout, sys.stderr
    try:
        fds_real = old_out.fileno() == 1 and old_err.fileno() == 2
    except (AttributeError, OSError, ValueError):
        fds_real = False
    cap = tempfile.TemporaryFile()
    sink = open(os.dup(cap.fileno()), "w", buffering=1, encoding="utf-8", errors="replace")
    saved = ()
    out, err = old_out, old_err
    if fds_real:
        old_out.flush(), old_err.flush()
        saved = os.dup(1), os.dup(2)
        out = open(os.dup(saved[0]), "w", buffering=1, encoding=old_out.encoding or "utf-8", errors="replace")
        err = open(os.dup(saved[1]), "w", buffering=1, encoding=old_err.encoding or "utf-8", errors="replace")
        os.dup2(cap.fileno(), 1), os.dup2(cap.fileno(), 2)
        sys.stdout = out
    sys.stderr = sink

    def captured():
        sink.flush()
        with open(os.dup(cap.fileno()), "rb") as f:
            f.seek(0)
            return f.read().decode("utf-8", "replace")
    try:
        yield out, err, captured
    finally:
        for s in (sink, out, err):
            with contextlib.suppress(Exception):
                s.flush()
        sys.stdout, sys.stderr = old_out, old_err
        if saved:
            os.dup2(saved[0], 1), os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
            out.close(), err.close()
        sink.close()
        cap.close()


def _native_note(text: str) -> str:
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    if not lines:
        return ""
    more = f" (+{len(lines) - 1} more line(s))" if len(lines) > 1 else ""
    return f"; the solver library said: {lines[0][:300]}{more}"


def main(argv=None) -> int:
    from . import cli_extra  # noqa: F401  (registers further sub-commands)
    from .jsonio import set_json_stream
    from .progress import set_progress, set_progress_stream
    ap = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = ap.parse_args(argv)
    except SystemExit as e:  # --help (0) or a usage error (2, one line already printed)
        return e.code if isinstance(e.code, int) else 2
    except KeyboardInterrupt:
        print("mgtool: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    signals = _Signals().install()
    code, message, library = 0, None, ""
    user_err = sys.stderr
    try:
        with _streams_with_library_output_captured() as (out, err, captured):
            user_err = signals.stream = err
            json_stdout = getattr(args, "json", None) == "-"
            quiet = getattr(args, "quiet", False)
            human = open(os.devnull, "w") if quiet else (err if json_stdout else out)
            set_json_stream(out)
            set_progress(not (getattr(args, "no_progress", False) or quiet))
            set_progress_stream(err)
            try:
                with contextlib.redirect_stdout(human):
                    _check_outputs(args)
                    code = args.func(args)
            except Interrupted as e:
                code, message = 128 + e.signum, f"mgtool: {e.message}"
            except KeyboardInterrupt:
                code, message = EXIT_INTERRUPTED, "mgtool: interrupted (Ctrl-C); nothing was written"
            except BAD_INPUT as e:
                code, message = 2, f"mgtool: error: {e}"
            except SolverError as e:
                code, message = 1, f"mgtool: failed: {e}{_hint_suffix(str(e))}{_native_note(captured())}"
            except MgtoolError as e:
                code, message = 1, f"mgtool: failed: {e}{_native_note(captured())}"
            except Exception:
                if signals.seen is None:
                    raise
                code = 128 + signals.seen  # a library's own error after the signal: reported below
            finally:
                set_json_stream(None)
                set_progress_stream(None)
                if quiet:
                    human.close()
            if signals.seen is not None and code != 128 + signals.seen:
                # the signal came while a library was running and was turned into another outcome
                code, message = 128 + signals.seen, f"mgtool: {signals.describe(signals.seen)}; nothing was written"
            if not message and not quiet:
                library = captured()
            if message:
                print(" ".join(message.split("\n")), file=err)
            elif library.strip():
                n = len([ln for ln in library.splitlines() if ln.strip()])
                print(f"mgtool: note: the solver library printed {n} line(s) during the run"
                      f"{_native_note(library)}", file=err)
    except KeyboardInterrupt:  # a second Ctrl-C while cleaning up
        code = EXIT_INTERRUPTED
        print("mgtool: interrupted (Ctrl-C)", file=user_err if not user_err.closed else sys.stderr)
    finally:
        signals.restore()
    return code


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
