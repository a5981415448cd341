"""hurex-mj: a MuJoCo digital twin of the HuREx knee exoskeleton gait trainer.

The package is split into layers, each importing only those below it::

    core -> physics -> plant -> tasks -> controllers -> sim -> analysis / video
        -> experiments / identification / envs / bench -> cli

(docs/development.md, "Where things are"). The public names below load on first use, so importing the
package defines names and nothing else: ``from hurex_mj import pma`` and
``hurex_mj.physics`` import without MuJoCo.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

#: The release; equal to pyproject.toml's ``version`` (tests/package/test_install.py checks it).
__version__ = "0.4.0"

#: Public name -> the module that defines it.
_LAZY = {
    "KneeTwin": "hurex_mj.plant.twin",
    "PhysicallyImpossibleState": "hurex_mj.plant.twin",
    "TwinParams": "hurex_mj.physics.params",
    "SensorSpec": "hurex_mj.plant.sensors",
    "ChannelSpec": "hurex_mj.plant.sensors",
    "Measurement": "hurex_mj.plant.sensors",
}
#: Public modules reachable as attributes (``from hurex_mj import pma``).
_MODULES = {"pma": "hurex_mj.physics.pma", "env": "hurex_mj.envs.dm_env"}

__all__ = sorted(_LAZY) + sorted(_MODULES) + ["__version__"]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    if name in _MODULES:
        return import_module(_MODULES[name])
    raise AttributeError(f"module 'hurex_mj' has no attribute {name!r}")
