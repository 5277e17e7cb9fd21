"""Configuration: a YAML file becomes a frozen :class:`Config`; the only reader of YAML."""

from hybridforce.config.load import *  # noqa: F403
from hybridforce.config.load import __all__  # noqa: F401
