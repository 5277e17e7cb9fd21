"""``python -m hybridforce``: the same as the ``hforce`` command."""

from hybridforce.cli.app import main

main()
