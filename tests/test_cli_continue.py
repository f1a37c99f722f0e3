"""``mgtool continue``: a short branch and bad input."""
import json

from mgtool.cli import main


def test_continue_short_branch(tmp_path):
    out = tmp_path / "c.json"
    assert main(["continue", "--param", "J_l", "--range", "3e-4:6e-4", "--max-steps", "3",
                 "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    vals = [q["value"] for q in d["points"]]
    assert len(vals) >= 3 and all(b > a for a, b in zip(vals, vals[1:]))
    assert all(0 < q["max_modulus"] < 1 for q in d["points"])  # stable period-1 orbits here


def test_continue_bad_input():
    assert main(["continue", "--param", "nope", "--range", "1:2"]) == 2
    assert main(["continue", "--param", "J_l", "--range", "3e-4"]) == 2
    assert main(["continue", "--param", "J_l", "--range=-1:3e-4"]) == 2
