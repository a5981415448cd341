"""RunLog: the time series of one closed-loop run, with its npz and csv files; free of MuJoCo.

Analysis (metrics, plots, reports) reads runs through this class only, so it loads without
the simulator.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

#: RunLog fields that are not time series.
_META = ("events", "supervised")


@dataclass(frozen=True)
class RunLog:
    """One run, sampled at every controller tick (row k is the state at the k-th tick,
    before the duties chosen at that tick act; the last row is the final state).

    | field | shape | unit |
    |---|---|---|
    | time | (n,) | s |
    | reference | (n,) | rad, desired knee angle |
    | knee | (n,) | rad, true knee angle |
    | knee_measured | (n,) | rad, what the controller saw |
    | knee_velocity | (n,) | rad/s, true |
    | hip | (n,) | rad, true |
    | pressures_bar | (n, 2) | bar gauge, true |
    | cable_forces | (n, 2) | N, true |
    | duties | (n, 2) | - , applied from this tick on (last row repeats) |
    | air_used | (n,) | kg drawn from the supply since the start |
    | compute_time | (n,) | s of wall time the controller (in agent mode the supervisor alone) took at this tick; 0 on the final row |
    """

    time: np.ndarray
    reference: np.ndarray
    knee: np.ndarray
    knee_measured: np.ndarray
    knee_velocity: np.ndarray
    hip: np.ndarray
    pressures_bar: np.ndarray
    cable_forces: np.ndarray
    duties: np.ndarray
    air_used: np.ndarray
    compute_time: np.ndarray
    #: Supervisor events (dicts: time_s, cause, values, reaction), and whether a supervisor ran.
    events: tuple = ()
    supervised: bool = False

    @property
    def series(self) -> tuple[str, ...]:
        """The names of the time-series fields (every field but the events)."""
        return tuple(f.name for f in fields(self) if f.name not in _META)

    def save_npz(self, path: Path | str) -> Path:
        path = Path(path)
        np.savez_compressed(path, **{name: getattr(self, name) for name in self.series},
                            events_json=np.array(json.dumps(list(self.events))), supervised=np.array(self.supervised))
        return path

    @classmethod
    def load_npz(cls, path: Path | str) -> "RunLog":
        with np.load(path) as data:
            values = {f.name: data[f.name] for f in fields(cls) if f.name not in _META}
            if "events_json" in data:  # logs written before the supervisor have none
                values["events"] = tuple(json.loads(str(data["events_json"])))
                values["supervised"] = bool(data["supervised"])
            return cls(**values)

    def save_csv(self, path: Path | str) -> Path:
        """CSV with one column per scalar series (2-vectors as _0/_1 columns), SI/bar units in the header."""
        path = Path(path)
        columns, names = [], []
        units = {"time": "s", "reference": "rad", "knee": "rad", "knee_measured": "rad",
                 "knee_velocity": "rad_s", "hip": "rad", "pressures_bar": "bar", "cable_forces": "N",
                 "duties": "1", "air_used": "kg", "compute_time": "s"}
        for name in self.series:
            values = getattr(self, name)
            if values.ndim == 1:
                columns.append(values)
                names.append(f"{name}_{units[name]}")
            else:
                for k in range(values.shape[1]):
                    columns.append(values[:, k])
                    names.append(f"{name}_{k}_{units[name]}")
        np.savetxt(path, np.column_stack(columns), delimiter=",", header=",".join(names), comments="", fmt="%.10g")
        return path
