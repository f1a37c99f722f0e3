"""``mgtool report paper`` interrupted over an earlier report: the folder
keeps the earlier report whole (the new one is built in a staging folder and
swapped in only at the end), and the message says so."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from cli_helpers import ROOT
from mgtool.util.atomic import STAGE_PREFIX


def _tree(folder):
    """The report's files, the staging folder left out."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and not p.relative_to(folder).parts[0].startswith(STAGE_PREFIX)}


@pytest.mark.parametrize("sig, group", [(signal.SIGINT, True), (signal.SIGTERM, False)])
def test_an_interrupted_report_leaves_the_old_folder_whole(tmp_path, sig, group):
    out = tmp_path / "rep"
    (out / "figures").mkdir(parents=True)
    (out / "report.html").write_text("<p>mode: full</p>")
    (out / "figures" / "fig11_margins.png").write_bytes(b"the full run's figure")
    (out / "notes.txt").write_text("the user's own file")
    before = _tree(out)
    p = subprocess.Popen([sys.executable, "-m", "mgtool", "report", "paper", "--quick", "--out", str(out),
                          "--no-progress"], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         text=True, start_new_session=True,
                         # Ctrl-C as from a terminal, also where the suite runs as a background job
                         # (which starts its children with SIGINT ignored, and mgtool keeps it so)
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        # ready: the new report has begun writing its files (in its staging folder)
        deadline = time.time() + 150
        while time.time() < deadline and p.poll() is None:
            if any(f.is_file() for d in out.glob(STAGE_PREFIX + "*") for f in d.rglob("*")):
                break
            time.sleep(0.05)
        assert p.poll() is None, "the report ended before it could be interrupted"
        written = [str(f.relative_to(out)) for d in out.glob(STAGE_PREFIX + "*") for f in d.rglob("*")]
        assert written and _tree(out) == before  # files written, none of them in the report's place yet
        os.killpg(p.pid, sig) if group else p.send_signal(sig)
        err = p.communicate(timeout=60)[1]
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    assert p.returncode == 128 + sig, err
    line = err.strip()
    assert "\n" not in line and line.startswith("mgtool: report "), err
    assert f"the previous report in {out} is left as it was" in line and "nothing was written" not in line
    assert _tree(out) == before  # the old report whole, the user's file kept
    assert not list(out.glob(STAGE_PREFIX + "*"))  # the partial report deleted
