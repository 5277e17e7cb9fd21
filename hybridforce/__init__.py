"""hybridforce: design and verify hybrid position/force controllers with hysteresis.

After R. Carloni, R. G. Sanfelice, A. R. Teel, C. Melchiorri, "A Hybrid Control
Strategy for Robust Contact Detection and Force Regulation".

The public API follows the data flow config -> design -> simulate:

>>> from hybridforce import load_config, design, simulate
>>> d = design(load_config(None))             # the paper's worked example
>>> r = simulate(d.loop_params(), (-1.0, 0.0))
>>> r.metrics.bounced
False
"""

import importlib as _importlib
import sys as _sys
import types as _types
from typing import TYPE_CHECKING

__all__ = [
    "Config", "ControllerSpec", "Environment", "Setpoint", "default_config", "load_config",
    "Design", "design", "ConfigError", "DesignError", "SimulationError", "UsageError",
    "LoopParams", "SimulationResult", "simulate",
]  # fmt: skip
__version__ = "0.1.0"

# The API is imported on first use (PEP 562), so that ``import hybridforce.cli``
# and ``hforce --version`` load only what they need (tests/test_startup.py).
_LAZY = {
    "Config": "config", "ControllerSpec": "config", "Environment": "config",
    "Setpoint": "config", "default_config": "config", "load_config": "config",
    "Design": "design", "design": "design",
    "ConfigError": "errors", "DesignError": "errors", "SimulationError": "errors",
    "UsageError": "errors",
    "LoopParams": "model",
    "SimulationResult": "simulate", "simulate": "simulate",
}  # fmt: skip
# Functions named as their modules: ``hybridforce.design`` is the function.
_SAME_NAME = frozenset(name for name, module in _LAZY.items() if name == module)

if TYPE_CHECKING:
    from .config import Config, ControllerSpec, Environment, Setpoint, default_config, load_config
    from .design import Design, design
    from .errors import ConfigError, DesignError, SimulationError, UsageError
    from .model import LoopParams
    from .simulate import SimulationResult, simulate


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(_importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


class _Package(_types.ModuleType):
    """This package's module type: importing a submodule never hides the function it is named after.

    The import system binds a loaded submodule as an attribute of its package;
    for ``design`` and ``simulate`` the package keeps the function instead, as
    an eager ``from .design import design`` would (the module stays in
    ``sys.modules["hybridforce.design"]``).
    """

    def __setattr__(self, name: str, value) -> None:
        if (
            name in _SAME_NAME
            and isinstance(value, _types.ModuleType)
            and value.__name__ == f"{__name__}.{name}"
        ):
            value = getattr(value, name)
        super().__setattr__(name, value)


_sys.modules[__name__].__class__ = _Package
