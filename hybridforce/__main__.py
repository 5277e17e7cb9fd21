"""``python -m hybridforce``: the same as the ``hforce`` command."""

from .cli import main

main()
