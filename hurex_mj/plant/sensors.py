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


class SensorSuite:
    """Turns ground-truth samples into measurements according to a SensorSpec."""

    def __init__(self, spec: SensorSpec, rng: np.random.Generator) -> None:
        self.spec = spec
        self._rng = rng
        max_delay = max(getattr(spec, name).delay for name in _CHANNELS)
        self._max_delay = max_delay
        self._history: deque[Measurement] = deque()

    @property
    def needs_history(self) -> bool:
        """True if some channel is delayed, so ground truth must be recorded every step."""
        return self._max_delay > 0.0

    def reset(self, truth: Measurement, rng: np.random.Generator | None = None) -> None:
        """Forget the history; start from `truth` (and a new generator if given)."""
        if rng is not None:
            self._rng = rng
        self._history.clear()
        self._history.append(truth)

    def record(self, truth: Measurement) -> None:
        """Append a ground-truth sample; drop those older than the longest delay needs."""
        if not self.needs_history:
            return
        self._history.append(truth)
        horizon = truth.time - self._max_delay
        while len(self._history) > 1 and self._history[1].time <= horizon + 1e-12:
            self._history.popleft()

    def read(self, current: Measurement) -> Measurement:
        """The measurement of the `current` ground truth: each channel delayed (from the
        recorded history), then noisy, then quantised."""
        now = current.time
        values = {}
        for name in _CHANNELS:
            channel: ChannelSpec = getattr(self.spec, name)
            sample = current if channel.delay == 0.0 else self._sample_at(now - channel.delay)
            values[name] = self._corrupt(np.asarray(getattr(sample, name), float), channel)
        return Measurement(time=now, knee=float(values["knee"]), knee_velocity=float(values["knee_velocity"]),
                           hip=float(values["hip"]), cable_forces=values["cable_forces"],
                           pressures_bar=values["pressures_bar"])

    def _sample_at(self, t: float) -> Measurement:
        for sample in reversed(self._history):
            if sample.time <= t + 1e-12:
                return sample
        return self._history[0]

    def _corrupt(self, value: np.ndarray, channel: ChannelSpec) -> np.ndarray:
        if channel.noise_std > 0.0:
            value = value + self._rng.normal(0.0, channel.noise_std, size=value.shape)
        if channel.resolution > 0.0:
            value = np.round(value / channel.resolution) * channel.resolution
        return value
