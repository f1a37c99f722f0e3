"""What the CLI tests share: the one-line error check and a subprocess run
of ``python -m mgtool``."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def one_line_error(capsys, needles=()) -> str:
    """The captured standard error is one ``mgtool: error: ...`` line
    holding every needle; returns it."""
    err = capsys.readouterr().err
    assert err.startswith("mgtool: error: ") and err.count("\n") == 1, err
    for n in needles:
        assert n in err, (n, err)
    return err


def run_mgtool(*args, **kw):
    """``python -m mgtool ARGS`` from the repository root, output captured."""
    return subprocess.run([sys.executable, "-m", "mgtool", *args], capture_output=True, text=True,
                          timeout=180, cwd=ROOT, **kw)
