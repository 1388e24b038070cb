"""ridecontrol: ride control of a quarter-car with a hysteretic (Bouc-Wen) suspension.

Simulation and iterative adjoint-based optimal control after Guida and Pappalardo,
FME Transactions 41 (2013) 285-290.
"""

from .analysis import amplitude_reduction, modes, ride_metrics
from .config import Config, load_config
from .controllers import CONTROLLERS, AffinePolicy, Controller, Policy, SampledPolicy, register_controller
from .gradcheck import GradientCheck, check_gradient
from .models import MODELS, BoucWen, Model, QuarterCar, register_model
from .models.half_car import HalfCar, HalfCarParams
from .optimizers import METHODS, Optimizer, SolverOptions, Status, register_method, solve
from .params import Actuator, Analysis, BoucWenParams, ConfigError, Horizon, QuarterCarParams, Weights
from .problem import OptimalControlProblem
from .results import OptimizationResult, SimulationDiverged, Trajectory
from .roads import ROADS, BumpRoad, FlatRoad, HarmonicRoad, ISO8608Road, MeasuredRoad, register_road

__all__ = [
    "Config", "load_config", "ConfigError",
    "QuarterCarParams", "BoucWenParams", "Horizon", "Weights", "Analysis", "Actuator",
    "Model", "QuarterCar", "HalfCar", "HalfCarParams", "BoucWen", "MODELS", "register_model",
    "HarmonicRoad", "ISO8608Road", "BumpRoad", "MeasuredRoad", "FlatRoad", "ROADS", "register_road",
    "Controller", "Policy", "AffinePolicy", "SampledPolicy", "CONTROLLERS", "register_controller",
    "OptimalControlProblem", "solve", "METHODS", "Optimizer", "SolverOptions", "Status", "register_method",
    "OptimizationResult", "Trajectory", "SimulationDiverged",
    "check_gradient", "GradientCheck", "modes", "amplitude_reduction", "ride_metrics",
]
__version__ = "0.1.0"
