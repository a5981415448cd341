"""Real-time benchmark of the bridge: served runs at 100 Hz and 1 kHz, lockstep and real time, each with its client in another process, as figures.

``hurex-mj bench-bridge`` (:mod:`hurex_mj.cli.bench`) prints the table and writes the
figures as JSON. Each run is the two commands a user types: ``hurex-mj serve SCENARIO
--controller ff_pid --clock CLOCK --port 0`` and, once it listens, ``hurex-mj drive
SCENARIO --controller ff_pid`` (two fresh processes, as an external controller would be);
the figures are the served run's ``metrics.json``. Nothing here is asserted: the timing
depends on the machine's load, so the 1-minute load average is recorded before and
after every run, and the issue's targets (:data:`TARGET_P99_JITTER_US`,
:data:`TARGET_RMSE_RATIO`, at :data:`TARGET_RATE`) are reported as met or not.

The machine's timer is measured too (:func:`sleep_overshoot`): the real-time clock sleeps
towards each tick and polls the rest (:mod:`hurex_mj.bridge.remote`), so a sleep that
overshoots by more than the polled part is period jitter.
"""

from __future__ import annotations

import json
import os
import queue
import re
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Sequence

import numpy as np

from hurex_mj.bridge.serve import FOLDER
from hurex_mj.sim.scenario import load_scenario, make_controller, resolve


@dataclass(frozen=True)
class Case:
    """One controller rate: a shipped scenario, with its controllers' period set to
    `sample_time` (s) when given (a variant written beside the runs, see :func:`scenario_file`)."""

    rate: str
    scenario: str
    sample_time: float | None = None
    suffix: str = ""


#: The rates measured: the paper's 100 Hz, and 1 kHz (the same sine with ``sample_time = 0.001``;
#: the twin's 1 ms physics step divides it). The 1 kHz variant is not shipped: the shipped
#: scenarios are checked in lockstep batches, which hold one controller period.
CASES = (Case("100 Hz", "nominal_sine"), Case("1 kHz", "nominal_sine", 0.001, "_1khz"))
#: The two clock modes, each case run in both.
CLOCKS = ("lockstep", "realtime")
#: The client: the shipped controller the issue names for the nominal sine.
CONTROLLER = "ff_pid"
#: Issue 21's real-time targets, at this rate only: p99 period jitter (us) and real-time RMSE / lockstep RMSE.
TARGET_RATE = "100 Hz"
TARGET_P99_JITTER_US = 1000.0
TARGET_RMSE_RATIO = 1.10
#: Wall-clock allowance for a process to start and say it listens, s (imports, native callbacks from the cache).
STARTUP_S = 60.0
#: Sleeps timed by :func:`sleep_overshoot`, and the sleep asked for, s (a 1 kHz tick's order).
SLEEP_SAMPLES, SLEEP_REQUEST_S = 500, 0.001


class BenchmarkError(RuntimeError):
    """A served run did not produce its metrics (a process failed or hung): its output is in the message."""


def _command(*args: str) -> list[str]:
    """``hurex-mj ARGS`` in a fresh interpreter (run in the output folder: ``-m`` puts the
    current folder first on the path, and a source checkout there is not the installed package)."""
    return [sys.executable, "-m", "hurex_mj", *args]


def _lines_into(stream: IO[str], lines: "queue.Queue[str]") -> None:
    for line in stream:
        lines.put(line)


def _stop(process: subprocess.Popen) -> None:
    if process.poll() is None:
        process.kill()
        process.wait()


def served_run(scenario: str, clock: str, duration: float, out: Path | str,
               controller: str = CONTROLLER) -> dict:
    """One served run of `scenario` (`clock`: "lockstep" or "realtime", `duration` simulated
    s) with ``hurex-mj drive`` as its client in another process; returns its metrics record
    (``metrics.json``) with the load averages around it. :class:`BenchmarkError` when a
    process fails without metrics, or the pair outlasts its allowance."""
    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    if scenario.endswith(".toml"):
        scenario = str(Path(scenario).resolve())
    metrics = out / load_scenario(scenario).name / FOLDER / "metrics.json"
    if metrics.exists():
        metrics.unlink()
    allowance = 2 * STARTUP_S + 10.0 * duration  # lockstep at 1 kHz on a loaded machine is slower than real time
    load_before = os.getloadavg()[0]
    server = subprocess.Popen(_command("serve", scenario, "--controller", controller, "--clock", clock, "--port", "0",
                                       "--duration", repr(float(duration)), "--no-figures", "--out", str(out),
                                       "--connect-timeout", str(STARTUP_S)),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=out)
    server_err: queue.Queue[str] = queue.Queue()
    reader = threading.Thread(target=_lines_into, args=(server.stderr, server_err), daemon=True)
    reader.start()
    client = None
    try:
        port = _port(server_err, server, time.monotonic() + STARTUP_S)
        client = subprocess.run(_command("drive", scenario, "--controller", controller, "--port", str(port)),
                                capture_output=True, text=True, timeout=allowance, cwd=out)
        server.wait(timeout=STARTUP_S)
    except subprocess.TimeoutExpired:
        raise BenchmarkError(f"{scenario} ({clock}): the server and its client did not finish within "
                             f"{allowance:g} s") from None
    finally:
        _stop(server)
    reader.join(timeout=5.0)
    server_out = server.stdout.read() if server.stdout is not None else ""
    if not metrics.exists():
        errors = "".join(server_err.queue).strip()
        client_errors = client.stderr.strip() if client is not None else ""
        raise BenchmarkError(f"{scenario} ({clock}): no metrics from the served run (server exit {server.returncode}: "
                             f"{errors or server_out.strip()}; client: {client_errors})")
    record = json.loads(metrics.read_text(encoding="utf-8"))
    record["load"] = {"before": load_before, "after": os.getloadavg()[0]}
    record["exit"] = {"server": server.returncode, "client": client.returncode}
    return record


def _port(lines: "queue.Queue[str]", server: subprocess.Popen, until: float) -> int:
    """The port of the server's one ``listening on HOST:PORT`` line on stderr."""
    seen = []
    while time.monotonic() < until:
        try:
            line = lines.get(timeout=0.2)
        except queue.Empty:
            if server.poll() is not None and lines.empty():
                break
            continue
        seen.append(line)
        if "listening on" in line:
            return int(line.rsplit(":", 1)[1])
    raise BenchmarkError(f"the server did not say it listens within {STARTUP_S:g} s (exit {server.poll()}): "
                         f"{''.join(seen).strip()}")


def scenario_file(case: Case, folder: Path | str) -> str:
    """The scenario `case` runs: the shipped name, or the shipped file with
    ``[controller] sample_time`` added, written to `folder` as ``<name><suffix>.toml``."""
    if case.sample_time is None:
        return case.scenario
    text = resolve(case.scenario).read_text(encoding="utf-8")
    if re.search(r"^\s*\[\s*controller\b", text, re.M):
        raise BenchmarkError(f"scenario {case.scenario!r} has a [controller] table already: its {case.rate} "
                             "variant cannot add one")
    path = Path(folder).resolve() / f"{case.scenario}{case.suffix}.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f"{text.rstrip()}\n\n# the bridge benchmark's {case.rate} variant\n[controller]\n"
                    f"sample_time = {case.sample_time!r}\n", encoding="utf-8")
    load_scenario(path)  # a variant that does not load is a defect here, not in a served run
    return str(path)


def run_figures(record: dict) -> dict:
    """The benchmark's figures of one served run's record."""
    bridge = record["bridge"]
    wall = record["wall_s"]
    return {"ended": bridge["ended"], "ticks_run": bridge["ticks_run"], "ticks_planned": bridge["ticks_planned"],
            "wall_s": wall, "ticks_per_s": bridge["ticks_run"] / wall if wall > 0 else float("nan"),
            "period_jitter_us": bridge.get("period_jitter_us", {"count": 0}), "latency_us": bridge["latency_us"],
            "held_ticks": bridge["held_ticks"], "missed_ticks": bridge["missed_ticks"],
            "dropped_total": bridge["dropped_total"], "dropped": bridge["dropped"],
            "commands_accepted": bridge["commands_accepted"], "event_count": record["event_count"],
            "rmse_deg": record["rmse_deg"], "load_1min": record["load"], "exit": record["exit"]}


def sleep_overshoot(samples: int = SLEEP_SAMPLES, request: float = SLEEP_REQUEST_S) -> dict:
    """How much later than asked ``time.sleep(request)`` returns here, us (median, p99, max)."""
    late = np.empty(samples)
    for k in range(samples):
        tic = time.perf_counter()
        time.sleep(request)
        late[k] = time.perf_counter() - tic - request
    late *= 1e6
    return {"request_us": request * 1e6, "count": samples, "median": float(np.median(late)),
            "p99": float(np.percentile(late, 99)), "max": float(late.max()), "load_1min": os.getloadavg()[0]}


def run_benchmark(duration: float, out: Path | str, cases: Sequence[Case] = CASES) -> dict:
    """Every case in both clocks (`duration` simulated s each, the runs' files under `out`),
    the timer, and the issue's targets: the figures of :func:`format_table`."""
    figures: dict = {"settings": {"duration_s": duration, "controller": CONTROLLER, "cpus": os.cpu_count()},
                     "sleep_overshoot_us": sleep_overshoot(), "cases": {}}
    for case in cases:
        scenario = scenario_file(case, out)
        runs = {clock: run_figures(served_run(scenario, clock, duration, Path(out) / clock)) for clock in CLOCKS}
        lockstep_rmse = runs["lockstep"]["rmse_deg"]
        ratio = runs["realtime"]["rmse_deg"] / lockstep_rmse if lockstep_rmse > 0 else float("nan")
        period = make_controller(load_scenario(scenario), CONTROLLER).sample_time
        figures["cases"][case.rate] = {"scenario": scenario, "sample_time_s": period, **runs, "rmse_ratio": ratio}
    if TARGET_RATE in figures["cases"]:
        case = figures["cases"][TARGET_RATE]
        p99 = case["realtime"]["period_jitter_us"].get("p99", float("nan"))
        figures["targets"] = {"rate": TARGET_RATE,
                              "p99_jitter_us": {"value": p99, "target": TARGET_P99_JITTER_US,
                                                "met": bool(p99 <= TARGET_P99_JITTER_US)},
                              "rmse_ratio": {"value": case["rmse_ratio"], "target": TARGET_RMSE_RATIO,
                                             "met": bool(case["rmse_ratio"] <= TARGET_RMSE_RATIO)}}
    return figures


def _triple(stats: dict) -> str:
    return f"{stats['median']:.0f} / {stats['p99']:.0f} / {stats['max']:.0f}" if stats.get("count") else "-"


def format_table(figures: dict) -> str:
    """The benchmark as a Markdown table, the issue's targets and the timer below it."""
    settings = figures["settings"]
    lines = [f"bridge: {settings['controller']} client in another process, {settings['duration_s']:g} s simulated "
             f"per run, {settings['cpus']} CPUs; load = 1-minute load average before -> after the run", "",
             "| rate | clock | ended | ticks/s | period jitter med / p99 / max (us) | command latency med / p99 / max "
             "(us) | held | missed | dropped | events | RMSE (deg) | load |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for rate, case in figures["cases"].items():
        for clock in CLOCKS:
            r = case[clock]
            lines.append(f"| {rate} | {clock} | {r['ended']} ({r['ticks_run']}/{r['ticks_planned']}) | "
                         f"{r['ticks_per_s']:.0f} | {_triple(r['period_jitter_us'])} | {_triple(r['latency_us'])} | "
                         f"{r['held_ticks']} | {r['missed_ticks']} | {r['dropped_total']} | {r['event_count']} | "
                         f"{r['rmse_deg']:.4f} | {r['load_1min']['before']:.2f} -> {r['load_1min']['after']:.2f} |")
    lines += ["", "| rate | RMSE real time / lockstep |", "|---|---|"]
    lines += [f"| {rate} | {case['rmse_ratio']:.3f} |" for rate, case in figures["cases"].items()]
    targets = figures.get("targets")
    if targets:
        jitter, ratio = targets["p99_jitter_us"], targets["rmse_ratio"]
        lines += ["", f"issue 21's targets at {targets['rate']}: p99 period jitter {jitter['value']:.0f} us "
                  f"(at most {jitter['target']:g}: {'met' if jitter['met'] else 'NOT met'}), RMSE ratio "
                  f"{ratio['value']:.3f} (at most {ratio['target']:g}: {'met' if ratio['met'] else 'NOT met'})"]
    sleep = figures["sleep_overshoot_us"]
    lines += ["", f"timer: time.sleep({sleep['request_us'] / 1e3:g} ms) returns late by {_triple(sleep)} us "
              f"(median / p99 / max of {sleep['count']}, load {sleep['load_1min']:.2f})"]
    return "\n".join(lines)


__all__ = ["Case", "CASES", "CLOCKS", "CONTROLLER", "TARGET_RATE", "TARGET_P99_JITTER_US", "TARGET_RMSE_RATIO",
           "BenchmarkError", "served_run", "scenario_file", "run_figures", "sleep_overshoot", "run_benchmark", "format_table"]
