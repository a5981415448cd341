"""The bridge's wire format: fixed-layout, little-endian, versioned UDP datagrams, declared once as tables.

Every datagram starts with the same 16-byte header (magic ``HXMJ``, version, kind, flags,
session token) and has one fixed size per kind; nothing in it is Python-specific (a C
``struct`` with ``#pragma pack(1)`` or byte offsets read it). The layouts below are the
only place a field is written: :func:`pack`, :func:`parse` and the documentation's tables
(:func:`markdown_table`) all come from them.

A session: the client sends ``HELLO`` (a random nonce); the server answers ``WELCOME``
(the nonce echoed, the session token, the tick period, the clock mode) or ``REJECT``;
then per tick the server sends ``MEASUREMENT`` (sequence number = tick index) and the
client answers ``COMMAND`` with the same sequence number and the token; ``END`` closes the
session. The safe-state and cause codes are positions in :data:`SAFE_STATE_CODES` and
:data:`CAUSE_CODES` (0: none); a change of either, or of any layout, is a new
:data:`VERSION`, except HELLO's and REJECT's: they keep their layout in every version, so
that a client and a server of different versions still tell each other their versions.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from functools import cached_property

MAGIC = b"HXMJ"
#: The protocol version: a server and a client of different versions do not talk (REJECT).
VERSION = 1
#: The safe states as the wire codes them (code = position + 1; 0: the supervisor has not tripped).
SAFE_STATE_CODES = ("hold", "vent", "descent", "brace", "brake")
#: The supervisor's causes as the wire codes them (code = position + 1; 0: no event yet).
#: tests/bridge check that this is :data:`hurex_mj.sim.supervisor.CAUSES`, in its order.
CAUSE_CODES = (
    "pressure_ceiling", "pressure_rise", "pressure_runaway", "pressure_stuck", "pressure_fall", "force_mismatch",
    "knee_soft_limit", "knee_velocity_limit", "cable_torque_limit", "sensor_nan", "encoder_jump", "encoder_frozen",
    "encoder_velocity_mismatch", "hip_command_mismatch", "hip_jump", "hip_frozen", "controller_exception",
    "controller_missed_tick", "controller_late_tick", "controller_nonfinite",
)
#: Clock modes as WELCOME codes them.
CLOCKS = ("lockstep", "realtime")
#: Why a session ended, as END codes it.
END_REASONS = ("done", "client_lost", "interrupted", "impossible_state", "server_error")
#: Why a HELLO was refused, as REJECT codes it.
REJECT_REASONS = ("wrong_version", "busy")
#: Bytes of the scenario name in WELCOME (UTF-8, NUL-padded, cut at a character boundary).
NAME_BYTES = 32


@dataclass(frozen=True)
class Slot:
    """One field of a datagram: name, struct code (little-endian), unit, meaning."""

    name: str
    code: str
    unit: str
    meaning: str


_HEADER = (
    Slot("magic", "4s", "-", "the bytes `HXMJ`"),
    Slot("version", "H", "-", f"protocol version ({VERSION})"),
    Slot("kind", "B", "-", "message kind (the tables' titles)"),
    Slot("flags", "B", "-", "0 (reserved)"),
    Slot("token", "Q", "-", "the session token from WELCOME (0 in HELLO and REJECT)"),
)


@dataclass(frozen=True)
class Layout:
    """One kind of datagram: its code, name, direction and slots after the header."""

    kind: int
    name: str
    direction: str
    slots: tuple[Slot, ...]
    what: str

    @property
    def all_slots(self) -> tuple[Slot, ...]:
        return _HEADER + self.slots

    @cached_property
    def struct(self) -> struct.Struct:
        return struct.Struct("<" + "".join(s.code for s in self.all_slots))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.all_slots)

    @property
    def size(self) -> int:
        return self.struct.size


_F = "d"  # float64, IEEE 754: a reading crosses the wire bit for bit
HELLO = Layout(1, "HELLO", "client -> server", (
    Slot("nonce", "Q", "-", "the client's random number, echoed by WELCOME or REJECT"),
), "opens a session")
WELCOME = Layout(2, "WELCOME", "server -> client", (
    Slot("nonce", "Q", "-", "HELLO's nonce"),
    Slot("sample_time", _F, "s", "the tick period: one MEASUREMENT and one COMMAND per tick"),
    Slot("n_ticks", "I", "-", "ticks in the run (sequence numbers 0 .. n_ticks - 1)"),
    Slot("clock", "B", "-", "0 lockstep (the plant waits for each command), 1 real time"),
    Slot("pad", "3s", "-", "zero"),
    Slot("deadline", _F, "s", "real time: latest a command is taken after its MEASUREMENT was sent; "
                              "lockstep: the wait before the client counts as lost"),
    Slot("held_ticks", "I", "-", "real time: ticks the valves hold the last duties without a command "
                                 "before the supervisor's missed-tick safe state"),
    Slot("pad2", "4s", "-", "zero"),
    Slot("scenario", f"{NAME_BYTES}s", "-", "the scenario's name, UTF-8, NUL-padded"),
), "accepts a HELLO; its token goes into every later datagram")
REJECT = Layout(6, "REJECT", "server -> client", (
    Slot("nonce", "Q", "-", "HELLO's nonce"),
    Slot("server_version", "H", "-", "the server's protocol version"),
    Slot("reason", "B", "-", "0 wrong version, 1 the server already has a client"),
    Slot("pad", "5s", "-", "zero"),
), "refuses a HELLO")
MEASUREMENT = Layout(3, "MEASUREMENT", "server -> client", (
    Slot("seq", "I", "-", "the tick's index, 0 .. n_ticks - 1"),
    Slot("safe_state", "B", "-", "the supervisor's safe state, 0 none, else 1 + its index in hold, vent, "
                                 "descent, brace, brake"),
    Slot("last_cause", "B", "-", "the supervisor's last event's cause, 0 none, else 1 + its index in the "
                                 "cause table"),
    Slot("pad", "2s", "-", "zero"),
    Slot("time", _F, "s", "the tick's simulated time (what a controller's step gets as t)"),
    Slot("measured_time", _F, "s", "the reading's time stamp (the sensors' `time`)"),
    Slot("knee", _F, "rad", "knee encoder, + = flexion"),
    Slot("knee_velocity", _F, "rad/s", "knee velocity channel"),
    Slot("hip", _F, "rad", "hip encoder, + = extension"),
    Slot("force_flexor", _F, "N", "flexor cable's load cell"),
    Slot("force_extensor", _F, "N", "extensor cable's load cell"),
    Slot("pressure_flexor", _F, "bar gauge", "flexor PMA's pressure sensor"),
    Slot("pressure_extensor", _F, "bar gauge", "extensor PMA's pressure sensor"),
    Slot("ref_angle", _F, "rad", "reference knee angle"),
    Slot("ref_velocity", _F, "rad/s", "reference knee velocity"),
    Slot("ref_acceleration", _F, "rad/s^2", "reference knee acceleration"),
    Slot("ref_jerk", _F, "rad/s^3", "reference knee jerk"),
    Slot("ref_hip_angle", _F, "rad", "the hip drive's commanded angle"),
    Slot("ref_hip_velocity", _F, "rad/s", "its velocity"),
    Slot("ref_hip_acceleration", _F, "rad/s^2", "its acceleration"),
    Slot("ref_hip_jerk", _F, "rad/s^3", "its jerk"),
), "one tick's sensor readings (faults applied), the supervisor's state and the reference sample")
COMMAND = Layout(4, "COMMAND", "client -> server", (
    Slot("seq", "I", "-", "the MEASUREMENT's sequence number this answers"),
    Slot("pad", "4s", "-", "zero"),
    Slot("duty_flexor", _F, "-", "flexor valve duty in [-1, 1]: + fills, - exhausts"),
    Slot("duty_extensor", _F, "-", "extensor valve duty in [-1, 1]"),
), "the two valve duties for the tick")
END = Layout(5, "END", "server -> client", (
    Slot("ticks", "I", "-", "ticks run"),
    Slot("reason", "B", "-", "0 done, 1 the client was lost, 2 the server was interrupted, 3 a physically "
                             "impossible state, 4 a server error"),
    Slot("pad", "3s", "-", "zero"),
), "the session is over (sent three times: a datagram can be lost)")
#: The MEASUREMENT's reference slots and the fields of the reference sample
#: (:class:`hurex_mj.tasks.references.ReferenceSample`) they carry.
REFERENCE_SLOTS = {"ref_angle": "angle", "ref_velocity": "velocity", "ref_acceleration": "acceleration",
                   "ref_jerk": "jerk", "ref_hip_angle": "hip_angle", "ref_hip_velocity": "hip_velocity",
                   "ref_hip_acceleration": "hip_acceleration", "ref_hip_jerk": "hip_jerk"}
LAYOUTS = {layout.kind: layout for layout in (HELLO, WELCOME, REJECT, MEASUREMENT, COMMAND, END)}
#: The largest datagram a peer needs to read.
MAX_SIZE = max(layout.size for layout in LAYOUTS.values())
#: Why a datagram was dropped before its content was looked at (the bridge counts each).
MALFORMED = ("truncated", "oversized", "bad_magic", "wrong_version", "unknown_kind")


class WireError(ValueError):
    """A datagram that is not a valid message; ``reason`` is one of :data:`MALFORMED`."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


_HEAD = struct.Struct("<" + "".join(s.code for s in _HEADER))


def pack(layout: Layout, token: int = 0, **values: float | int | bytes) -> bytes:
    """`layout`'s datagram with `token` and `values` (every slot after the header; pads may be left out)."""
    body = []
    for slot in layout.slots:
        if slot.name.startswith("pad") and slot.name not in values:
            body.append(b"")
        else:
            body.append(values[slot.name])
    return layout.struct.pack(MAGIC, VERSION, layout.kind, 0, token, *body)


def parse(data: bytes) -> tuple[Layout, dict]:
    """The layout and the slot values of `data`; :class:`WireError` for any datagram that is
    not exactly one message of this version."""
    if len(data) < _HEAD.size:
        raise WireError("truncated", f"{len(data)} bytes, shorter than the {_HEAD.size}-byte header")
    magic, version, kind, _flags, _token = _HEAD.unpack_from(data)
    if magic != MAGIC:
        raise WireError("bad_magic", f"magic {magic!r}, expected {MAGIC!r}")
    if version != VERSION:
        raise WireError("wrong_version", f"version {version}, this side speaks {VERSION}")
    layout = LAYOUTS.get(kind)
    if layout is None:
        raise WireError("unknown_kind", f"kind {kind} is none of {sorted(LAYOUTS)}")
    if len(data) != layout.size:
        reason = "truncated" if len(data) < layout.size else "oversized"
        raise WireError(reason, f"{layout.name} of {len(data)} bytes, expected {layout.size}")
    return layout, dict(zip(layout.names, layout.struct.unpack(data)))


def hello_version(data: bytes) -> int | None:
    """The version a HELLO of any version announces (None if `data` is no HELLO header): the
    server answers a HELLO of another version with REJECT instead of silence."""
    if len(data) < _HEAD.size:
        return None
    magic, version, kind, _flags, _token = _HEAD.unpack_from(data)
    return version if magic == MAGIC and kind == HELLO.kind else None


def parse_reject(data: bytes) -> dict | None:
    """The slot values of a REJECT of any version (None if `data` is none): a client reads the
    refusal of a server of another version (:func:`parse` refuses its header)."""
    if len(data) != REJECT.size or data[:4] != MAGIC or data[6] != REJECT.kind:
        return None
    return dict(zip(REJECT.names, REJECT.struct.unpack(data)))


def encode_name(name: str) -> bytes:
    """`name` as WELCOME's scenario slot: UTF-8, cut at a character boundary to fit."""
    raw = name.encode("utf-8")[:NAME_BYTES]
    return raw.decode("utf-8", "ignore").encode("utf-8")


def decode_name(raw: bytes) -> str:
    return raw.rstrip(b"\0").decode("utf-8", "replace")


def code_of(name: str | None, table: tuple[str, ...]) -> int:
    """1 + the position of `name` in `table`; 0 for None."""
    return 0 if name is None else table.index(name) + 1


def name_of(code: int, table: tuple[str, ...]) -> str | None:
    """The inverse of :func:`code_of` (None for 0 or a code beyond the table)."""
    return table[code - 1] if 0 < code <= len(table) else None


def markdown_table(layout: Layout) -> str:
    """`layout` as a Markdown table: offset, type, unit, field, meaning."""
    types = {"B": "uint8", "H": "uint16", "I": "uint32", "Q": "uint64", "d": "float64"}
    rows = [f"**{layout.name}** (kind {layout.kind}, {layout.direction}, {layout.size} bytes): {layout.what}", "",
            "| offset | type | unit | field | meaning |", "|---|---|---|---|---|"]
    offset = 0
    for slot in layout.all_slots:
        size = struct.calcsize("<" + slot.code)
        kind = types.get(slot.code, f"{size} bytes")
        rows.append(f"| {offset} | {kind} | {slot.unit} | `{slot.name}` | {slot.meaning} |")
        offset += size
    return "\n".join(rows)


def markdown_tables() -> str:
    """Every layout's table, the header first as part of each."""
    return "\n\n".join(markdown_table(layout) for layout in (HELLO, WELCOME, REJECT, MEASUREMENT, COMMAND, END))


__all__ = ["MAGIC", "VERSION", "SAFE_STATE_CODES", "CAUSE_CODES", "CLOCKS", "END_REASONS", "REJECT_REASONS",
           "Slot", "Layout", "HELLO", "WELCOME", "REJECT", "MEASUREMENT", "COMMAND", "END", "LAYOUTS", "MAX_SIZE",
           "MALFORMED", "REFERENCE_SLOTS", "WireError", "pack", "parse", "hello_version", "parse_reject", "encode_name", "decode_name", "code_of",
           "name_of", "markdown_table", "markdown_tables"]
