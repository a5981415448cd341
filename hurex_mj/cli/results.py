"""``hurex-mj results [--from OUT] [--faults OUT] [--update FILE]``: the documentation's results tables, generated from paper and fault-set runs."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any, Callable

from hurex_mj.analysis.fault_table import check_written
from hurex_mj.analysis.results_pages import (
    FAULTS_BEGIN,
    FAULTS_END,
    RESULTS_BEGIN,
    RESULTS_END,
    fault_results_markdown,
    results_markdown,
)
from hurex_mj.cli.common import EXIT_OK, Command
from hurex_mj.cli.info import update_generated_file, with_generated
from hurex_mj.core.fields import InputError, MissingInput


def read_paper_run(folder: Path) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The records (``metrics.json``) and gain-study rows (``gain_study.json``, optional) of
    the ``hurex-mj paper`` output `folder`."""
    metrics = folder / "metrics.json"
    if not metrics.is_file():
        raise MissingInput(f"--from: {metrics} not found: give the --out folder of a finished `hurex-mj paper` run")
    try:
        records = json.loads(metrics.read_text(encoding="utf-8"))
        study_file = folder / "gain_study.json"
        study = json.loads(study_file.read_text(encoding="utf-8"))["rows"] if study_file.is_file() else []
    except (ValueError, KeyError, TypeError) as exc:  # ValueError: bad JSON or not UTF-8
        raise InputError(f"--from: {folder} does not hold a paper run's metrics.json / gain_study.json ({exc})") \
            from None
    if not isinstance(records, list) or not all(isinstance(r, dict) and {"scenario", "controller"} <= set(r)
                                                for r in records):
        raise InputError(f"{metrics} is not a list of run records (each with its scenario and controller)")
    return records, study


def fault_results(folder: Path) -> str:
    """The fault-set block of docs/faults.md from the ``hurex-mj paper --set faults`` output `folder`."""
    records, _ = read_paper_run(folder)
    if not any("fault" in r for r in records):
        raise InputError(f"--faults: {folder / 'metrics.json'} holds no fault-set run (`hurex-mj paper --set faults`)")
    return _rendered(folder, lambda: fault_results_markdown(records, lambda record: check_written(folder, record)))


def _rendered(folder: Path, render: Callable[[], str]) -> str:
    """`render()`, a record that lacks a figure the tables need being the folder's fault (exit 2)."""
    try:
        return render()
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"{folder}: a run record lacks a figure the results tables need ({type(exc).__name__}: "
                         f"{exc}); was it written by this version's `hurex-mj paper`?") from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--from", dest="source", type=Path, default=None, metavar="OUT",
                        help="the --out folder of a finished `hurex-mj paper` run (default: out/paper, unless only "
                             "--faults is given)")
    parser.add_argument("--faults", type=Path, default=None, metavar="OUT",
                        help="the --out folder of a finished `hurex-mj paper --set faults` run")
    parser.add_argument("--update", type=Path, metavar="FILE",
                        help="rewrite the generated results of this file (between its markers) instead of printing")


def handle(args: argparse.Namespace) -> int:
    source = args.source if args.source is not None or args.faults is not None else Path("out/paper")
    blocks = []  # (begin, end, content), every input read before anything is written
    if source is not None:
        records, study = read_paper_run(source)
        blocks.append((RESULTS_BEGIN, RESULTS_END, _rendered(source, lambda: results_markdown(records, study))))
    if args.faults is not None:
        blocks.append((FAULTS_BEGIN, FAULTS_END, fault_results(args.faults)))
    if args.update is not None:
        def rewrite(text: str) -> str:
            for begin, end, content in blocks:
                text = with_generated(text, begin, end, content)
            return text
        return update_generated_file(args.update, rewrite)
    print("\n\n".join(content for _, _, content in blocks))
    return EXIT_OK


COMMAND = Command("print the results tables of docs/results.md and docs/faults.md from paper and fault-set runs "
                  "(or rewrite them in those files)",
                  add_arguments, handle)
