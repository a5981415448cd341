"""The PMA muscle laws: the :class:`MuscleLaw` interface, one module per law, and their registry."""

from __future__ import annotations

from hurex_mj.physics.muscle_laws.law import MuscleLaw
from hurex_mj.physics.muscle_laws.registry import (
    MUSCLE_LAWS,
    law_code,
    muscle_names,
    registered_laws,
    resolve_muscle,
)

__all__ = ["MuscleLaw", "MUSCLE_LAWS", "law_code", "muscle_names", "registered_laws", "resolve_muscle"]
