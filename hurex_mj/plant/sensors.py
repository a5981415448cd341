"""The twin's sensor layer: noise, quantisation and delay on top of MuJoCo's ground truth.

MuJoCo stores but does not apply the MJCF ``noise`` attribute (removed in 3.1.4), so
measurement effects live here, drawn from a seeded ``numpy.random.Generator``.

| channel | field of Measurement | unit | real device |
|---|---|---|---|
| knee encoder | `knee` | rad | absolute encoder on the knee axis |
| knee velocity | `knee_velocity` | rad/s | encoder differentiated by the drive |
| hip encoder | `hip` | rad | hip joint encoder |
| load cells | `cable_forces` (2,) | N, >= 0 in tension | in-line cable load cells |
| pressure sensors | `pressures_bar` (2,) | bar gauge | PMA pressure transducers |

Each channel has a :class:`ChannelSpec`: Gaussian noise (standard deviation), a
quantisation step (0 = none) and a pure delay in s (0 = none; served from the history of
ground-truth samples the twin records at the end of every ``step``).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace

import numpy as np

from hurex_mj.core.fields import Field, check_declared, declare


@dataclass(frozen=True)
class ChannelSpec:
    """Noise standard deviation, quantisation step and delay (s) of one sensor channel.

    `noise_std` and `resolution` are in the channel's unit (rad, rad/s, N or bar).
    """

    noise_std: float = declare(0.0, Field("channel unit", 0.0, math.inf), "Gaussian noise, 1 sigma")
    resolution: float = declare(0.0, Field("channel unit", 0.0, math.inf), "quantisation step (0 = none)")
    delay: float = declare(0.0, Field("s", 0.0, math.inf), "pure delay (0 = none)")

    def __post_init__(self) -> None:
        check_declared(self, prefix="sensor ")


@dataclass(frozen=True)
class SensorSpec:
    """Specification of every sensor channel. The default is ideal (the paper's nominal case)."""

    knee: ChannelSpec = field(default_factory=ChannelSpec)
    knee_velocity: ChannelSpec = field(default_factory=ChannelSpec)
    hip: ChannelSpec = field(default_factory=ChannelSpec)
    cable_forces: ChannelSpec = field(default_factory=ChannelSpec)
    pressures_bar: ChannelSpec = field(default_factory=ChannelSpec)

    @classmethod
    def ideal(cls) -> "SensorSpec":
        """No noise, no quantisation, no delay."""
        return cls()

    @classmethod
    def realistic(cls) -> "SensorSpec":
        """Typical figures, stated as assumptions: 4096-count encoders, 2 N load-cell noise,
        0.01 bar pressure noise, 1 ms delay on every channel."""
        encoder = 2.0 * math.pi / 4096.0
        return cls(knee=ChannelSpec(0.0, encoder, 0.001), knee_velocity=ChannelSpec(0.01, 0.0, 0.001),
                   hip=ChannelSpec(0.0, encoder, 0.001), cable_forces=ChannelSpec(2.0, 0.0, 0.001),
                   pressures_bar=ChannelSpec(0.01, 0.001, 0.001))

    def with_knee_noise(self, noise_std_rad: float) -> "SensorSpec":
        """The same spec with Gaussian knee-encoder noise of `noise_std_rad` rad."""
        return replace(self, knee=replace(self.knee, noise_std=noise_std_rad))


@dataclass(frozen=True)
class Measurement:
    """One set of sensor readings (or the ground truth in the same layout).

    | field | unit |
    |---|---|
    | time | s |
    | knee | rad, twin convention (+ = flexion) |
    | knee_velocity | rad/s |
    | hip | rad, twin convention (+ = extension) |
    | cable_forces | N, shape (2,): flexor, extensor |
    | pressures_bar | bar gauge, shape (2,) |
    """

    time: float
    knee: float
    knee_velocity: float
    hip: float
    cable_forces: np.ndarray
    pressures_bar: np.ndarray


_CHANNELS = ("knee", "knee_velocity", "hip", "cable_forces", "pressures_bar")
#: Where each channel sits in a truth sample ``(time, knee, knee_velocity, hip, force 0,
#: force 1, pressure 0, pressure 1)`` of :meth:`SensorSuite.read`.
_SLOTS = {"knee": (1,), "knee_velocity": (2,), "hip": (3,), "cable_forces": (4, 5), "pressures_bar": (6, 7)}

Sample = tuple  # (time s, knee rad, knee velocity rad/s, hip rad, forces N (2), pressures bar gauge (2))


class SensorSuite:
    """Turns ground-truth samples into measurements according to a SensorSpec.

    Samples are plain float tuples (the layout of :data:`_SLOTS`), so a reading costs one
    draw of the noise generator and scalar arithmetic. Noise is drawn channel by channel
    in the order of :data:`_CHANNELS`, one standard normal per noisy value.
    """

    def __init__(self, spec: SensorSpec, rng: np.random.Generator) -> None:
        self.spec = spec
        self._rng = rng
        self._max_delay = max(getattr(spec, name).delay for name in _CHANNELS)
        self._history: deque[Sample] = deque()
        #: Per channel: (slots, noise std, resolution, delay); and how many noise draws a reading takes.
        self._plan = tuple((_SLOTS[name], getattr(spec, name).noise_std, getattr(spec, name).resolution,
                            getattr(spec, name).delay) for name in _CHANNELS)
        self._draws = sum(len(slots) for slots, std, _, _ in self._plan if std > 0.0)

    @property
    def needs_history(self) -> bool:
        """True if some channel is delayed, so ground truth must be recorded every step."""
        return self._max_delay > 0.0

    @property
    def max_delay(self) -> float:
        """The longest channel delay, s."""
        return self._max_delay

    def reset(self, truth: Sample, rng: np.random.Generator | None = None) -> None:
        """Forget the history; start from `truth` (and a new generator if given)."""
        if rng is not None:
            self._rng = rng
        self._history.clear()
        self._history.append(truth)

    def record(self, truth: Sample) -> None:
        """Append a ground-truth sample; drop those older than the longest delay needs."""
        if not self.needs_history:
            return
        history = self._history
        history.append(truth)
        horizon = truth[0] - self._max_delay
        while len(history) > 1 and history[1][0] <= horizon + 1e-12:
            history.popleft()

    def read(self, current: Sample) -> Measurement:
        """The measurement of the `current` ground truth: each channel delayed (from the
        recorded history), then noisy, then quantised."""
        now = current[0]
        draws = self._rng.standard_normal(self._draws).tolist() if self._draws else ()
        drawn = 0
        out = list(current)
        for slots, std, resolution, delay in self._plan:
            sample = current if delay == 0.0 else self._sample_at(now - delay)
            for slot in slots:
                value = sample[slot]
                if std > 0.0:
                    value = value + std * draws[drawn]  # Generator.normal(0, std) is 0 + std z
                    drawn += 1
                if resolution > 0.0 and math.isfinite(value):
                    value = round(value / resolution) * resolution
                out[slot] = float(value)
        return Measurement(time=now, knee=out[1], knee_velocity=out[2], hip=out[3],
                           cable_forces=np.array((out[4], out[5])), pressures_bar=np.array((out[6], out[7])))

    def _sample_at(self, t: float) -> Sample:
        for sample in reversed(self._history):
            if sample[0] <= t + 1e-12:
                return sample
        return self._history[0]
