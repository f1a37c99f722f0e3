"""mgtool: nonlinear dynamics of motor-gear transmissions.

The pipeline reads as the package: ``params`` -> ``model`` (hybrid CasADi
model built from bodies, shafts, meshes, torque laws) -> ``simulate``
(event-located CVODES/IDAS integration, steady state) -> ``reduce``
(CCCOI-RM, CAP, CPP) -> ``margins`` -> ``search``; ``modal`` and
``spectrum`` beside it.  Model variants live in ``mgtool.models``.
"""
__version__ = "0.1.0"

import importlib

#: public name -> module that defines it; imported on first use, so that
#: ``import mgtool`` and ``mgtool --help`` do not pay for CasADi and SciPy
_EXPORTS = {
    "errors": ("MgtoolError", "ModelError", "OperatingPointError", "ParameterError", "SearchError",
               "SolverError"),
    "params": ("Parameter", "ParameterSet", "Constraint", "ParameterTable", "as_params", "derive",
               "less_equal", "parse_quantity"),
    "model": ("ModelBuilder", "HybridModel", "trapezoidal_stiffness", "constant_stiffness"),
    "motor": ("induction_torque", "operating_speed", "MOTOR_PARAMETERS", "MotorLaw",
              "add_induction_motor", "breakdown_slip", "induction_motor"),
    "simulate": ("Event", "OutputEvent", "Simulator", "Solution", "SolverOptions", "simulate",
                 "static_equilibrium"),
    "steady": ("SteadyState", "SectionState", "steady_simulator", "steady_state"),
    "loading": ("load_model", "available_models", "build_options", "mesh_partition", "model_module"),
    "contract": ("UnusedParameterWarning", "unused_parameters", "used_parameters"),
}
_WHERE = {name: mod for mod, names in _EXPORTS.items() for name in names}
__all__ = sorted(_WHERE)


def __getattr__(name):
    mod = _WHERE.get(name)
    if mod is None:
        raise AttributeError(f"module 'mgtool' has no attribute {name!r}")
    module = importlib.import_module(f".{mod}", __name__)
    # ``simulate`` names both a submodule and its function: the submodule is
    # callable (it calls the function), so either reading works
    value = module if name == mod else getattr(module, name)
    globals()[name] = value
    return value


#: module paths of earlier versions -> where the module lives now; ``import
#: mgtool.cli_modal`` gives the very module object ``mgtool.cli.modal``
MOVED_MODULES = {
    "cli_extra": "cli.app", "cli_modal": "cli.modal", "cli_tspdr": "cli.tspdr", "cli_sweep": "cli.sweep",
    "cli_periodic": "cli.periodic", "cli_continue": "cli.continue_", "cli_report": "cli.report",
}


class _MovedModuleFinder:
    """Meta-path finder and loader of the old paths in :data:`MOVED_MODULES`:
    the module is imported under its new name and bound to the old name too
    (one module object, so a patch through either name is seen by both)."""

    def find_spec(self, fullname, path=None, target=None):
        package, _, old = fullname.rpartition(".")
        if package != __name__ or old not in MOVED_MODULES:
            return None
        import importlib.util
        return importlib.util.spec_from_loader(fullname, self)

    def create_module(self, spec):
        module = importlib.import_module(f"{__name__}.{MOVED_MODULES[spec.name.rpartition('.')[2]]}")
        spec.loader_state = module.__spec__
        return module

    def exec_module(self, module):
        # the import system has set the alias's spec on the module: give it back its own
        module.__spec__ = module.__spec__.loader_state


import sys as _sys  # noqa: E402

if not any(type(f).__name__ == "_MovedModuleFinder" for f in _sys.meta_path):
    _sys.meta_path.insert(0, _MovedModuleFinder())

from . import display as _display  # noqa: E402  (reprs, tables, to_json of the results)

_display.install()


def __dir__():
    return sorted(set(globals()) | set(__all__))
