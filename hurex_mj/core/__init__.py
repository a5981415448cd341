"""Layer 0, core: units, angle conventions, declared fields and their one checker, atomic files, package data.

Imports nothing else of hurex_mj, and neither MuJoCo nor matplotlib.
"""
