"""One run of the closed loop, every method (``driver.METHODS``); never imports synthesis.

``results`` (what a run returns), ``engine`` (the event loop shared by the
continuous methods), ``exact`` (closed form), ``ivp`` (scipy's DOP853, the
cross-check and the non-affine contact models), ``robot_loop`` (the sampled,
delayed, filtered robot loop), ``sampled_batch`` (many noisy sampled runs at
once), ``batch`` (many exact runs at once), ``driver`` (:func:`simulate`).
"""

__all__: list[str] = []
