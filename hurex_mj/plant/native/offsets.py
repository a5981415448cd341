"""Byte offsets of the mjModel/mjData fields the compiled callbacks read, found at run time.

The layout of MuJoCo's C structs changes between versions, so the offsets are never
hard-coded: each pointer field's offset is where the struct holds the address of the
matching numpy array (``array.ctypes.data``), each scalar's where it holds a value set
for the search. Every word that matches is a candidate, in two differently sized probe
models; a field's offset is a candidate common to both. A word elsewhere in the struct
that happens to hold the same address (a stale copy in an inline buffer) sits at another
offset in the other probe and drops out. Zero-size arrays share the address of the array
after them, so of the common candidates of a pointer the last counts (the arrays are
allocated in the order of the struct); a scalar must have exactly one.
"""

from __future__ import annotations

import ctypes
import struct
from typing import NamedTuple

import mujoco

#: Pointer fields of mjData the callbacks read or write (mjtNum* arrays).
DATA_ARRAYS = ("qpos", "qvel", "act", "act_dot", "ctrl", "qfrc_applied", "qfrc_passive", "qfrc_bias", "M",
               "actuator_length", "actuator_velocity", "userdata")
#: Words scanned past the last field found, to catch a later (true) match of a shared address.
_TAIL_WORDS = 64
#: Upper bound of the scan, in 8-byte words (mjData holds its solver statistics inline,
#: so its pointers sit about 160 kB in).
_MAX_WORDS = 1 << 17


class Offsets(NamedTuple):
    """Byte offsets inside mjModel (``model_*``) and mjData (``data_*``)."""

    model_nnumericdata: int
    model_numeric_data: int
    data_time: int
    data_qpos: int
    data_qvel: int
    data_act: int
    data_act_dot: int
    data_ctrl: int
    data_qfrc_applied: int
    data_qfrc_passive: int
    data_qfrc_bias: int
    data_M: int
    data_actuator_length: int
    data_actuator_velocity: int
    data_userdata: int


def _words(address: int, count: int) -> tuple[int, ...]:
    return struct.unpack(f"<{count}Q", ctypes.string_at(address, 8 * count))


def _find(address: int, wanted: dict[str, int]) -> dict[str, list[int]]:
    """Every offset of a word equal to each wanted value, scanning until all are found and
    :data:`_TAIL_WORDS` beyond."""
    by_value: dict[int, list[str]] = {}
    for name, target in wanted.items():
        by_value.setdefault(target, []).append(name)
    found: dict[str, list[int]] = {}
    last_new = None
    word = 0
    chunk = 512
    while word < _MAX_WORDS:
        values = _words(address + 8 * word, chunk)
        for k in (k for k, value in enumerate(values) if value in by_value):
            for name in by_value[values[k]]:
                if name not in found:
                    last_new = word + k
                found.setdefault(name, []).append(8 * (word + k))
        word += chunk
        if len(found) == len(wanted) and last_new is not None and word > last_new + _TAIL_WORDS:
            break
    missing = set(wanted) - set(found)
    if missing:
        raise RuntimeError(f"could not locate {sorted(missing)} inside the MuJoCo {mujoco.__version__} structs; "
                           "use backend='python'")
    return found


def _double_bits(value: float) -> int:
    return struct.unpack("<Q", struct.pack("<d", value))[0]


#: A value no word of a fresh mjData holds, written into ``time`` for the search.
_PROBE_TIME = 7.126_354_112_913e5


def _candidates(model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, list[int]]:
    """Offsets that may hold each field: every word holding its array's address (a pointer)
    or its value (a scalar); :func:`choose_offset` narrows them over two probes."""
    saved = data.time
    data.time = _PROBE_TIME
    try:
        wanted = {name: getattr(data, name).ctypes.data for name in DATA_ARRAYS}
        wanted["time"] = _double_bits(_PROBE_TIME)
        found = {f"data_{k}": v for k, v in _find(data._address, wanted).items()}
    finally:
        data.time = saved
    model_wanted = {"numeric_data": model.numeric_data.ctypes.data, "nnumericdata": int(model.nnumericdata)}
    found.update({f"model_{k}": v for k, v in _find(model._address, model_wanted).items()})
    return found


def _probe(numeric_words: int, nuserdata: int) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(
        f"<mujoco><size nuserdata='{nuserdata}'/><custom><numeric name='probe' size='{numeric_words}'/></custom>"
        "<worldbody><body><joint name='a'/><geom size='.1'/><body pos='0 0 -.3'><joint name='b'/><geom size='.1'/>"
        "</body></body></worldbody><tendon><fixed name='t'><joint joint='b' coef='1'/></fixed></tendon>"
        "<actuator><general tendon='t' dyntype='filter' dynprm='0.1'/><motor joint='a'/></actuator></mujoco>")


def find_offsets() -> Offsets:
    """Locate every field in this process's MuJoCo, from two probe models of different
    sizes: each field must sit at one offset common to both, else RuntimeError (the
    structs are not what this code expects)."""
    probes = []
    for numeric_words, nuserdata in ((1237, 7), (2_113, 13)):  # counts unlike any other field of a probe
        model = _probe(numeric_words, nuserdata)
        probes.append(_candidates(model, mujoco.MjData(model)))
    return Offsets(**{name: choose_offset(name, probes[0][name], probes[1][name]) for name in Offsets._fields})


#: The fields that are values, not pointers: each must sit at exactly one common offset.
SCALARS = frozenset({"data_time", "model_nnumericdata"})


def choose_offset(name: str, first: list[int], second: list[int]) -> int:
    """The offset of field `name` from its candidates in two probes: the last common one for
    a pointer, the only common one for a scalar; RuntimeError when there is none (or, for a
    scalar, several): the structs are not what this code expects."""
    common = sorted(set(first) & set(second))
    if not common or (name in SCALARS and len(common) != 1):
        raise RuntimeError(f"the MuJoCo {mujoco.__version__} field {name} is not at one offset common to two "
                           f"models ({first} vs {second}); use backend='python'")
    return common[-1]
