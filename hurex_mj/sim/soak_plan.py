"""The random plan of a soak run: faults armed and cleared, torque pulses and patient tone changes, from one seed.

Drawn once from a seeded ``numpy.random.Generator`` before the run starts, so a soak is
reproducible from its settings. Every fault is one of :mod:`hurex_mj.plant.faults`' kinds
with the parameters of the shipped fault set (``scenarios/faults``) or drawn around them,
active from its arming time until it is cleared; faults never overlap, and after each one
the plan leaves a quiet gap (the supervisor is reset when the fault clears, and the
controller recovers the gait). The disturbances are knee loads the controllers do not
know about: spasm-like torque pulses, and changes of the patient's tone (a constant
torque for tens of seconds, as a patient who starts to push or resist).

| fault kinds | window | why |
|---|---|---|
| glitches: encoder spike, late controller tick, missed ticks | 10-50 ms | what the fault set injects; longer, a spike is an offset and a late tick a dead controller |
| every other kind | `fault_min_s` to `fault_max_s` | long enough for the slowest detection of the fault set (about 1 s) |

:data:`UNDETECTABLE` lists the kinds the supervisor is not expected to see (the fault
set's finding: a 200 ms valve lag loses nothing and raises nothing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from hurex_mj.core.fields import Field, Flag, check_declared, declare
from hurex_mj.core.units import LONGEST_RUN_S
from hurex_mj.plant import faults as kinds
from hurex_mj.plant.disturbances import ConstantTorque, TorquePulse

#: Kinds the supervisor is not expected to detect (docs/faults.md: a 200 ms lag is harmless and unseen).
UNDETECTABLE = ("valve_lag",)
#: Kinds injected as short glitches, and their window, s.
GLITCHES = {"encoder_spike": (0.01, 0.05), "controller_late_tick": (0.01, 0.03), "controller_missed_tick": (0.01, 0.05)}


@dataclass(frozen=True)
class SoakSettings:
    """What a soak run does (``hurex-mj soak``); every value a stated choice."""

    duration: float = declare(3600.0, Field("s", 1.0, LONGEST_RUN_S, "issue #12: one hour of gait"),
                              "simulated time")
    seed: int = declare(0, Field("", 0, 2**32 - 1, "numpy Generator seed", integer=True), "seed of the plan")
    first_fault: float = declare(10.0, Field("s", 0.0, LONGEST_RUN_S, "chosen: after the start-up"),
                                 "time of the first fault")
    gap_min: float = declare(15.0, Field("s", 1.0, 600.0, "chosen: the gait recovers in a few s"),
                             "shortest quiet time after a fault clears")
    gap_max: float = declare(35.0, Field("s", 1.0, 600.0, "chosen"), "longest quiet time after a fault clears")
    fault_min: float = declare(2.0, Field("s", 0.1, 60.0, "chosen: above the slowest detection (about 1 s)"),
                               "shortest fault window (glitches excepted)")
    fault_max: float = declare(5.0, Field("s", 0.1, 60.0, "chosen"), "longest fault window (glitches excepted)")
    pulse_rate: float = declare(0.05, Field("1/s", 0.0, 10.0, "chosen: one spasm every 20 s on average"),
                                "mean rate of torque pulses")
    pulse_peak: float = declare(6.0, Field("N m", 0.0, 50.0, "chosen: below the 8 N m spasm of the shipped scenario"),
                                "largest |peak| of a pulse")
    tone_rate: float = declare(1.0 / 120.0, Field("1/s", 0.0, 1.0, "chosen: a tone change every 2 min on average"),
                               "mean rate of patient tone changes")
    tone_torque: float = declare(2.0, Field("N m", 0.0, 50.0, "chosen: the patient model's own scale"),
                                 "largest |torque| of a tone change")
    reengage: float = declare(3.0, Field("s", 0.01, 60.0, "chosen: a gait trainer's gentle restart"),
                              "after the operator's reset the reference blends from the held knee to the gait "
                              "over this time")
    trace_python: bool = declare(True, Flag(), "trace the Python heap with tracemalloc (about 5x slower)")

    def __post_init__(self) -> None:
        check_declared(self, prefix="soak.")


@dataclass(frozen=True)
class Plan:
    """The faults (start-ordered, never overlapping) and knee loads of one soak."""

    faults: tuple[Any, ...]
    loads: tuple[Any, ...]


def make_plan(settings: SoakSettings) -> Plan:
    """The faults and disturbances of a soak of `settings` (the same for the same settings)."""
    rng = np.random.default_rng(settings.seed)
    return Plan(_faults(rng, settings), _pulses(rng, settings) + _tone_changes(rng, settings))


def _faults(rng: np.random.Generator, s: SoakSettings) -> tuple[Any, ...]:
    names = sorted(kinds.FAULT_CLASSES)
    out, t = [], s.first_fault
    while True:
        kind = names[int(rng.integers(len(names)))]
        low, high = GLITCHES.get(kind, (s.fault_min, s.fault_max))
        length = float(rng.uniform(low, high))
        if t + length + 1.0 > s.duration:  # leave a second to see it and to clear it
            return tuple(out)
        out.append(kinds.FAULT_CLASSES[kind](start=t, end=t + length, **_parameters(kind, rng)))
        t += length + float(rng.uniform(s.gap_min, s.gap_max))


def _parameters(kind: str, rng: np.random.Generator) -> dict[str, Any]:
    """A fault's own keys: the fault set's values, or drawn around them (module doc)."""
    pma = ("flexor", "extensor")[int(rng.integers(2))]
    if kind in ("valve_stuck_open", "valve_stuck_closed"):
        return {"pma": pma, "valve": ("inlet", "exhaust")[int(rng.integers(2))]}
    draws = {
        "valve_lag": lambda: {"pma": pma, "time_constant": float(rng.uniform(0.05, 0.2))},
        "supply_drop": lambda: {"to_bar": float(rng.uniform(0.5, 1.5)), "ramp": float(rng.uniform(0.0, 0.5))},
        "pma_leak": lambda: {"pma": pma, "leak_area": float(rng.uniform(1.0e-6, 3.0e-6))},
        "pma_burst": lambda: {"pma": pma}, "cable_break": lambda: {"pma": pma},
        "cable_slack": lambda: {"pma": pma, "slack": float(rng.uniform(0.004, 0.008))},
        "encoder_spike": lambda: {"spike": float(rng.choice((-1.0, 1.0)) * math.radians(rng.uniform(5.0, 20.0)))},
        "encoder_drift": lambda: {"rate": float(rng.choice((-1.0, 1.0)) * math.radians(rng.uniform(2.0, 10.0)))},
        "load_cell_saturate": lambda: {"pma": pma, "max_force": float(rng.uniform(100.0, 200.0))},
        "load_cell_offset": lambda: {"pma": pma, "offset": float(rng.choice((-1.0, 1.0)) * rng.uniform(100.0, 300.0))},
        "load_cell_nan": lambda: {"pma": pma},
        "pressure_sensor_fail": lambda: {"pma": pma, "reading": ("nan", "zero")[int(rng.integers(2))]},
        "controller_late_tick": lambda: {"latency": float(rng.uniform(0.015, 0.05))},
    }
    return draws[kind]() if kind in draws else {}


def _pulses(rng: np.random.Generator, s: SoakSettings) -> tuple[TorquePulse, ...]:
    count = int(rng.poisson(s.pulse_rate * s.duration))
    starts = np.sort(rng.uniform(0.0, max(0.0, s.duration - 1.0), count))
    return tuple(TorquePulse(start=float(t), duration=float(rng.uniform(0.2, 0.6)),
                             peak=float(rng.uniform(-s.pulse_peak, s.pulse_peak)), shape="half_sine") for t in starts)


def _tone_changes(rng: np.random.Generator, s: SoakSettings) -> tuple[ConstantTorque, ...]:
    count = int(rng.poisson(s.tone_rate * s.duration))
    starts = np.sort(rng.uniform(0.0, max(0.0, s.duration - 1.0), count))
    return tuple(ConstantTorque(torque_nm=float(rng.uniform(-s.tone_torque, s.tone_torque)), start=float(t),
                                stop=float(t + rng.uniform(10.0, 60.0))) for t in starts)


__all__ = ["SoakSettings", "Plan", "make_plan", "UNDETECTABLE", "GLITCHES"]
