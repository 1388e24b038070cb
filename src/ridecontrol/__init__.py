"""ridecontrol: vehicle ride control with hysteretic (Bouc-Wen) suspensions.

Simulation and iterative adjoint-based optimal control after Guida and Pappalardo,
FME Transactions 41 (2013) 285-290, on a core that every model, controller and study shares.

The names below load on first use, so ``import ridecontrol`` (and ``ridecontrol --version``)
does not compile or load the numerical kernels until something needs them.
"""

from .lazy import lazy_exports

__version__ = "0.1.0"

#: public name -> module that defines it
_EXPORTS = {
    "Config": "config", "load_config": "config",
    "ConfigError": "errors", "QuarterCarParams": "params", "BoucWenParams": "params", "Horizon": "params",
    "Weights": "params", "Analysis": "params", "Actuator": "params",
    "Model": "models", "QuarterCar": "models", "HalfCar": "models", "HalfCarParams": "models",
    "FullCar": "models", "FullCarParams": "models", "BoucWen": "elements",
    "MODELS": "models", "register_model": "models", "UnsupportedModel": "models",
    "HarmonicRoad": "roads", "ISO8608Road": "roads", "BumpRoad": "roads", "MeasuredRoad": "roads",
    "ISO8608TwoTrackRoad": "roads", "MeasuredTwoTrackRoad": "roads",
    "FlatRoad": "roads", "ROADS": "roads", "register_road": "roads",
    "Controller": "controllers", "Policy": "controllers", "AffinePolicy": "controllers",
    "SampledPolicy": "controllers", "CONTROLLERS": "controllers", "register_controller": "controllers",
    "OptimalControlProblem": "problem",
    "solve": "optimizers", "METHODS": "optimizers", "Optimizer": "optimizers", "SolverOptions": "optimizers",
    "Status": "optimizers", "register_method": "optimizers",
    "OptimizationResult": "results", "Trajectory": "results", "SimulationDiverged": "results",
    "Interrupted": "errors",
    "check_gradient": "gradcheck", "GradientCheck": "gradcheck",
    "modes": "analysis", "amplitude_reduction": "analysis", "ride_metrics": "analysis",
    "identify": "identification", "read_record": "identification", "write_record": "identification",
    "BoucWenBenchmark": "models",
    "Element": "elements", "ELEMENTS": "elements", "register_element": "elements",
    "SuspensionParams": "elements",
    "ObjectiveTerm": "costs", "OBJECTIVE_TERMS": "costs", "register_objective_term": "costs",
}

__all__ = [*_EXPORTS, "__version__"]


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
