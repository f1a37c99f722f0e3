"""Every script in studies/ runs in its quick mode, so the studies never rot."""
import subprocess
import sys
from pathlib import Path

import pytest

STUDIES = sorted(p for p in (Path(__file__).parent.parent / "studies").glob("*.py"))


@pytest.mark.parametrize("script", STUDIES, ids=[p.stem for p in STUDIES])
def test_study_runs_quick(script, tmp_path):
    r = subprocess.run([sys.executable, str(script), "--quick", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    assert any(tmp_path.rglob("*")), "the study wrote nothing"
