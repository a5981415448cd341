"""One served run: a scenario's plant (twin, patient, sensors, faults, supervisor, log) closing its loop over the bridge, and its files.

:func:`serve` builds the scenario as ``hurex-mj run`` does (the controller named only
gives the period and the initial co-contraction; the controller itself is the client's),
waits for a client, runs the tick of :class:`hurex_mj.sim.runner.ClosedLoop` with a
:class:`~hurex_mj.bridge.remote.RemoteController`, and writes ``log.npz``, ``log.csv``,
``metrics.json`` (the run's record plus a ``bridge`` object) and the figures into
``<out>/<scenario>/bridge/``, whole (staged and swapped in), also when a lost client ends
the run early (its end in the safe state is the result). A run that is interrupted
(Ctrl-C) or hits a physically impossible state (or a defect) keeps its log and metrics up
to then in ``<out>/<scenario>/bridge.partial/``, without figures, and the old run folder
stays as it was.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from hurex_mj.bridge.endpoint import ServerEndpoint
from hurex_mj.bridge.remote import RemoteController
from hurex_mj.bridge.settings import BridgeSettings
from hurex_mj.core.files import replace_folder, staging_folder
from hurex_mj.experiments.fault_checks import fault_figures
from hurex_mj.experiments.record import run_record
from hurex_mj.experiments.runs import run_folder, write_run
from hurex_mj.plant.twin import PhysicallyImpossibleState
from hurex_mj.sim.build import build
from hurex_mj.sim.runner import ClosedLoop
from hurex_mj.sim.scenario import Scenario

#: The run folder's name under the scenario's (a fixed name: no string from the client becomes a path).
FOLDER = "bridge"
#: Ends whose log is no whole run: written to ``bridge.partial/`` without figures, the
#: run folder left as it was (as ``hurex-mj run`` keeps an interrupted run aside).
BROKEN = ("impossible_state", "server_error", "interrupted")


class ClientLost(RuntimeError):
    """The client stopped answering; the run ended in the safe state with its files written."""

    def __init__(self, message: str, record: dict) -> None:
        super().__init__(message)
        self.record = record


@dataclass(frozen=True)
class Outcome:
    """How a served run ended: an END reason and the tick it ended at."""

    reason: str
    tick: int


def serve(scenario: Scenario, controller_name: str, settings: BridgeSettings, out_dir: Path | str, *,
          figures: bool = True, duration: float | None = None,
          on_ready: Callable[[str, int], None] | None = None) -> dict[str, Any]:
    """Serve one run of `scenario` to one client; returns the metrics record (also in metrics.json).

    `on_ready(host, port)` is called once the socket is bound, before the wait for HELLO.
    Raises :class:`~hurex_mj.bridge.endpoint.NoClient` when no client came,
    :class:`ClientLost` (after writing the files) when the client stopped answering, and a
    PhysicallyImpossibleState or KeyboardInterrupt unchanged after writing the files.
    """
    out_dir = Path(out_dir)
    with ServerEndpoint(settings) as endpoint:  # bound first: a port in use is reported before any work
        setup = build(scenario, controller_name, duration=duration)
        if on_ready is not None:
            on_ready(endpoint.host, endpoint.port)
        remote = RemoteController(endpoint, settings, setup.controller.sample_time, setup.twin.params.timestep,
                                  max(1, int(round(setup.duration / setup.controller.sample_time))), setup.supervisor)
        loop = ClosedLoop(setup.twin, remote, setup.reference, setup.duration,
                          initial_mean_force=setup.initial_mean_force, supervisor=setup.supervisor,
                          faults=setup.faults)
        endpoint.accept(settings.connect_timeout, sample_time=loop.sample_time, n_ticks=loop.n_ticks,
                        clock=settings.clock,
                        deadline=remote.command_wait if remote.realtime else settings.client_timeout,
                        held_ticks=settings.held_ticks, scenario=scenario.name)
        tic = time.perf_counter()
        outcome, error = _run(loop, remote)
        endpoint.end(outcome.reason, outcome.tick)
        record = _write(setup, loop, remote, endpoint, out_dir, figures, outcome, time.perf_counter() - tic)
    if isinstance(error, PhysicallyImpossibleState):
        raise error.during(scenario.name, FOLDER, outcome.tick * loop.sample_time).kept(
            str(out_dir / record["folder"]), "log") from error
    if error is not None:
        raise error
    if outcome.reason == "client_lost":
        raise ClientLost(lost_message(remote, loop, settings) + f"; files in {out_dir / record['folder']}", record)
    return record


def lost_message(remote: RemoteController, loop: ClosedLoop, settings: BridgeSettings) -> str:
    """What happened when the client was lost: why, at which tick, and what the valves did."""
    tick = remote.lost_at if remote.lost_at is not None else loop.tick
    why = (f"the client's address became unreachable ({remote.failure})" if remote.failure is not None
           else f"the client sent no command for {settings.client_timeout:g} s")
    supervisor = loop.supervisor
    if supervisor is None:
        valves = "no supervisor ([safety] enabled = false): the valves held the last duties"
    elif supervisor.state is not None:
        valves = f"the supervisor's safe state {supervisor.state}"
    else:
        valves = "the supervisor did not trip"
    return f"{why} at tick {tick} (t = {tick * loop.sample_time:.2f} s); the run ended in {valves}"



def _run(loop: ClosedLoop, remote: RemoteController) -> tuple[Outcome, BaseException | None]:
    """Drive `loop` until its end, a lost client or an exception (returned, to be raised
    once the files are written)."""
    twin, dt = loop.twin, remote.timestep
    previous = tuple(twin.duties)
    try:
        with twin.callbacks():
            while True:
                remote.pace(loop.tick)
                duties = loop.decide()
                if duties is None:
                    return Outcome("done", loop.tick), None
                early, remote.early_steps = remote.early_steps, 0
                if early:  # real time: the valves held the previous duties until the command came
                    twin.step(previous, early * dt)
                twin.step(duties, loop.sample_time - early * dt)
                previous = duties
                loop.observe()
                if remote.defect is not None:
                    loop.finish()
                    return Outcome("server_error", loop.tick), remote.defect
                if remote.lost:
                    loop.finish()
                    return Outcome("client_lost", loop.tick), None
    except PhysicallyImpossibleState as exc:
        loop.finish()
        return Outcome("impossible_state", loop.tick), exc
    except KeyboardInterrupt as exc:
        loop.finish()
        return Outcome("interrupted", loop.tick), exc
    except Exception as exc:  # a defect: the files so far are still written, then it is raised
        loop.finish()
        return Outcome("server_error", loop.tick), exc


def _write(setup: Any, loop: ClosedLoop, remote: RemoteController, endpoint: ServerEndpoint, out_dir: Path,
           figures: bool, outcome: Outcome, wall: float) -> dict[str, Any]:
    scenario = setup.scenario
    log = loop.run_log()
    record = {**run_record(log, scenario, FOLDER), "wall_s": wall}
    if scenario.faults:
        record["fault"] = fault_figures(log, scenario)
    record["bridge"] = {"clock": endpoint_clock(remote), "ended": outcome.reason, "ticks_run": outcome.tick,
                        "ticks_planned": loop.n_ticks, "plant_controller": setup.controller_name,
                        **endpoint.counts.as_dict(), **remote.figures()}
    folder = run_folder(out_dir, scenario.name, FOLDER)
    record["folder"] = str(folder.relative_to(out_dir))
    staging = staging_folder(folder)
    broken = outcome.reason in BROKEN
    record["files"] = write_run(staging, log, record, f"{scenario.name}, bridge client",
                                figures and not broken and len(log.time) > 1)
    if broken:  # the log up to the failure, for diagnosis: kept aside, never in the run's place
        record["folder"] = str(staging.relative_to(out_dir))
    else:
        replace_folder(staging, folder)
    return record


def endpoint_clock(remote: RemoteController) -> str:
    return "realtime" if remote.realtime else "lockstep"


__all__ = ["serve", "ClientLost", "Outcome", "FOLDER"]
