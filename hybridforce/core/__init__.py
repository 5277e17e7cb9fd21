"""The paper's objects and the closed form of one piece; imports nothing above it.

``model`` (LoopParams, Flow, the controllers kappa_P and kappa_F, Guard, V_F),
``contact`` (the contact models, a registry), ``laws`` (the switching laws, a
registry), ``robot`` (the robot around the loop), ``closed_form`` and
``closed_form_arrays`` (one piece integrated exactly, and its events), ``roots``
(scalar root finding and bounded minimisation).
"""

__all__: list[str] = []
