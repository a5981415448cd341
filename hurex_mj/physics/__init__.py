"""Layer 1, physics: the twin's parameters and the pneumatic equations (eqs 7-10, 13-14), free of MuJoCo.

``params`` (TwinParams), ``pneumatic_kernel`` (the scalar math, written once), ``pma``
(its vectorised public API) and ``statics`` (static equilibrium).
"""
