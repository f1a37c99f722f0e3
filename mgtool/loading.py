"""Finding models by name or file, and the default TSPDR partition."""
from __future__ import annotations

import importlib
import importlib.util
import pkgutil
from functools import lru_cache
from pathlib import Path

from .errors import ModelError

DEFAULT_MODEL = "paper_4dof"


def available_models() -> list[str]:
    import mgtool.models as pkg
    return sorted(m.name for m in pkgutil.iter_modules(pkg.__path__) if not m.name.startswith("_"))


@lru_cache(maxsize=None)
def load_model(spec: str = DEFAULT_MODEL, **build_options):
    """A built model from a name in ``models/`` or a path to a ``.py`` file.

    The module must define ``build(**options) -> HybridModel``.  Models are
    cached: building compiles CasADi functions once per process."""
    if spec.endswith(".py"):
        path = Path(spec)
        if not path.is_file():
            raise ModelError(f"model file {spec} does not exist")
        mspec = importlib.util.spec_from_file_location(f"mgtool_user_model_{path.stem}", path)
        mod = importlib.util.module_from_spec(mspec)
        mspec.loader.exec_module(mod)
    else:
        try:
            mod = importlib.import_module(f"mgtool.models.{spec}")
        except ModuleNotFoundError:
            raise ModelError(f"unknown model {spec!r}; available: {', '.join(available_models())}, "
                             f"or a path to a .py file defining build()") from None
    if not hasattr(mod, "build"):
        raise ModelError(f"model module {spec!r} defines no build() function")
    return mod.build(**build_options)


def mesh_partition(model, mesh_index: int = 0):
    """S/A split at a mesh: S = bodies reached from its driving body without
    crossing it (the paper's S = {motor, driving gear}), A = the rest."""
    mesh = model.meshes[mesh_index]
    edges = [(s.a, s.b) for s in model.shafts] + \
            [(m.a, m.b) for i, m in enumerate(model.meshes) if i != mesh_index]
    S, frontier = {mesh.a}, [mesh.a]
    while frontier:
        k = frontier.pop()
        for a, b in edges:
            for u, v in ((a, b), (b, a)):
                if u == k and v not in S:
                    S.add(v); frontier.append(v)
    order = [b.name for b in model.bodies]
    A = [n for n in order if n not in S]
    if not A:
        raise ModelError(f"mesh {mesh.name!r} does not split the train (a closed loop?)")
    return [n for n in order if n in S], A
