"""mgtool: nonlinear dynamics of motor-gear transmissions.

The pipeline reads as the package: ``params`` -> ``model`` (hybrid CasADi
model built from bodies, shafts, meshes, torque laws) -> ``simulate``
(event-located CVODES/IDAS integration, steady state) -> ``reduce``
(CCCOI-RM, CAP, CPP) -> ``margins`` -> ``search``; ``modal`` and
``spectrum`` beside it.  Model variants live in ``mgtool.models``.
"""
__version__ = "0.1.0"

from .errors import (MgtoolError, ModelError, OperatingPointError, ParameterError,  # noqa: F401
                     SearchError, SolverError)
from .params import Parameter, ParameterSet  # noqa: F401
from .model import ModelBuilder, HybridModel, trapezoidal_stiffness, constant_stiffness  # noqa: F401
from .motor import induction_torque, operating_speed  # noqa: F401
from .simulate import (Event, OutputEvent, Simulator, Solution, SolverOptions,  # noqa: F401
                       SteadyState, simulate, static_equilibrium, steady_simulator, steady_state)
from .loading import load_model, available_models  # noqa: F401
# the model-building contract (docs/tutorial.md)
from .params import (Constraint, ParameterTable, as_params, derive, less_equal,  # noqa: F401
                     parse_quantity)
from .motor import (MOTOR_PARAMETERS, MotorLaw, add_induction_motor, breakdown_slip,  # noqa: F401
                    induction_motor)
from .loading import build_options, mesh_partition, model_module  # noqa: F401
from .contract import UnusedParameterWarning, unused_parameters, used_parameters  # noqa: F401
