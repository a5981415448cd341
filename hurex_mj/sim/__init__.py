"""Layer 5, sim: scenarios, the closed-loop runner and its RunLog, the dm_env environment, the speed benchmark.

(Layer 4 is ``hurex_mj.controllers``, mapped from the top-level ``controllers/`` folder.)
"""
