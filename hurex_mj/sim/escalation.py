"""The safe states and their escalation order: the state each cause asks for, and which latched state gives way to which, written once.

The supervisor (:mod:`hurex_mj.sim.supervisor`) latches the safe state of the first cause
(:data:`SAFE_STATE_BY_CAUSE`). A later cause, a confirmed runaway or a release asks for
another; :func:`next_state` says which state is then taken, from :data:`SWITCHES` (a pair
not listed keeps the latched state: "already in safe state ...") and :data:`RELEASES`.
Only the per-cause choice (``[safety] safe_state = "auto"``) switches: a safe state forced
for study is kept whatever is asked.
"""

from __future__ import annotations

SAFE_STATES = ("hold", "vent", "descent", "brace", "brake")
#: The safe state of each cause (the study in ``docs/faults.md``,
#: :mod:`hurex_mj.experiments.safe_states`): a fault of the sensors or of the controller
#: leaves the pneumatics sound, so closing the valves keeps the leg still; a PMA losing air
#: cannot be held and is emptied slowly with its antagonist (vent). A pressure above the
#: model or the ceiling is held first (:data:`SUSPECTED_RUNAWAY`); only a confirmed
#: runaway, a PMA filling by itself, is balanced by filling its antagonist (brace).
#: A knee at a soft limit or faster than the motion asked is braked (held at speed, the knee
#: coasts on to the hard stop), also when it was already held for another cause.
SAFE_STATE_BY_CAUSE = {
    "pressure_ceiling": "hold", "pressure_rise": "hold", "pressure_runaway": "brace", "pressure_stuck": "hold",
    "pressure_fall": "vent", "force_mismatch": "hold",
    "knee_soft_limit": "brake", "knee_velocity_limit": "brake", "cable_torque_limit": "hold",
    "sensor_nan": "hold", "encoder_jump": "hold", "encoder_frozen": "hold", "encoder_velocity_mismatch": "hold",
    "hip_command_mismatch": "hold", "hip_jump": "hold", "hip_frozen": "hold",
    "controller_exception": "hold", "controller_missed_tick": "hold", "controller_late_tick": "hold",
    "controller_nonfinite": "hold",
}
CAUSES = tuple(SAFE_STATE_BY_CAUSE)
#: The causes that name one PMA as a suspected runaway: that PMA is watched (in whatever
#: state is latched) and a ``pressure_runaway`` is confirmed when it keeps filling by itself.
SUSPECTED_RUNAWAY = ("pressure_ceiling", "pressure_rise")
#: The causes whose events name one PMA: logged once per cause and PMA (a trip of one PMA
#: must not mask the same trip of the other).
PMA_CAUSES = ("pressure_ceiling", "pressure_rise", "pressure_runaway", "pressure_stuck", "pressure_fall")

#: (latched state, the state a new cause asks for) -> the state taken. Every pair not listed
#: keeps the latched state.
SWITCHES = {
    # held, a knee moving on past a limit or faster than the motion asked still has to be stopped
    ("hold", "brake"): "brake",
    # brace fills the antagonist of the runaway PMA: once that PMA's fault has cleared it drives
    # a healthy knee toward its stop, and a safe state must never do that (issue 26)
    ("brace", "brake"): "brake",
    # a confirmed runaway of either PMA, whatever was latched: only brace balances a PMA that
    # fills by itself (holding it lets it fill on; venting cannot outflow an open inlet)
    ("hold", "brace"): "brace", ("vent", "brace"): "brace", ("descent", "brace"): "brace",
    ("brake", "brace"): "brace",
}
#: A latched state left once what it answers is gone, and the state it gives way to: brace
#: once the braced PMA follows the pressure model again (``[safety] brace_release_s``); the
#: held PMA is then watched again, so a runaway that comes back is braced again.
RELEASES = {"brace": "hold"}


def event_key(cause: str, pma: int | None = None) -> str | tuple[str, int]:
    """What an event is logged once under: the cause, with the PMA for :data:`PMA_CAUSES`."""
    return (cause, pma) if cause in PMA_CAUSES and pma is not None else cause


def next_state(latched: str | None, wanted: str, auto: bool = True) -> str:
    """The safe state taken when `wanted` is asked for while `latched` (None: none yet) is;
    `auto` False (a state forced for study): the latched one is kept."""
    if latched is None:
        return wanted
    return SWITCHES.get((latched, wanted), latched) if auto else latched


__all__ = ["SAFE_STATES", "SAFE_STATE_BY_CAUSE", "CAUSES", "SUSPECTED_RUNAWAY", "PMA_CAUSES", "SWITCHES", "RELEASES",
           "event_key", "next_state"]
