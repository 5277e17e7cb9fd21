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

from .config import Config, ControllerSpec, Environment, Setpoint, default_config, load_config
from .design import Design, design
from .errors import ConfigError, DesignError, SimulationError, UsageError
from .model import LoopParams
from .simulate import SimulationResult, simulate

__all__ = [
    "Config", "ControllerSpec", "Environment", "Setpoint", "default_config", "load_config",
    "Design", "design", "ConfigError", "DesignError", "SimulationError", "UsageError",
    "LoopParams", "SimulationResult", "simulate",
]  # fmt: skip
__version__ = "0.1.0"
