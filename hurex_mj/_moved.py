"""Old import paths of the flat 0.1 layout, kept as aliases of their new homes for one release.

``import hurex_mj.params`` (0.1) gives the very module ``hurex_mj.physics.params`` (0.2),
with a ``DeprecationWarning`` naming the new path; the aliases go in 0.3, except the two
public ones of the README (:data:`KEPT`). The finder is
appended to ``sys.meta_path`` by ``hurex_mj/__init__.py``, so it is asked only after the
real modules were not found, and only for the names in :data:`MOVED`.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings
from types import ModuleType

#: 0.1 module -> its 0.2 home.
MOVED: dict[str, str] = {
    "hurex_mj.units": "hurex_mj.core.units",
    "hurex_mj.conventions": "hurex_mj.core.conventions",
    "hurex_mj.files": "hurex_mj.core.files",
    "hurex_mj.resources": "hurex_mj.core.resources",
    "hurex_mj.validation": "hurex_mj.core.fields",
    "hurex_mj.params": "hurex_mj.physics.params",
    "hurex_mj.pneumatic_kernel": "hurex_mj.physics.pneumatic_kernel",
    "hurex_mj.pma": "hurex_mj.physics.pma",
    "hurex_mj.statics": "hurex_mj.physics.statics",
    "hurex_mj.model": "hurex_mj.plant.model",
    "hurex_mj.callbacks": "hurex_mj.plant.callbacks",
    "hurex_mj.valves": "hurex_mj.plant.valves",
    "hurex_mj.sensors": "hurex_mj.plant.sensors",
    "hurex_mj.disturbances": "hurex_mj.plant.disturbances",
    "hurex_mj.patient": "hurex_mj.plant.patient",
    "hurex_mj.twin": "hurex_mj.plant.twin",
    "hurex_mj.trajectories": "hurex_mj.tasks.trajectories",
    "hurex_mj.references": "hurex_mj.tasks.references",
    "hurex_mj.gait": "hurex_mj.tasks.gait",
    "hurex_mj.runner": "hurex_mj.sim.runner",
    "hurex_mj.env": "hurex_mj.envs.dm_env",
    "hurex_mj.scenario": "hurex_mj.sim.scenario",
    "hurex_mj.metrics": "hurex_mj.analysis.metrics",
    "hurex_mj.plots": "hurex_mj.analysis.plots",
    "hurex_mj.report": "hurex_mj.analysis.report",
}


#: Old paths that stay public (the README's API: ``import hurex_mj.pma``, ``hurex_mj.env.load``):
#: aliases without a warning.
KEPT = frozenset({"hurex_mj.pma", "hurex_mj.env"})


class _AliasLoader(importlib.abc.Loader):
    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        target = MOVED[spec.name]
        if spec.name not in KEPT:
            warnings.warn(f"{spec.name} moved to {target}; the old path goes in hurex-mj 0.3",
                          DeprecationWarning, stacklevel=2)
        return importlib.import_module(target)

    def exec_module(self, module: ModuleType) -> None:
        """The target module is already executed."""


class MovedFinder(importlib.abc.MetaPathFinder):
    """Finds the 0.1 names of :data:`MOVED` (and nothing else)."""

    def find_spec(self, fullname: str, path=None, target=None) -> importlib.machinery.ModuleSpec | None:
        if fullname not in MOVED:
            return None
        return importlib.machinery.ModuleSpec(fullname, _AliasLoader())


def install() -> None:
    """Append the finder once (idempotent: a reload of the package adds no second one)."""
    if not any(isinstance(finder, MovedFinder) for finder in sys.meta_path):
        sys.meta_path.append(MovedFinder())
