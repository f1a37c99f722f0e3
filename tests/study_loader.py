"""Import a script of studies/ as a module (for tests that inspect its output)."""
import importlib.util
from pathlib import Path


def load_study(name):
    path = Path(__file__).resolve().parents[1] / "studies" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"study_{name}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
