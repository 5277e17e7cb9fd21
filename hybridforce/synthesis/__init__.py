"""Section V in closed form: the design and its certificates; never simulates.

``design`` (Lemma 5.1, items a)-e), the checks), ``certify`` (every certified
set, scalar and array), ``robust`` (one controller for a box of surfaces).
"""

__all__: list[str] = []
