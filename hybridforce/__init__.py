"""hybridforce: design and verify hybrid position/force controllers with hysteresis.

After R. Carloni, R. G. Sanfelice, A. R. Teel, C. Melchiorri, "A Hybrid Control
Strategy for Robust Contact Detection and Force Regulation".

The public API follows the data flow config -> design -> simulate:

>>> from hybridforce import load_config, design, simulate
>>> d = design(load_config(None))             # the paper's worked example
>>> r = simulate(d.loop_params(), (-1.0, 0.0))
>>> r.metrics.bounced
False

The names below are imported on first use (PEP 562), so that ``hforce --version``
and ``import hybridforce.cli`` load only what they need (tests/test_startup.py).
"""

import importlib as _importlib

__all__ = [
    "Config",
    "ConfigError",
    "ControllerSpec",
    "Design",
    "DesignError",
    "Environment",
    "FileRun",
    "LoopParams",
    "RunOptions",
    "Setpoint",
    "SimulationError",
    "SimulationResult",
    "UsageError",
    "default_config",
    "design",
    "load_config",
    "simulate",
    "simulate_file",
]  # fmt: skip
__version__ = "0.1.0"

#: public name -> the module that defines it
_LAZY = {
    "Config": "config.model", "ControllerSpec": "config.model", "Environment": "config.model",
    "Setpoint": "config.model", "default_config": "config.model", "load_config": "config.load",
    "Design": "synthesis.design", "design": "synthesis.design",
    "ConfigError": "errors", "DesignError": "errors", "SimulationError": "errors",
    "UsageError": "errors",
    "LoopParams": "core.model",
    "SimulationResult": "simulation.results", "simulate": "simulation.driver",
    "RunOptions": "simulation.options", "FileRun": "studies.run", "simulate_file": "studies.run",
}  # fmt: skip


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(_importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
