"""Device identification as the paper's section 3.1: G from static holds, then J and B by back-driving.

1. **G, static holds.** At each of several knee angles the twin starts at rest with the
   pressures that hold it (nominal model) and the valves closed; it settles where cables
   and gravity balance. The load cells and encoders are then averaged over
   :data:`HOLD_AVERAGE_S`: r (F0 - F1) = G sin(theta_k + theta_h) at rest (eq 1), a
   least-squares line through the origin gives G.
2. **J and B, back-driving.** A controller that compensates gravity only (with the G just
   found; force PIDs on the load cells) holds the knee while an external multisine torque
   (:data:`MULTISINE`, through ``knee_loads``; logged as applied, delayed by the sensors'
   stated latency to line up with the readings) back-drives it. The encoder is smoothed by a
   zero-phase 4th-order Butterworth low-pass (:data:`CUTOFF_HZ`) and differentiated by
   central differences, the load-cell torque smoothed by the same filter, and J theta'' + B theta' = r (F0 - F1) + tau_ext - G sin(theta)
   is solved by least squares on samples :data:`DECIMATE_S` apart (about the filter's
   correlation length, so the ordinary 95 % intervals are not made optimistic by
   oversampling).

Everything goes through the public API: ``KneeTwin(sensors=..., knee_loads=..., seed=...)``,
``twin.reset``, ``twin.step`` and ``twin.measure()``; the truth (J = m L^2/3, B, G = L m g/2)
comes from ``TwinParams`` only to be reported beside the estimates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hurex_mj.controllers.gains import FeedbackGains
from hurex_mj.controllers.impedance_pid import split_torque
from hurex_mj.controllers.pid import PID
from hurex_mj.physics.params import TwinParams
from hurex_mj.physics.statics import DEFAULT_MEAN_FORCE_N, holding_pressures_bar
from hurex_mj.plant.disturbances import SineTorque
from hurex_mj.plant.sensors import SensorSpec
from hurex_mj.plant.twin import KneeTwin

#: Static-hold angles, deg (flexion +), within the knee range either side of hanging.
HOLD_ANGLES_DEG = (-40.0, -25.0, -10.0, 10.0, 25.0, 40.0)
HOLD_SETTLE_S, HOLD_AVERAGE_S = 2.0, 2.0
#: (period s, amplitude N m, start s) of the back-driving multisine: 0.2-4 Hz, covering
#: B/J = 37 rad/s (6 Hz) from below, larger amplitude at high frequency where the knee moves less;
#: starts staggered (the load class has no phase).
MULTISINE = ((5.0, 2.5, 0.0), (2.1, 2.5, 0.3), (0.9, 3.0, 0.55), (0.45, 4.0, 0.1), (0.25, 5.0, 0.2))
BACKDRIVE_S, TRANSIENT_S = 30.0, 2.0
EDGE_S, DECIMATE_S = 0.041, 0.02  # filter edge dropped at both ends; sample spacing of the regression
#: Zero-phase low-pass of every signal, Hz: above the multisine's 4 Hz, below the encoder's quantisation noise.
CUTOFF_HZ = 10.0


@dataclass(frozen=True)
class Estimate:
    """An estimate with its 95 % interval beside the truth."""

    name: str
    unit: str
    value: float
    low: float
    high: float
    truth: float

    @property
    def error(self) -> float:
        """Relative error against the truth."""
        return (self.value - self.truth) / self.truth


def _least_squares(a: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients and 95 % half-widths (t distribution) of y = a x."""
    from scipy.stats import t as student  # scipy: test extra (checked by identify's caller)
    x, *_ = np.linalg.lstsq(a, y, rcond=None)
    dof = y.size - a.shape[1]
    sigma2 = float(np.sum((y - a @ x) ** 2)) / dof
    se = np.sqrt(sigma2 * np.diag(np.linalg.inv(a.T @ a)))
    return x, student.ppf(0.975, dof) * se


def identify_gravity(params: TwinParams, sensors: SensorSpec, seed: int = 0) -> tuple[Estimate, dict]:
    """G from static holds at :data:`HOLD_ANGLES_DEG` (module docstring, step 1)."""
    twin = KneeTwin(params, sensors=sensors, seed=seed)
    dt = params.timestep
    sines, torques = [], []
    with twin.callbacks():
        for angle in np.radians(HOLD_ANGLES_DEG):
            pressures = holding_pressures_bar(params, float(angle), 0.0, DEFAULT_MEAN_FORCE_N)
            twin.reset(knee=float(angle), pressures_bar=tuple(np.clip(pressures, 0.0, params.supply_pressure_bar)))
            twin.step((0.0, 0.0), HOLD_SETTLE_S)
            readings = []
            for _ in range(int(round(HOLD_AVERAGE_S / (10 * dt)))):
                twin.step((0.0, 0.0), 10 * dt)
                m = twin.measure()
                readings.append((math.sin(m.knee + m.hip), params.pulley_radius * (m.cable_forces[0] - m.cable_forces[1])))
            s, tau = np.mean(readings, axis=0)
            sines.append(s)
            torques.append(tau)
    x, half = _least_squares(np.array(sines)[:, None], np.array(torques))
    truth = params.gravity_coefficient
    return Estimate("G", "N m", float(x[0]), float(x[0] - half[0]), float(x[0] + half[0]), truth), \
        {"sin": np.array(sines), "torque": np.array(torques)}


class GravityCompensation:
    """Cable forces for tau = G_hat sin(theta_k + theta_h) (measured angles), one force PID per PMA."""

    def __init__(self, gravity: float, radius: float, gains: FeedbackGains | None = None) -> None:
        g = gains or FeedbackGains()
        self.gravity, self.radius, self.gains = gravity, radius, g
        self.sample_time = g.sample_time
        self.pids = tuple(PID(g.force_kp, g.force_ki, g.force_kd, sample_time=g.sample_time,
                              derivative_filter_time=g.force_filter_time, anti_windup=g.anti_windup) for _ in range(2))

    def step(self, measurement) -> tuple[float, float]:
        tau = self.gravity * math.sin(measurement.knee + measurement.hip)
        f0, f1 = split_torque(tau, self.radius, self.gains.cocontraction_force, self.gains.min_force)
        return (self.pids[0].step(f0, float(measurement.cable_forces[0])),
                self.pids[1].step(f1, float(measurement.cable_forces[1])))


def backdrive(params: TwinParams, sensors: SensorSpec, gravity: float, seed: int = 0,
              duration: float = BACKDRIVE_S) -> dict[str, np.ndarray]:
    """Back-drive the knee with the multisine under gravity compensation; 1 kHz readings."""
    loads = [SineTorque(amplitude=a, period=p, start=s) for p, a, s in MULTISINE]
    twin = KneeTwin(params, sensors=sensors, knee_loads=loads, seed=seed)
    controller = GravityCompensation(gravity, params.pulley_radius)
    pressures = holding_pressures_bar(params, 0.0, 0.0, DEFAULT_MEAN_FORCE_N)
    m = twin.reset(knee=0.0, pressures_bar=tuple(pressures))
    dt = params.timestep
    per_tick = params.steps_in(controller.sample_time)
    rows = []
    duties = (0.0, 0.0)
    with twin.callbacks():
        for k in range(int(round(duration / dt))):
            if k % per_tick == 0:
                duties = controller.step(m)
            external = sum(load.torque(twin.time, 0.0, 0.0) for load in loads)  # acts over this step
            twin.step(duties)
            m = twin.measure()
            rows.append((m.time, m.knee, m.hip, m.cable_forces[0], m.cable_forces[1], external))
    t, knee, hip, f0, f1, ext = np.array(rows).T
    # The readings are `delay` old (the sensors' stated latency); the logged torque is delayed alike.
    lag = int(round(sensors.knee.delay / dt))
    ext = np.concatenate([np.zeros(lag), ext[:ext.size - lag]])
    return {"time": t, "knee": knee, "hip": hip, "torque_cables": params.pulley_radius * (f0 - f1), "torque_ext": ext}


def identify_inertia_friction(params: TwinParams, log: dict[str, np.ndarray], gravity: float
                              ) -> tuple[Estimate, Estimate, dict]:
    """J and B from a back-driving log (module docstring, step 2)."""
    from scipy.signal import butter, sosfiltfilt
    dt = float(np.median(np.diff(log["time"])))
    window = int(round(EDGE_S / dt))
    sos = butter(4, CUTOFF_HZ, fs=1.0 / dt, output="sos")

    def low_pass(x: np.ndarray) -> np.ndarray:
        return sosfiltfilt(sos, x)
    # One smoother for every signal, derivatives by central differences of the smoothed angle:
    # the same linear filter on both sides keeps eq 1 exact (Savitzky-Golay derivative filters
    # differ from the derivatives of its smoother at high frequency and biased J by +7 %).
    angle = low_pass(log["knee"])
    velocity = np.gradient(angle, dt)
    smooth = {0: angle, 1: velocity, 2: np.gradient(velocity, dt)}
    hip = low_pass(log["hip"])
    torque = low_pass(log["torque_cables"] + log["torque_ext"]) - gravity * np.sin(smooth[0] + hip)
    keep = np.flatnonzero(log["time"] >= TRANSIENT_S)[::max(1, int(round(DECIMATE_S / dt)))]
    keep = keep[(keep > window) & (keep < log["time"].size - window)]
    x, half = _least_squares(np.column_stack([smooth[2][keep], smooth[1][keep]]), torque[keep])
    j = Estimate("J", "kg m^2", float(x[0]), float(x[0] - half[0]), float(x[0] + half[0]), params.knee_inertia)
    b = Estimate("B", "N m s/rad", float(x[1]), float(x[1] - half[1]), float(x[1] + half[1]), params.knee_friction)
    return j, b, {"knee_range_deg": float(np.degrees(np.ptp(log["knee"][keep]))), "samples": int(keep.size)}


def identify_device(params: TwinParams | None = None, sensors: SensorSpec | None = None, seed: int = 0,
                    duration: float = BACKDRIVE_S) -> list[Estimate]:
    """G, then J and B, of the twin `params` seen through `sensors` (default realistic)."""
    params = params or TwinParams()
    sensors = sensors or SensorSpec.realistic()
    g, _ = identify_gravity(params, sensors, seed)
    log = backdrive(params, sensors, g.value, seed, duration)
    j, b, _ = identify_inertia_friction(params, log, g.value)
    return [j, b, g]


def nominal_fragment(estimates: list[Estimate], params: TwinParams | None = None) -> dict[str, float]:
    """The scenario ``[nominal]`` keys of identified J, B, G: J = m L^2/3 and G = L m g/2 give
    L = 3 J g / (2 G) and m = 2 G / (g L) (g kept at the nominal's gravity)."""
    params = params or TwinParams()
    by = {e.name: e.value for e in estimates}
    g = params.gravity
    length = 3.0 * by["J"] * g / (2.0 * by["G"])
    return {"shank_mass_kg": 2.0 * by["G"] / (g * length), "shank_length_m": length,
            "knee_friction_nm_s_per_rad": by["B"]}
