"""hurex-mj: a MuJoCo digital twin of the HuREx knee exoskeleton gait trainer.

``hurex_mj.pma``, ``hurex_mj.units`` and ``hurex_mj.params`` import without MuJoCo.
``KneeTwin`` (and the other MuJoCo-backed names) load on first use, so importing the
package does nothing but define names.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

__version__ = "0.1.0"


_LAZY = {
    "KneeTwin": "hurex_mj.twin",
    "PhysicallyImpossibleState": "hurex_mj.twin",
    "TwinParams": "hurex_mj.params",
    "SensorSpec": "hurex_mj.sensors",
    "ChannelSpec": "hurex_mj.sensors",
    "Measurement": "hurex_mj.sensors",
}

__all__ = sorted(_LAZY) + ["__version__"]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'hurex_mj' has no attribute {name!r}")
