"""The sweep room: a spec of axes over a base scenario, its cases, the backends that run them, the report section.

``spec`` (the sweep file and its checks), ``design`` (grid, random, Latin hypercube: the
cases, each a checked scenario), ``task`` (one run of a case and its outcome), ``lockstep``
(a group of runs stepped together), ``backends`` (where the runs execute: the registry
:data:`~hurex_mj.experiments.sweep.backends.SWEEP_BACKENDS`), ``run`` (``hurex-mj sweep``: run,
resume, table, plots, SWEEP.md), ``paper`` (the shipped sweeps as a section of REPORT.md).
"""
