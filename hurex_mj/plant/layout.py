"""Where each twin's model carries its parameters and each mjData its step bookkeeping.

Both callback backends read the same layout, so one compiled function serves every twin
and every thread (MuJoCo's callbacks are process-wide C globals):

- the model's ``<custom><numeric name="hurex_mj">`` holds the twin's constants (eqs 7-10,
  valve areas, element addresses, hip drive gains) followed by records that describe the
  hip trajectory and the knee loads (:func:`hip_record`, :func:`load_records`); it starts
  with :data:`MAGIC`, by which a callback tells a twin's model from any other;
- ``mjData.userdata`` holds the step bookkeeping that detects a step taken without the
  callbacks (:data:`USERDATA_SIZE` words), so it is per simulation, not per process.

Records are flat float tuples: a kind code, then its parameters (evaluated by
:mod:`hurex_mj.plant.records` on both backends). Objects described by a record say so
with a ``native_record()`` method; anything else (a user-written load) is evaluated by the
Python control callback instead. :mod:`hurex_mj.plant.parameters` fills the vector.
"""

from __future__ import annotations

import math
from collections import namedtuple
from typing import Any, Sequence

#: First word of a twin's parameter vector: an arbitrary double no other model will hold
#: at the start of its first custom numeric (tells the callbacks "this model is a twin").
MAGIC = 8.207_431_596_023_175e-7
#: Version of this layout, second word; bumped whenever the layout below changes.
LAYOUT_VERSION = 5.0
NUMERIC_NAME = "hurex_mj"
#: The callback backends a twin can run (:class:`hurex_mj.plant.twin.KneeTwin`).
BACKENDS = ("native", "python")
#: Offsets of a PMA actuator's ``act`` elements from its ``actuator_actadr``: air drawn
#: from the supply (kg), air vented (kg), then the muscle law's states
#: (:class:`hurex_mj.physics.muscle_laws.MuscleLaw`), and last (MuJoCo's force uses the last
#: element) the absolute pressure (Pa).
ACT_AIR_IN, ACT_AIR_OUT, ACT_HYSTERESIS = 0, 1, 2
ACT_PRESSURE = 2  # with a law without states

# ---- the parameter vector (model custom numeric) ----
_NAMES = (
    "magic", "version",
    # eq 7-8 constants (Pa abs, -, J/(kg K), K, s/m, m, s)
    "supply_pa", "atmosphere_pa", "gamma", "gas_constant", "temperature", "discharge", "critical_ratio",
    "choked", "unchoked", "contraction_at_zero_angle", "timestep",
    # actuator ids and act addresses of the flexor and extensor PMAs
    "flexor_actuator", "extensor_actuator", "flexor_actadr", "extensor_actadr",
    # valves: full-open inlet/exhaust area (m^2), always-open leak (m^2); a stuck valve is a fault word
    "flexor_area", "extensor_area", "flexor_leak", "extensor_leak",
    # qpos / dof / actuator / sparse-M addresses
    "hip_qpos", "knee_qpos", "hip_dof", "knee_dof", "hip_actuator",
    "knee_mass_diag", "hip_mass_diag", "hip_knee_mass",
    # hip drive PD (1/s^2, 1/s), tendon coefficients on the knee (m), actuator force floor (N)
    "hip_kp", "hip_kv", "flexor_coef", "extensor_coef", "force_min",
    # 1 when the compiled control callback runs the hip and loads; where their records start
    "native_control", "hip_start", "loads_start", "load_count",
    # the muscle law's code (its position in hurex_mj.physics.muscle_laws.registry, read by the muscle seam
    # of hurex_mj.plant.bodies) and the pressure's offset in a PMA's act; the law's own words follow the
    # header (from LAW_WORDS on), then the records
    "muscle", "pressure_offset",
)
#: Index of every named word of the parameter vector (``W.supply_pa`` ...; a namedtuple, so
#: compiled code reads the indices as constants).
W = namedtuple("Words", _NAMES)(*range(len(_NAMES)))
P = W._asdict()
HEADER_SIZE = len(_NAMES)
#: Index of a muscle law's first word (the `k` of its callback functions).
LAW_WORDS = HEADER_SIZE

# ---- record kinds ----
HIP_CONSTANT, HIP_SINE, HIP_FOURIER, HIP_SAMPLED = 0.0, 1.0, 2.0, 3.0
LOAD_PULSE, LOAD_CONSTANT, LOAD_SINE, LOAD_SPASTICITY, LOAD_PATIENT = 0.0, 1.0, 2.0, 3.0, 4.0
#: Shape codes of a torque pulse, in the order of ``hurex_mj.plant.disturbances.PULSE_SHAPES``.
PULSE_SHAPE_CODES = {"half_sine": 0.0, "rectangle": 1.0, "triangle": 2.0, "raised_cosine": 3.0}

# ---- the step bookkeeping (mjData userdata) ----
U_TIME_ORIGIN, U_STEPS_SEEN, U_STEP_MISSED, U_CURRENT_STEP = 0, 1, 2, 3
U_PREDICTED_PRESSURE = (4, 5)  # Pa abs, per PMA: what act_dyn's Euler step must give
U_PREDICTED_FOR = (6, 7)  # the step index whose start state that prediction is for (-1: none)
# ---- plant faults (hurex_mj.plant.faults), written between controller ticks; 0 = no fault ----
U_SUPPLY_DROP = 8  # Pa subtracted from the supply pressure
U_INLET_STUCK = (9, 10)  # per PMA: 0 = as commanded, else 1 + the stuck fraction of the full-open inlet area
U_EXHAUST_STUCK = (11, 12)  # the same for the exhaust valve (the valve bank's leak stays)
U_EXTRA_LEAK = (13, 14)  # m^2 of extra always-open exhaust area (a hole in the PMA)
U_CABLE_SLACK = (15, 16)  # m of extra cable length: the PMA sits that much more contracted
U_CABLE_BROKEN = (17, 18)  # 1 = the cable carries no force
#: The plant-fault words by name -> userdata index, per PMA ``<word>_flexor`` / ``<word>_extensor``
#: (the fault kinds of hurex_mj.plant.faults write them by name, KneeTwin.set_fault_words here).
FAULT_WORDS: dict[str, int] = {"supply_drop": U_SUPPLY_DROP, **{
    f"{word}_{pma}": index for word, pair in (("inlet_stuck", U_INLET_STUCK), ("exhaust_stuck", U_EXHAUST_STUCK),
                                              ("extra_leak", U_EXTRA_LEAK), ("cable_slack", U_CABLE_SLACK),
                                              ("cable_broken", U_CABLE_BROKEN))
    for pma, index in zip(("flexor", "extensor"), pair)}}
USERDATA_SIZE = 19


def describes(obj: Any, method: str) -> bool:
    """Whether `obj`'s ``native_record`` describes what its `method` computes: the class that
    defines ``native_record`` also defines the `method` in use (a subclass that overrides
    ``torque``/``state``/``areas`` without its own record runs in Python)."""
    owner = next((c for c in type(obj).__mro__ if "native_record" in vars(c)), None)
    return owner is not None and getattr(type(obj), method, None) is getattr(owner, method, None)


def hip_record(hip: Any) -> tuple[float, ...] | None:
    """The hip trajectory as a record, or None when it has no compiled form."""
    return tuple(float(v) for v in hip.native_record()) if describes(hip, "state") else None


def load_records(loads: Sequence[Any]) -> list[tuple[float, ...]] | None:
    """The knee loads as records, or None when any of them has no compiled form."""
    if not all(describes(load, "torque") for load in loads):
        return None
    return [tuple(float(v) for v in load.native_record()) for load in loads]


def parameter_vector(header: dict[str, float], law_words: tuple[float, ...], hip: tuple[float, ...] | None,
                     loads: list[tuple[float, ...]] | None) -> list[float]:
    """The full parameter vector: the header (every name of the layout), the muscle law's
    words (from :data:`LAW_WORDS` on), then the records.

    Without a compiled hip or loads, ``native_control`` is 0 and no record follows.
    """
    missing = set(_NAMES) - set(header) - {"magic", "version", "native_control", "hip_start", "loads_start",
                                            "load_count"}
    if missing:
        raise KeyError(f"parameter vector lacks {sorted(missing)}")
    words = [math.nan] * HEADER_SIZE
    for name, value in header.items():
        words[P[name]] = float(value)
    words[P["magic"]], words[P["version"]] = MAGIC, LAYOUT_VERSION
    native = hip is not None and loads is not None
    words[P["native_control"]] = 1.0 if native else 0.0
    words[P["hip_start"]] = words[P["loads_start"]] = words[P["load_count"]] = 0.0
    words.extend(float(w) for w in law_words)
    if native:
        words[P["hip_start"]] = float(len(words))
        words.extend(hip)
        words[P["loads_start"]] = float(len(words))
        words[P["load_count"]] = float(len(loads))
        for record in loads:
            words.extend(record)
    return words


def pulse_record(start: float, duration: float, peak: float, shape: str) -> tuple[float, ...]:
    """A torque pulse's record body (after its kind code): start s, duration s, peak N m, shape code."""
    return (start, duration, peak, PULSE_SHAPE_CODES[shape])
