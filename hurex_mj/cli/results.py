"""``hurex-mj results --from OUT [--update README.md]``: the README's results, generated from a paper run's files."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from hurex_mj.analysis.readme_results import RESULTS_BEGIN, RESULTS_END, results_markdown
from hurex_mj.cli.common import EXIT_OK, Command
from hurex_mj.cli.info import _update, with_generated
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
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise InputError(f"--from: {folder} does not hold a paper run's metrics.json / gain_study.json ({exc})") \
            from None
    if not isinstance(records, list) or not all(isinstance(r, dict) and "scenario" in r for r in records):
        raise InputError(f"--from: {metrics} is not a list of run records")
    return records, study


def with_results(text: str, records: list[dict[str, Any]], study: list[dict[str, Any]]) -> str:
    """`text` (README.md) with the generated results between its markers."""
    return with_generated(text, RESULTS_BEGIN, RESULTS_END, results_markdown(records, study))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--from", dest="source", type=Path, default=Path("out/paper"), metavar="OUT",
                        help="the --out folder of a finished `hurex-mj paper` run (default: out/paper)")
    parser.add_argument("--update", type=Path, metavar="FILE",
                        help="rewrite the generated results of this file (between its markers) instead of printing")


def handle(args: argparse.Namespace) -> int:
    records, study = read_paper_run(args.source)
    if args.update is not None:
        return _update(args.update, lambda text: with_results(text, records, study))
    print(results_markdown(records, study))
    return EXIT_OK


COMMAND = Command("print the README's results tables from a paper run (or rewrite them in README.md)",
                  add_arguments, handle)
