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


from . import display as _display  # noqa: E402  (reprs, tables, to_json of the results)

_display.install()


def __dir__():
    return sorted(set(globals()) | set(__all__))
