"""A discrete PID with explicit state (plain Python floats).

Per sample k, with setpoint r, measurement y and an optional feed-forward term u_ff:

    P_k = kp (r_k - y_k)
    D_k = Tf / (Tf + T) D_{k-1} - kd / (Tf + T) (y_k - y_{k-1})      derivative on the measurement,
                                                                      first-order filter Tf (backward Euler)
    v_k = u_ff + P_k + I_k + D_k
    u_k = sat(v_k)                                                    output limits
    I_{k+1} = I_k + ki T e_k + (T / Tt) (u_k - v_k)                   back-calculation anti-windup

(Astrom & Hagglund, *Advanced PID Control*, 2006, ch. 3 and 13.) ``anti_windup`` selects
the integrator rule: ``"back_calculation"`` (above, tracking time Tt, default
sqrt(Ti Td) or Ti when there is no derivative, with Ti = kp / ki, Td = kd / kp, and never
below T), ``"conditional"`` (integrate only while the output is unsaturated or the error
drives it out of saturation) or ``"none"``. The derivative acts on the measurement, so a
setpoint step causes no derivative kick, and the first sample only initialises y_{k-1}.
The feed-forward term is inside the saturation, so the integrator does not wind up
against the share of the output range the feed-forward already uses.
"""

from __future__ import annotations

import math

from hurex_mj.controllers.gains import ANTI_WINDUP
from hurex_mj.core.fields import InputError, check_number


class PID:
    """Discrete PID (see the module docstring). Gains in output units per error unit
    (kp), per error unit-second (ki) and per error unit/second (kd); times in s."""

    def __init__(self, kp: float, ki: float = 0.0, kd: float = 0.0, *, sample_time: float = 0.01,
                 derivative_filter_time: float | None = None, output_limits: tuple[float, float] = (-1.0, 1.0),
                 anti_windup: str = "back_calculation", tracking_time: float | None = None) -> None:
        for name, value in (("kp", kp), ("ki", ki), ("kd", kd)):
            check_number(name, value, 0.0)
        check_number("sample_time", sample_time, 0.0, unit="s", low_open=True)
        low, high = output_limits
        if not low < high:
            raise InputError(f"output_limits = {output_limits!r} must be (low, high) with low < high")
        if anti_windup not in ANTI_WINDUP:
            raise InputError(f"anti_windup = {anti_windup!r}; valid: {', '.join(ANTI_WINDUP)}")
        self.kp, self.ki, self.kd = float(kp), float(ki), float(kd)
        self.sample_time = float(sample_time)
        self.output_limits = (float(low), float(high))
        self.anti_windup = anti_windup
        t = self.sample_time
        if derivative_filter_time is None:
            derivative_filter_time = 2.0 * t
        if not derivative_filter_time >= 0.0:
            raise InputError(f"derivative_filter_time = {derivative_filter_time!r} s is outside [0, inf) s")
        self.derivative_filter_time = float(derivative_filter_time)
        tf = self.derivative_filter_time
        self._ad = tf / (tf + t)
        self._bd = self.kd / (tf + t)
        if tracking_time is None:
            if self.ki > 0.0 and self.kp > 0.0:
                ti = self.kp / self.ki
                tracking_time = math.sqrt(ti * self.kd / self.kp) if self.kd > 0.0 else ti
            else:
                tracking_time = t
        self.tracking_time = max(float(tracking_time), t)
        self._aw = t / self.tracking_time
        self.reset()

    def reset(self) -> None:
        """Zero integrator and derivative states; forget the previous measurement."""
        self.integral = 0.0
        self.derivative = 0.0
        self.output = 0.0
        self._previous: float | None = None

    def step(self, setpoint: float, measurement: float, feedforward: float = 0.0) -> float:
        """One sample: the saturated output u_k."""
        error = setpoint - measurement
        previous = self._previous
        self._previous = measurement
        if previous is not None and self._bd != 0.0:
            self.derivative = self._ad * self.derivative - self._bd * (measurement - previous)
        v = feedforward + self.kp * error + self.integral + self.derivative
        low, high = self.output_limits
        u = low if v < low else (high if v > high else v)
        if self.ki != 0.0:
            mode = self.anti_windup
            if mode == "back_calculation":
                self.integral += self.ki * self.sample_time * error + self._aw * (u - v)
            elif mode == "none" or u == v or (v > high and error < 0.0) or (v < low and error > 0.0):
                self.integral += self.ki * self.sample_time * error
        self.output = u
        return u


__all__ = ["PID", "ANTI_WINDUP"]
