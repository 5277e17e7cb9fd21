"""Configuration: a YAML file becomes a frozen :class:`Config`; the only reader of YAML.

The package is layered, each module importing only those above it here:

* :mod:`~hybridforce.config.model`: the frozen dataclasses and :func:`default_config`;
* :mod:`~hybridforce.config.schema`: every key, its unit, range and meaning;
* :mod:`~hybridforce.config.checks`: the checks of a parsed file;
* :mod:`~hybridforce.config.load`: reading (and writing) input files;
* :mod:`~hybridforce.config.sweep_file`: sweep files (``hforce sweep CONFIG``);
* :mod:`~hybridforce.config.reference`: docs/configuration.md from the schema
  (``python -m hybridforce.config.reference``; not imported here).
"""

from hybridforce.config.load import (
    MAX_YAML_BYTES,
    MAX_YAML_NODES,
    config_from_mapping,
    config_to_mapping,
    dump_config_yaml,
    load_config,
)
from hybridforce.config.model import (
    Actuator,
    Config,
    ControllerSpec,
    Environment,
    Plant,
    Sensor,
    Setpoint,
    default_config,
)
from hybridforce.config.schema import (
    CONTACT_NAMES,
    SUPPORTED_RANGES,
    SWEEP_RANGES,
)
from hybridforce.config.sweep_file import SweepFile, load_sweep_config

__all__ = [
    "CONTACT_NAMES",
    "MAX_YAML_BYTES",
    "MAX_YAML_NODES",
    "SUPPORTED_RANGES",
    "SWEEP_RANGES",
    "Actuator",
    "Config",
    "ControllerSpec",
    "Environment",
    "Plant",
    "Sensor",
    "Setpoint",
    "SweepFile",
    "config_from_mapping",
    "config_to_mapping",
    "default_config",
    "dump_config_yaml",
    "load_config",
    "load_sweep_config",
]
