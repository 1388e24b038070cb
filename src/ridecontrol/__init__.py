"""ridecontrol: ride control of a quarter-car with a hysteretic (Bouc-Wen) suspension.

Simulation and iterative adjoint-based optimal control after Guida and Pappalardo,
FME Transactions 41 (2013) 285-290.
"""

__version__ = "0.1.0"

#: public name -> submodule that defines it; imported on first use, so that the command
#: line starts (and can be interrupted) before numpy, numba and scipy are loaded
_EXPORTS = {
    "amplitude_reduction": "analysis", "modes": "analysis", "ride_metrics": "analysis",
    "Config": "config", "load_config": "config", "CONTROLLERS": "controllers",
    "GradientCheck": "gradcheck", "check_gradient": "gradcheck",
    "MODELS": "models", "Model": "models", "QuarterCar": "models",
    "HalfCar": "models.half_car", "HalfCarParams": "models.half_car",
    "METHODS": "optimizers", "solve": "optimizers",
    "Actuator": "params", "Analysis": "params", "BoucWenParams": "params", "ConfigError": "params",
    "Horizon": "params", "QuarterCarParams": "params", "Weights": "params",
    "OptimalControlProblem": "problem",
    "OptimizationResult": "results", "SimulationDiverged": "results", "Trajectory": "results",
    "ROADS": "roads", "BumpRoad": "roads", "FlatRoad": "roads", "HarmonicRoad": "roads",
    "ISO8608Road": "roads", "MeasuredRoad": "roads",
}

__all__ = [
    "Config", "load_config", "ConfigError",
    "QuarterCarParams", "BoucWenParams", "Horizon", "Weights", "Analysis", "Actuator",
    "Model", "QuarterCar", "HalfCar", "HalfCarParams", "MODELS",
    "HarmonicRoad", "ISO8608Road", "BumpRoad", "MeasuredRoad", "FlatRoad", "ROADS", "CONTROLLERS",
    "OptimalControlProblem", "solve", "METHODS", "OptimizationResult", "Trajectory", "SimulationDiverged",
    "check_gradient", "GradientCheck", "modes", "amplitude_reduction", "ride_metrics",
]


def __getattr__(name):
    if name in _EXPORTS:
        import importlib

        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
