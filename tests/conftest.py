"""Test configuration.

Hypothesis runs derandomized by default, so CI checks the same examples on
every run and cannot fail by the luck of the draw; explore new examples with
``python -m pytest --hypothesis-profile=explore``.
"""

from hypothesis import settings

settings.register_profile("default", derandomize=True, deadline=None, print_blob=True)
settings.register_profile(
    "explore", derandomize=False, deadline=None, max_examples=500, print_blob=True
)
settings.load_profile("default")
