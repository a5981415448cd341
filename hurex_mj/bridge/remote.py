"""The remote controller: one tick's exchange with the bridge's client, as a controller's ``step``.

:class:`RemoteController` stands where an in-process controller stands in
:class:`hurex_mj.sim.runner.ClosedLoop` (controller mode), so the tick, the scenario's
controller faults, the supervisor and the log are those of ``hurex-mj run``. Its ``step``
sends the tick's MEASUREMENT and returns the client's duties:

| clock | the measurement is sent | a command is taken until | no command in time |
|---|---|---|---|
| lockstep | at once | `client_timeout` after the send (the measurement re-sent every :data:`RESEND_S`) | None (the supervisor's missed-tick safe state) and the client is :attr:`lost` |
| realtime | at wall time ``T0 + k * sample_time`` | `deadline` x the period after the send, and half a physics step before the tick's end | the last duties for `held_ticks` ticks (counted `held`), then None (counted `missed`) |

In real time the command takes effect at the physics step nearest its arrival:
:attr:`early_steps` says how many physics steps of the tick the valves still held the
previous duties (the server steps those first). The latency the watchdog sees is the
command's arrival after the send in real time, 0 in lockstep (the plant's time stands
still while it waits).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from hurex_mj.bridge import wire
from hurex_mj.bridge.endpoint import ServerEndpoint
from hurex_mj.bridge.settings import BridgeSettings

#: Real time: the last this long before a tick's time is waited for by polling the clock,
#: not sleeping (a sleep can overshoot by more than that on a busy or virtual machine), s.
POLL_S = 0.0005
#: Lockstep: the measurement is sent again after this long without its command (a lost datagram), s.
RESEND_S = 0.25


class RemoteController:
    """The client on the far side of `endpoint`, answering one tick at a time."""

    def __init__(self, endpoint: ServerEndpoint, settings: BridgeSettings, sample_time: float, timestep: float,
                 n_ticks: int, supervisor: Any = None) -> None:
        self.endpoint, self.settings = endpoint, settings
        self.sample_time, self.timestep = float(sample_time), float(timestep)
        self.realtime = settings.clock == "realtime"
        self._steps = int(round(sample_time / timestep))
        # real time: taken until this long after the send, before the tick's last half step,
        # and never later than the supervisor's watchdog allows (a command in time is never late)
        self._wait = min(settings.deadline * sample_time, sample_time - 0.5 * timestep)
        if supervisor is not None:
            self._wait = min(self._wait, supervisor.settings.latency_limit)
        self.supervisor = supervisor
        self.send_times = np.full(n_ticks, np.nan)
        self.latencies = np.full(n_ticks, np.nan)
        self.reset()

    @property
    def command_wait(self) -> float:
        """Real time: how long after its measurement's send a command is taken, s."""
        return self._wait

    def reset(self) -> None:
        self.latency = 0.0
        self.early_steps = 0
        self.lost = False
        self.lost_at: int | None = None  # the tick whose command never came
        self.failure: BaseException | None = None  # the socket's error that lost the client
        self.defect: BaseException | None = None  # a bug of the bridge's own, raised by the server
        self.held = self.missed = 0
        self._without = 0  # ticks in a row without a command
        self._last: tuple[float, float] = (0.0, 0.0)
        self._start: float | None = None
        self._last_heard: float | None = None  # set at the first send: the wait for HELLO is not silence

    def step(self, t: float, measurement: Any, reference: Any) -> tuple[float, float] | None:
        """The client's duties for the tick at `t` s (None: none, the supervisor's missed tick).
        Nothing raises out of here: a socket error loses the client (:attr:`failure`), any
        other error is kept as :attr:`defect` for the server to raise, never handed to the
        watchdog as if the controller had raised it."""
        seq = int(round(t / self.sample_time))
        try:
            return self._exchange(seq, t, measurement, reference)
        except OSError as exc:
            self.failure = exc
        except Exception as exc:  # noqa: BLE001 - raised by the server once the files are written
            self.defect = exc
        self.lost, self.lost_at = True, seq
        self.latency, self.early_steps = 0.0, 0
        return None

    def _exchange(self, seq: int, t: float, measurement: Any, reference: Any) -> tuple[float, float] | None:
        sent = self.endpoint.send_measurement(seq, self._values(t, measurement, reference))
        if self._last_heard is None:
            self._last_heard = sent
        self.send_times[seq] = sent
        command = self._realtime_command(seq, sent) if self.realtime else self._lockstep_command(seq, sent)
        if command is None:
            return self._without_command(seq)
        latency = command.arrival - sent
        self.latencies[seq] = latency
        self._without, self._last, self._last_heard = 0, command.duties, command.arrival
        if self.realtime:
            self.latency = latency
            self.early_steps = min(int(round(latency / self.timestep)), self._steps - 1)
        return command.duties

    def _lockstep_command(self, seq: int, sent: float):
        until = sent + self.settings.client_timeout
        while True:
            command = self.endpoint.receive_command(seq, min(until, time.perf_counter() + RESEND_S))
            if command is not None or time.perf_counter() >= until:
                return command
            self.endpoint.resend_measurement()

    def _realtime_command(self, seq: int, sent: float):
        return self.endpoint.receive_command(seq, sent + self._wait, strict=True)

    def _without_command(self, seq: int) -> tuple[float, float] | None:
        """Lockstep: the client is lost. Real time: the last duties held, then a missed tick;
        silence beyond `client_timeout` loses the client. A lost client's tick is always a
        missed one, so the supervisor has latched its safe state when the run ends."""
        self.latency, self.early_steps = 0.0, 0
        self._without += 1
        if not self.realtime or time.perf_counter() - self._last_heard > self.settings.client_timeout:
            self.lost, self.lost_at = True, seq
        elif self._without <= self.settings.held_ticks:
            self.held += 1
            return self._last
        self.missed += 1
        return None

    def pace(self, seq: int) -> None:
        """Real time: sleep until tick `seq`'s wall time (the first tick sets the origin), every
        tick, asked or not (a tick whose controller fault skips the exchange takes its time too);
        lockstep: nothing."""
        if not self.realtime:
            return
        now = time.perf_counter()
        if self._start is None:
            self._start = now - seq * self.sample_time
        target = self._start + seq * self.sample_time
        polled = min(POLL_S, 0.2 * self.sample_time)
        if target - now > polled:
            time.sleep(target - now - polled)
        while time.perf_counter() < target:  # the last fraction of a millisecond: polled, see POLL_S
            pass

    def _values(self, t: float, m: Any, r: Any) -> dict:
        supervisor = self.supervisor
        state = cause = None
        if supervisor is not None:
            state = supervisor.state
            cause = supervisor.events[-1].cause if supervisor.events else None
        return {"safe_state": wire.code_of(state, wire.SAFE_STATE_CODES),
                "last_cause": wire.code_of(cause, wire.CAUSE_CODES),
                "time": t, "measured_time": float(m.time), "knee": float(m.knee),
                "knee_velocity": float(m.knee_velocity), "hip": float(m.hip),
                "force_flexor": float(m.cable_forces[0]), "force_extensor": float(m.cable_forces[1]),
                "pressure_flexor": float(m.pressures_bar[0]), "pressure_extensor": float(m.pressures_bar[1]),
                **{slot: float(getattr(r, name)) for slot, name in wire.REFERENCE_SLOTS.items()}}

    def figures(self) -> dict:
        """The session's timing figures: command latency and (real time) the send period's jitter, us."""
        out = {"held_ticks": self.held, "missed_ticks": self.missed, "latency_us": _stats(self.latencies * 1e6)}
        if self.realtime:  # between consecutive ticks only (a skipped tick leaves a NaN)
            out["period_jitter_us"] = _stats(np.abs(np.diff(self.send_times) - self.sample_time) * 1e6)
        return out


def _stats(values: np.ndarray) -> dict:
    values = values[np.isfinite(values)]
    if not len(values):
        return {"count": 0}
    return {"count": int(len(values)), "median": float(np.median(values)), "p99": float(np.percentile(values, 99)),
            "max": float(values.max())}


__all__ = ["RemoteController", "RESEND_S"]
