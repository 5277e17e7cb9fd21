"""The ``hforce`` command line (typer): parse, make one library call, render.

:mod:`hybridforce.cli.app` is the app and ``main``; one module per command.
"""

__all__: list[str] = []

__all__: list[str] = []
