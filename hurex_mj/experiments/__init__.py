"""Layer 7, experiments: the scenario sets (from each file's tags) and the pipeline that runs and writes them.

``sets`` (which scenarios, from their tags), ``record`` (a finished run's record),
``runs`` (one scenario x controller and its files), ``worker_pool`` (the one process
pool), ``gain_study``, ``paper`` (``hurex-mj paper``: every run of the chosen sets,
metrics.json, REPORT.md), ``safe_states`` and ``fault_checks`` (the fault set's checks),
and the ``sweep`` room (``hurex-mj sweep``).
"""

from __future__ import annotations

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

__all__ = ["PaperResult", "earlier_records", "paper_jobs", "run_paper",
           "VIDEO_CAMERA", "VIDEO_FPS", "VIDEO_SIZE", "Job", "VideoSettings", "VideoUnavailable", "check_video",
           "execute", "record_video", "run_folder", "run_job", "write_run", "SET_CHOICES", "PaperEntry",
           "extended_set", "paper_set", "select_scenarios", "set_of", "set_scenarios"]
