"""The registry of muscle laws: name -> :class:`~hurex_mj.physics.muscle_laws.law.MuscleLaw`, the one list of laws.

The plant, the statics, the PMA bench, the scenario loader and the CLI read it. A law's
code in a twin's parameter vector is its position here, so a new law is a module plus a
line at the end of :data:`MUSCLE_LAWS`.
"""

from __future__ import annotations

from typing import Any

from hurex_mj.core.fields import FieldError
from hurex_mj.physics.muscle_laws import eq10, physical
from hurex_mj.physics.muscle_laws.law import MuscleLaw

#: Law name -> law; the first is the default.
MUSCLE_LAWS: dict[str, MuscleLaw] = {law.name: law for law in (eq10.LAW, physical.LAW)}


def muscle_names() -> tuple[str, ...]:
    """The registered laws' names, in registry order."""
    return tuple(MUSCLE_LAWS)


def registered_laws() -> tuple[MuscleLaw, ...]:
    """The registered laws in order: law j has code j."""
    return tuple(MUSCLE_LAWS.values())


def law_code(law: MuscleLaw) -> float:
    """The law's code in a twin's parameter vector (its position in the registry)."""
    return float(registered_laws().index(law))


def resolve_muscle(muscle: Any) -> tuple[MuscleLaw, Any]:
    """(law, its parameters) for a law's name, a :class:`MuscleLaw` (its default parameters),
    an instance of a registered law's parameter dataclass, or such a (law, params) pair."""
    if isinstance(muscle, tuple) and len(muscle) == 2 and isinstance(muscle[0], MuscleLaw):
        return muscle
    if isinstance(muscle, MuscleLaw):
        return muscle, muscle.default_params()
    if isinstance(muscle, str) and muscle in MUSCLE_LAWS:
        law = MUSCLE_LAWS[muscle]
        return law, law.default_params()
    for law in MUSCLE_LAWS.values():
        if law.params_type is not None and isinstance(muscle, law.params_type):
            return law, muscle
    names = ", ".join(MUSCLE_LAWS)
    raise FieldError("muscle", muscle, " or ".join(MUSCLE_LAWS) + " or a law's parameters",
                     f"muscle = {muscle!r} is not one of {names} (or a registered law's parameters, e.g. a "
                     "hurex_mj.physics.mckibben.McKibbenParams)")
