"""The twin's callbacks on the native backend: compiled functions reading the model's parameters.

:class:`NativeCallbacks` installs the compiled ``act_dyn``/``act_gain``/``act_bias`` and,
when the hip trajectory and every knee load have a compiled form, the compiled control
callback; otherwise the control callback stays the Python one (same step bookkeeping in
``mjData.userdata``, same hip drive), so user-written loads still work. It writes the
twin's parameter vector into the model (:mod:`hurex_mj.plant.layout`), so each model
carries its own constants and one compiled function serves every twin and thread. The
compiled functions and the Python ones run the same bodies (:mod:`hurex_mj.plant.bodies`).
"""

from __future__ import annotations

import warnings
from typing import Any, Callable, Sequence

import mujoco

from hurex_mj.core.fields import FieldError
from hurex_mj.physics.params import TwinParams
from hurex_mj.plant import callbacks, layout
from hurex_mj.plant.callbacks import KneeLoad, PneumaticCallbacks
from hurex_mj.plant.hip import Trajectory
from hurex_mj.plant.layout import BACKENDS
from hurex_mj.plant.model import KneeIndices
from hurex_mj.plant.native.entry_points import call_from_python, compiled_callbacks, numba_missing
from hurex_mj.plant.parameters import parameter_words, valve_words
from hurex_mj.plant.valves import ValveBank


class NativeCallbacks(PneumaticCallbacks):
    """The compiled callbacks bound to one compiled model (see the module docstring)."""

    backend = "native"

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, params: TwinParams, indices: KneeIndices,
                 valves: ValveBank, hip: Trajectory, knee_loads: Sequence[KneeLoad] = (),
                 muscle: Any = "eq10") -> None:
        if valve_words(valves) is None:
            raise ValueError(f"the valve bank {type(valves).__name__} has no compiled form; use backend='python'")
        super().__init__(model, data, params, indices, valves, hip, knee_loads, muscle)
        words = self.words
        numeric = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, layout.NUMERIC_NAME)
        adr, size = int(model.numeric_adr[numeric]), int(model.numeric_size[numeric])
        if numeric != 0 or adr != 0 or size != len(words):
            raise RuntimeError(f"the model's {layout.NUMERIC_NAME!r} numeric must be the first, with "
                               f"{len(words)} words (found id {numeric}, address {adr}, size {size})")
        model.numeric_data[:size] = words
        self.native_control = words[layout.W.native_control] == 1.0
        self._compiled = compiled = compiled_callbacks()
        self._native_set = {"dyn": compiled.dyn, "gain": compiled.gain, "bias": compiled.bias,
                            "control": compiled.control if self.native_control else self.control}

    def _own(self) -> dict[str, Any]:
        """The compiled callbacks; the Python ones (same results) while the user's own callbacks
        or a Python twin's are open, since compiled code cannot hand their models over to them."""
        if callbacks.foreign_callbacks_open():
            return super()._own()
        return self._native_set

    def _callable(self, key: str) -> Callable:
        if key == "control" and not self.native_control:
            return self.control
        pointer = self._own()[key]
        return lambda m, d, *index: call_from_python(pointer, m, d, *index)


class BackendFallbackWarning(UserWarning):
    """The native backend was asked for but this twin runs the Python callbacks (slower)."""


def choose_backend(backend: str, valves: ValveBank) -> str:
    """The backend a twin runs: `backend` ("native" or "python"), or "python" with a
    :class:`BackendFallbackWarning` when the native one cannot serve it (numba missing,
    a valve bank without a compiled form)."""
    if backend not in BACKENDS:
        raise FieldError("backend", backend, " or ".join(BACKENDS),
                         f"backend = {backend!r} is not one of {', '.join(BACKENDS)}")
    if backend == "python":
        return backend
    reason = numba_missing()
    if reason is None and valve_words(valves) is None:
        reason = f"the valve bank {type(valves).__name__} has no compiled form"
    if reason is not None:
        warnings.warn(f"backend 'native' is not available ({reason}); this twin runs the Python callbacks, "
                      "which give the same results several times slower", BackendFallbackWarning, stacklevel=3)
        return "python"
    return backend


__all__ = ["NativeCallbacks", "parameter_words", "valve_words", "choose_backend", "BackendFallbackWarning"]
