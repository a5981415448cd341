"""Layer 7, experiments: the scenario sets (from each file's tags) and the pipeline that runs and writes them.

``sets`` (which scenarios, from their tags), ``runs`` (one scenario x controller and its
files), ``paper`` (``hurex-mj paper``: every run of the chosen sets, metrics.json, REPORT.md).
"""

from __future__ import annotations

from hurex_mj.analysis.metrics import json_safe
from hurex_mj.analysis.report_tables import SPASTICITY_PAIR
from hurex_mj.analysis.targets import PAPER_CONTROLLERS, TargetResult, evaluate_targets
from hurex_mj.core.files import write_json, write_text
from hurex_mj.experiments import sets
from hurex_mj.experiments.paper import PaperResult, earlier_records, paper_jobs, run_paper
from hurex_mj.experiments.runs import (
    VIDEO_CAMERA,
    VIDEO_FPS,
    VIDEO_SIZE,
    Job,
    VideoSettings,
    VideoUnavailable,
    check_video,
    execute,
    record_video,
    run_folder,
    run_job,
    write_run,
)
from hurex_mj.experiments.sets import (
    SET_CHOICES,
    PaperEntry,
    extended_set,
    paper_set,
    select_scenarios,
    set_of,
    set_scenarios,
)

__all__ = ["json_safe", "SPASTICITY_PAIR", "TargetResult", "write_json", "write_text", "PAPER_CONTROLLERS",
           "evaluate_targets", "PaperResult", "earlier_records", "paper_jobs", "run_paper",
           "VIDEO_CAMERA", "VIDEO_FPS", "VIDEO_SIZE", "Job", "VideoSettings", "VideoUnavailable", "check_video",
           "execute", "record_video", "run_folder", "run_job", "write_run", "SET_CHOICES", "PaperEntry",
           "extended_set", "paper_set", "select_scenarios", "set_of", "set_scenarios"]

#: PAPER_SET and EXTENDED_SET of 0.1, read from the scenario files' tags on use.
__getattr__ = sets.__getattr__
