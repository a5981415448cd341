"""Layer 7, experiments: the scenario sets (from each file's tags) and the pipeline that runs and writes them."""

from hurex_mj.experiments.pipeline import *  # noqa: F401,F403  TEMPORARY
from hurex_mj.experiments.pipeline import (PAPER_SET, EXTENDED_SET, PAPER_CONTROLLERS, SET_CHOICES,  # noqa: F401
                                           PaperResult, evaluate_targets, run_paper, execute, set_of)
