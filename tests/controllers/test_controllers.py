"""Controllers: the PID and filters against closed forms, the feed-forward chain against an
independent forward model, and both controllers closed-loop on the full twin.

The independent formulas below (eq 1 with the hip coupling, eqs 7-10, 14) are written
from the paper here on purpose, so they check :mod:`hurex_mj.physics.pneumatic_kernel` and the
controllers instead of reusing them.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

import hurex_mj
from hurex_mj.controllers import (
    CONTROLLERS,
    FeedbackGains,
    FeedforwardPID,
    ImpedancePID,
    controller_options,
    make_controller,
)
from hurex_mj.controllers.base import ReferenceSample
from hurex_mj.controllers.filters import FilteredDifference, LowPass, TrackingFilter, tracking_gains
from hurex_mj.controllers.impedance_pid import split_torque, split_torque_rate
from hurex_mj.controllers.pid import PID
from hurex_mj.physics.params import TwinParams
from hurex_mj.plant.sensors import Measurement
from hurex_mj.tasks.references import make_reference

T = 0.01
NOMINAL = TwinParams()


# ---------------------------------------------------------------------------------------
# PID on a first-order plant
# ---------------------------------------------------------------------------------------
def first_order_plant(tau=0.5, gain=2.0, ts=T):
    """y' = (-y + gain u) / tau under zero-order hold: y_{k+1} = a y_k + b u_k (exact)."""
    a = math.exp(-ts / tau)
    return a, gain * (1.0 - a)


def test_p_control_of_first_order_plant_matches_closed_form():
    a, b = first_order_plant()
    kp, r = 0.8, 1.0
    pid = PID(kp, sample_time=T, output_limits=(-1e9, 1e9))
    lam = a - b * kp
    y_ss = b * kp * r / (1.0 - lam)
    y = 0.0
    for k in range(200):
        assert y == pytest.approx(y_ss * (1.0 - lam ** k), abs=1e-12)
        y = a * y + b * pid.step(r, y)


def test_pi_control_of_first_order_plant_matches_state_space_response():
    a, b = first_order_plant()
    kp, ki, r = 0.6, 3.0, 1.0
    pid = PID(kp, ki, sample_time=T, output_limits=(-1e9, 1e9), anti_windup="none")
    # Closed loop x = [y, I]: y+ = a y + b (kp (r - y) + I), I+ = I + ki T (r - y).
    a_cl = np.array([[a - b * kp, b], [-ki * T, 1.0]])
    b_cl = np.array([b * kp * r, ki * T * r])
    x = np.zeros(2)
    y = 0.0
    for k in range(600):
        # x_k = sum_{j<k} A^j b  (from x_0 = 0), evaluated in closed form:
        expected = np.linalg.solve(np.eye(2) - a_cl, (np.eye(2) - np.linalg.matrix_power(a_cl, k)) @ b_cl)
        assert y == pytest.approx(expected[0], abs=1e-9)
        x = a_cl @ x + b_cl
        y = a * y + b * pid.step(r, y)
    assert y == pytest.approx(r, abs=1e-4)  # integral action: no steady-state error


def test_derivative_on_measurement_filtered_closed_form_and_no_setpoint_kick():
    kd, tf = 0.3, 0.05
    pid = PID(0.0, 0.0, kd, sample_time=T, derivative_filter_time=tf, output_limits=(-1e9, 1e9))
    ad = tf / (tf + T)
    slope = 2.0
    pid.step(0.0, 0.0)
    for k in range(1, 50):
        u = pid.step(0.0, slope * T * k)
        assert u == pytest.approx(-kd * slope * (1.0 - ad ** k), rel=1e-12)
    pid.reset()
    pid.step(0.0, 1.0)
    assert pid.step(100.0, 1.0) == 0.0  # setpoint step: no derivative kick


@pytest.mark.parametrize("mode", ["back_calculation", "conditional"])
def test_anti_windup_limits_overshoot_after_saturation(mode):
    a, b = first_order_plant(tau=0.5, gain=1.0)

    def overshoot(anti_windup):
        pid = PID(2.0, 8.0, sample_time=T, output_limits=(-1.0, 1.0), anti_windup=anti_windup)
        y, peak, integral_peak = 0.0, 0.0, 0.0
        for _ in range(1500):  # setpoint 0.9 needs u = 0.9: saturated for a while
            y = a * y + b * pid.step(0.9, y)
            peak, integral_peak = max(peak, y), max(integral_peak, abs(pid.integral))
        return peak - 0.9, integral_peak, y

    wound, wound_integral, _ = overshoot("none")
    limited, limited_integral, final = overshoot(mode)
    assert final == pytest.approx(0.9, abs=1e-3)
    assert limited < 0.5 * wound
    assert limited_integral < 0.5 * wound_integral


def test_pid_output_saturates_with_feedforward_inside():
    pid = PID(1.0, 1.0, sample_time=T, output_limits=(-1.0, 1.0))
    assert pid.step(10.0, 0.0, feedforward=0.5) == 1.0
    assert pid.step(-10.0, 0.0, feedforward=-0.5) == -1.0
    pid.reset()
    assert pid.integral == 0.0 and pid.derivative == 0.0


def test_pid_rejects_bad_gains():
    with pytest.raises(ValueError, match="kp"):
        PID(-1.0)
    with pytest.raises(ValueError, match="anti_windup"):
        PID(1.0, anti_windup="magic")
    with pytest.raises(ValueError, match="output_limits"):
        PID(1.0, output_limits=(1.0, -1.0))


# ---------------------------------------------------------------------------------------
# Filters
# ---------------------------------------------------------------------------------------
def test_low_pass_step_response_is_exact_exponential():
    tau = 0.07
    f = LowPass(tau, T, initial=0.0)
    for k in range(1, 100):
        assert f.update(1.0) == pytest.approx(1.0 - math.exp(-k * T / tau), abs=1e-12)


def test_filtered_difference_of_a_ramp_converges_to_its_slope():
    f = FilteredDifference(0.05, T)
    for k in range(300):
        v = f.update(0.7 * k * T)
    assert v == pytest.approx(0.7, rel=1e-6)


def test_tracking_filter_step_response_matches_repeated_pole_closed_form():
    bandwidth = 12.0
    f = TrackingFilter(bandwidth, T, damping=1.0)
    alpha, beta = f.alpha, f.beta
    p = math.exp(-bandwidth * T)
    f.update(0.0)
    for k in range(1, 200):
        angle, velocity = f.update(1.0)
        # e_k = M^k e_0 with M^k = p^k I + k p^(k-1) (M - p I) for the double pole p.
        assert 1.0 - angle == pytest.approx(p ** k + k * p ** (k - 1) * (1.0 - alpha - p), abs=1e-12)
        assert velocity == pytest.approx(k * p ** (k - 1) * beta / T, abs=1e-9)


def test_tracking_gains_place_the_requested_poles():
    for damping in (0.5, 1.0, 2.0):
        alpha, beta = tracking_gains(8.0, damping, T)
        s = np.roots([1.0, 2.0 * damping * 8.0, 64.0])
        expected = np.real(np.poly(np.exp(s * T)))  # z^2 - (p1 + p2) z + p1 p2
        assert [1.0, -(2.0 - alpha - beta), 1.0 - alpha] == pytest.approx(list(expected), abs=1e-12)


def test_tracking_filter_follows_ramp_without_lag_and_aided_parabola_exactly():
    f = TrackingFilter(5.0, T)
    for k in range(2000):
        angle, velocity = f.update(0.3 + 0.2 * k * T)
    assert angle == pytest.approx(0.3 + 0.2 * 1999 * T, abs=1e-9)
    assert velocity == pytest.approx(0.2, abs=1e-9)
    f = TrackingFilter(3.0, T)
    for k in range(500):  # theta = a t^2 / 2 from rest: the aided prediction is exact
        angle, velocity = f.update(0.5 * 1.7 * (k * T) ** 2, acceleration=1.7)
        assert angle == pytest.approx(0.5 * 1.7 * (k * T) ** 2, abs=1e-12)
        assert velocity == pytest.approx(1.7 * k * T, abs=1e-10)


def test_tracking_filter_rejects_encoder_noise_better_than_a_differentiated_angle():
    rng = np.random.default_rng(0)
    noise = rng.normal(0.0, math.radians(0.5), 5000)
    tracking, naive = TrackingFilter(12.0, T), FilteredDifference(0.02, T)
    angle_est, vel_track, vel_naive = [], [], []
    for z in noise:
        a, v = tracking.update(z)
        angle_est.append(a)
        vel_track.append(v)
        vel_naive.append(naive.update(z))
    assert np.std(angle_est[500:]) < 0.5 * np.std(noise)
    assert np.std(vel_track[500:]) < 0.3 * np.std(vel_naive[500:])


# ---------------------------------------------------------------------------------------
# Force split
# ---------------------------------------------------------------------------------------
def test_split_delivers_the_torque_and_keeps_cables_in_tension():
    r, fn, fmin = 0.02, 300.0, 30.0
    for tau in np.linspace(-40.0, 40.0, 161):
        f0, f1 = split_torque(tau, r, fn, fmin)
        assert (f0 - f1) * r == pytest.approx(tau, abs=1e-9)
        assert min(f0, f1) >= fmin - 1e-9
        if abs(tau) / (2 * r) <= fn - fmin:
            assert 0.5 * (f0 + f1) == pytest.approx(fn)
    # continuous at the switch to one-cable loading
    edge = 2 * r * (fn - fmin)
    for sign in (1.0, -1.0):
        below = split_torque(sign * (edge - 1e-9), r, fn, fmin)
        above = split_torque(sign * (edge + 1e-9), r, fn, fmin)
        assert below == pytest.approx(above, abs=1e-5)


def test_split_rate_is_the_derivative_of_the_split():
    r, fn, fmin, h = 0.02, 300.0, 30.0, 1e-6
    for tau in (-20.0, -1.0, 0.0, 2.0, 15.0):
        f0, f1, d0, d1 = split_torque_rate(tau, 3.0, r, fn, fmin)
        plus = split_torque(tau + 3.0 * h, r, fn, fmin)
        minus = split_torque(tau - 3.0 * h, r, fn, fmin)
        assert (f0, f1) == pytest.approx(split_torque(tau, r, fn, fmin))
        assert d0 == pytest.approx((plus[0] - minus[0]) / (2 * h), rel=1e-6, abs=1e-6)
        assert d1 == pytest.approx((plus[1] - minus[1]) / (2 * h), rel=1e-6, abs=1e-6)


# ---------------------------------------------------------------------------------------
# The feed-forward chain against independent formulas
# ---------------------------------------------------------------------------------------
P = NOMINAL
RT = P.gas_constant * P.temperature


def paper_pressure_bar(c_pct, force):
    """Eq 10, written out from the paper."""
    return (0.025 + 0.2181 * c_pct + 0.001016 * force - 0.01748 * c_pct ** 2 - 4.796e-05 * c_pct * force
            + 0.000533 * c_pct ** 3 + 7.474e-06 * c_pct ** 2 * force)


def paper_volume(x):
    """Eq 9, x in m."""
    return 0.0635 * x ** 3 + 0.035 * x ** 2 + 0.0059 * x + 0.000377


def paper_flow(area, pu, pd):
    """Eq 7 for pu >= pd (Pa abs), kg/s."""
    g, cf, cr = P.gamma, P.discharge_coefficient, P.critical_ratio
    ratio = pd / pu
    if ratio <= cr:
        lam = math.sqrt(g / RT * (2 / (g + 1)) ** ((g + 1) / (g - 1))) * cf * pu
    else:
        lam = math.sqrt(2 * g / (RT * (g - 1))) * math.sqrt(1 - ratio ** ((g - 1) / g)) * ratio ** (1 / g) * cf * pu
    return area * lam


def paper_contractions(theta):
    """Eq 14 (m) for the flexor and the extensor."""
    return (P.initial_contraction + P.pulley_radius * (theta + math.pi / 4),
            P.initial_contraction + P.pulley_radius * (math.pi / 4 - theta))


def paper_forces(ref: ReferenceSample, fn, fmin=FeedbackGains().min_force):
    """Eq 1 (fixed hip) and the symmetric split, one cable at fmin when the other must carry it all."""
    m, length, r = P.shank_mass, P.shank_length, P.pulley_radius
    tau = (m * length ** 2 / 3 * ref.acceleration + P.knee_friction * ref.velocity
           + 0.5 * length * m * P.gravity * math.sin(ref.angle + ref.hip_angle))
    if abs(tau) / (2 * r) <= fn - fmin:
        return fn + tau / (2 * r), fn - tau / (2 * r)
    return (fmin + tau / r, fmin) if tau > 0 else (fmin, fmin - tau / r)


def reference_pressures_pa(ref, fn):
    forces = paper_forces(ref, fn)
    return [paper_pressure_bar(100 * c / 0.3, f) * 1e5 + P.atmosphere_pa
            for c, f in zip(paper_contractions(ref.angle), forces)]


@pytest.mark.parametrize("kind, options, duration, fn, tolerance_bar", [
    ("sine", {}, 20.0, 300.0, 0.002),
    ("step", {"amplitude_deg": 20.0, "rise_time_s": 1.5}, 3.0, 300.0, 0.002),
    ("step", {"amplitude_deg": 20.0, "rise_time_s": 1.5}, 3.0, 120.0, 0.002),  # one cable at min_force
    ("chirp", {"end_frequency_hz": 0.3, "duration_s": 20.0}, 20.0, 300.0, 0.005),
])
def test_feedforward_duties_drive_the_forward_model_along_the_reference_pressures(kind, options, duration, fn,
                                                                                  tolerance_bar):
    """Integrate eq 8 (independent implementation, 0.5 ms RK2) along the reference's exact
    kinematics with the feed-forward's held duties: the pressures follow eq 10's.

    The references stay within the valves' capacity (the largest duty is about 0.6)."""
    ref = make_reference(kind, **options)
    ctrl = FeedforwardPID(NOMINAL, cocontraction_force=fn)
    ctrl.reset()
    fn = ctrl.cocontraction_force
    pressures = reference_pressures_pa(ref.sample(0.0), fn)
    supply, atm = P.supply_pa, P.atmosphere_pa
    sub = 20
    h = T / sub
    worst = 0.0
    for k in range(int(round(duration / T))):
        t = k * T
        _, u0, u1 = ctrl.feedforward(t, ref.sample(t))
        duties = (u0, u1)

        def rates(time, p):
            s = ref.sample(time)
            out = []
            for i, (c, sign) in enumerate(zip(paper_contractions(s.angle), (1.0, -1.0))):
                c_rate = sign * P.pulley_radius * s.velocity
                v = paper_volume(c)
                v_rate = (3 * 0.0635 * c ** 2 + 2 * 0.035 * c + 0.0059) * c_rate
                u = duties[i]
                flow = (paper_flow(u * P.valve_area_max, supply, p[i]) if u > 0
                        else -paper_flow(-u * P.valve_area_max, p[i], atm) if u < 0 else 0.0)
                out.append(P.gamma * RT * flow / v - P.gamma * p[i] * v_rate / v)
            return out

        for j in range(sub):
            tj = t + j * h
            k1 = rates(tj, pressures)
            mid = [p + 0.5 * h * d for p, d in zip(pressures, k1)]
            k2 = rates(tj + 0.5 * h, mid)
            pressures = [p + h * d for p, d in zip(pressures, k2)]
        expected = reference_pressures_pa(ref.sample(t + T), fn)
        worst = max(worst, max(abs(a - b) for a, b in zip(pressures, expected)) / 1e5)
    assert worst < tolerance_bar


def test_feedforward_branches_by_the_sign_of_the_mass_flow():
    ctrl = FeedforwardPID(NOMINAL)
    ctrl.reset()
    # At rest, hanging: no flow, no duty.
    _, u0, u1 = ctrl.feedforward(0.0, ReferenceSample(angle=0.0))
    assert (u0, u1) == (0.0, 0.0)
    # Flexing: the flexor contracts and takes more force (inlet); the extensor lengthens
    # and sheds force (exhaust).
    _, u0, u1 = ctrl.feedforward(0.0, ReferenceSample(angle=0.1, velocity=0.2, acceleration=0.5))
    assert u0 > 0.0 > u1
    m0, m1 = ctrl.model_mass_flows
    p0, p1 = ctrl.model_pressures_pa
    assert u0 == pytest.approx(m0 / (paper_flow(P.valve_area_max, P.supply_pa, p0)), rel=1e-9)
    assert u1 == pytest.approx(m1 / (paper_flow(P.valve_area_max, p1, P.atmosphere_pa)), rel=1e-9)


def test_feedforward_mass_flow_matches_eq13_with_finite_difference_rates():
    """m-dot = P-dot V / (gamma R T) + P V-dot / (R T) with P-dot, V-dot from finite differences
    of eq 10 / eq 9 along the reference (checks the analytic derivatives of eq 10)."""
    ref = make_reference("step", amplitude_deg=15.0, rise_time_s=0.8)
    ctrl = FeedforwardPID(NOMINAL, lead=0.0)
    fn, eps = ctrl.cocontraction_force, 1e-5
    for t in (1.1, 1.3, 1.5, 1.7):
        ctrl.reset()
        ctrl.feedforward(t, ref.sample(t))
        before = reference_pressures_pa(ref.sample(t - eps), fn)
        after = reference_pressures_pa(ref.sample(t + eps), fn)
        now = reference_pressures_pa(ref.sample(t), fn)
        c_now = paper_contractions(ref.sample(t).angle)
        c_b, c_a = paper_contractions(ref.sample(t - eps).angle), paper_contractions(ref.sample(t + eps).angle)
        for i in range(2):
            p_rate = (after[i] - before[i]) / (2 * eps)
            v_rate = (paper_volume(c_a[i]) - paper_volume(c_b[i])) / (2 * eps)
            flow = p_rate * paper_volume(c_now[i]) / (P.gamma * RT) + now[i] * v_rate / RT
            assert ctrl.model_mass_flows[i] == pytest.approx(flow, rel=1e-5)
            assert ctrl.model_pressures_pa[i] == pytest.approx(now[i], rel=1e-12)


def test_feedforward_torque_matches_mujoco_inverse_dynamics_with_moving_hip(clean_callbacks):
    """Eq 1 + the hip coupling equals the knee torque MuJoCo's inverse dynamics needs."""
    from hurex_mj.plant.model import compile_model

    model, _ = compile_model(NOMINAL, scene=False)
    data = mujoco.MjData(model)
    hip = model.joint("hip")
    knee = model.joint("knee")
    ref = make_reference("gait", stride_period_s=2.0)
    with_coupling, without = FeedforwardPID(NOMINAL), FeedforwardPID(NOMINAL, hip_coupling=False)
    worst_with, worst_without = 0.0, 0.0
    for t in np.linspace(0.0, 2.0, 41):
        s = ref.sample(float(t))
        data.qpos[hip.qposadr[0]], data.qpos[knee.qposadr[0]] = s.hip_angle, s.angle
        data.qvel[hip.dofadr[0]], data.qvel[knee.dofadr[0]] = s.hip_velocity, s.velocity
        data.qacc[hip.dofadr[0]], data.qacc[knee.dofadr[0]] = s.hip_acceleration, s.acceleration
        mujoco.mj_inverse(model, data)
        needed = data.qfrc_inverse[knee.dofadr[0]]
        args = (s.angle, s.velocity, s.acceleration, s.hip_angle, s.hip_velocity, s.hip_acceleration)
        worst_with = max(worst_with, abs(with_coupling.torque(*args) - needed))
        worst_without = max(worst_without, abs(without.torque(*args) - needed))
    assert worst_with < 1e-6
    assert worst_without > 1.0  # eq 1 alone misses N m of hip coupling during gait


def test_feedforward_torque_rate_is_the_time_derivative_of_the_torque():
    ref = make_reference("gait", stride_period_s=3.0)
    ctrl = FeedforwardPID(NOMINAL)
    h = 1e-5
    for t in (0.3, 1.1, 2.2):
        s = ref.sample(t)
        sp, sm = ref.sample(t + h), ref.sample(t - h)
        hip_jerk = (sp.hip_acceleration - sm.hip_acceleration) / (2 * h)
        tau, rate = ctrl.torque_and_rate(s.angle, s.velocity, s.acceleration, s.jerk, s.hip_angle,
                                         s.hip_velocity, s.hip_acceleration, hip_jerk)
        tp = ctrl.torque(sp.angle, sp.velocity, sp.acceleration, sp.hip_angle, sp.hip_velocity, sp.hip_acceleration)
        tm = ctrl.torque(sm.angle, sm.velocity, sm.acceleration, sm.hip_angle, sm.hip_velocity, sm.hip_acceleration)
        assert tau == pytest.approx(ctrl.torque(s.angle, s.velocity, s.acceleration, s.hip_angle,
                                                s.hip_velocity, s.hip_acceleration))
        assert rate == pytest.approx((tp - tm) / (2 * h), rel=1e-5, abs=1e-6)


def test_controllers_built_for_a_perturbed_plant_keep_the_nominal_model():
    """A scenario that changes the plant (+50 % shank mass) builds the twin with it and the
    controllers without it: their torque is eq 1 with the nominal J and G."""
    from hurex_mj.sim.build import build
    from hurex_mj.sim.scenario import load_scenario

    setup = build(load_scenario("shank_mass_plus50"), "ff_pid", duration=0.1)
    assert setup.twin.params.shank_mass == pytest.approx(6.0)
    assert setup.controller.nominal.shank_mass == pytest.approx(4.0)
    m, length, g = 4.0, 0.45, 9.81
    a, theta = 0.3, 0.1
    expected = m * length**2 / 3.0 * a + 10.0 * 0.0 + 0.5 * length * m * g * math.sin(theta)
    assert setup.controller.torque(theta, 0.0, a, 0.0, 0.0, 0.0) == pytest.approx(expected)


def test_feedforward_torque_scales_with_its_own_model_mass():
    heavy = TwinParams(shank_mass=6.0)
    light, nominal = FeedforwardPID(TwinParams()), FeedforwardPID(heavy)
    args = (0.1, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert nominal.torque(*args) == pytest.approx(1.5 * light.torque(*args))


# ---------------------------------------------------------------------------------------
# Registry and protocol
# ---------------------------------------------------------------------------------------
def _measurement(knee=0.0, forces=(300.0, 300.0)):
    return Measurement(time=0.0, knee=knee, knee_velocity=0.0, hip=0.0, cable_forces=np.array(forces),
                       pressures_bar=np.array([1.4, 1.4]))


def test_registry_builds_both_and_rejects_unknown_names_and_options():
    assert set(CONTROLLERS) == {"pid", "ff_pid"}
    assert type(make_controller("pid")) is ImpedancePID and type(make_controller("ff_pid")) is FeedforwardPID
    for name in CONTROLLERS:
        ctrl = make_controller(name)
        assert ctrl.sample_time == 0.01
        assert ctrl.cocontraction_force == FeedbackGains().cocontraction_force
    with pytest.raises(ValueError, match="valid names: pid, ff_pid"):
        make_controller("lqr")
    with pytest.raises(ValueError, match="unknown option.*stifness.*valid options: sample_time, stiffness"):
        make_controller("pid", stifness=3.0)
    assert "hip_coupling" in controller_options("ff_pid") and "hip_coupling" not in controller_options("pid")
    with pytest.raises(ValueError, match="stiffness"):
        make_controller("ff_pid", stiffness=-1.0)
    with pytest.raises(ValueError, match="cocontraction_force"):
        make_controller("pid", cocontraction_force=10.0, min_force=30.0)


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_reset_makes_runs_repeat_and_duties_stay_in_range(name):
    ctrl = make_controller(name)
    ref = make_reference("step", amplitude_deg=20.0)
    rng = np.random.default_rng(3)
    readings = [(float(rng.normal(0, 0.02)), tuple(rng.uniform(100, 500, 2))) for _ in range(300)]

    def go():
        ctrl.reset()
        out = []
        for k, (knee, forces) in enumerate(readings):
            out.append(ctrl.step(k * T, _measurement(knee, forces), ref.sample(k * T)))
        return np.array(out)

    first, second = go(), go()
    assert np.array_equal(first, second)
    assert np.all(np.abs(first) <= 1.0)


def test_same_feedback_gains_in_both_controllers():
    pid, ff = make_controller("pid"), make_controller("ff_pid")
    assert pid.gains == ff.gains
    # Hanging at rest the feed-forward is zero, so both controllers give the same duties.
    ref = ReferenceSample(angle=0.0)
    assert pid.step(0.0, _measurement(), ref) == pytest.approx(ff.step(0.0, _measurement(), ref))


# ---------------------------------------------------------------------------------------
# Closed loop on the full twin (short horizon; full length in the slow tests)
# ---------------------------------------------------------------------------------------
def closed_loop(name, duration, *, noise_deg=None, seed=1, reference=None, **plant):
    from hurex_mj.plant.twin import KneeTwin
    from hurex_mj.sim.runner import run

    ref = reference or make_reference("sine")
    sensors = hurex_mj.SensorSpec().with_knee_noise(math.radians(noise_deg)) if noise_deg else None
    twin = KneeTwin(hip=ref.hip, sensors=sensors, seed=seed, **plant)
    ctrl = make_controller(name)
    log = run(twin, ctrl, ref, duration, initial_mean_force=ctrl.cocontraction_force)
    error = np.degrees(log.knee - log.reference)
    return {"rmse": float(np.sqrt(np.mean(error ** 2))), "max": float(np.max(np.abs(error))),
            "air_g": 1e3 * float(log.air_used[-1]), "log": log}


@pytest.mark.parametrize("plant", [{}, {"shank_mass": 6.0}], ids=["nominal", "mass+50%"])
def test_feedforward_beats_pid_on_the_twin_short_run(clean_callbacks, plant):
    pid = closed_loop("pid", 8.0, **plant)
    ff = closed_loop("ff_pid", 8.0, **plant)
    print(f"\n{plant or 'nominal'}: PID {pid['rmse']:.4f} deg, FF+PID {ff['rmse']:.4f} deg (8 s of the sine)")
    assert ff["rmse"] < pid["rmse"]


SCENARIOS = {
    "nominal": {},
    "noise 0.5 deg": {"noise_deg": 0.5},
    "mass +50%": {"shank_mass": 6.0},
    "mass -50%": {"shank_mass": 2.0},
    "friction +50%": {"knee_friction": 15.0},
    "friction -50%": {"knee_friction": 5.0},
}


@pytest.fixture(scope="module")
def full_runs():
    """The paper's experiment (the 60 s sine) for both controllers in every scenario."""
    results = {label: {name: closed_loop(name, 60.0, **options) for name in ("pid", "ff_pid")}
               for label, options in SCENARIOS.items()}
    print("\n| scenario | PID RMSE | PID max | PID air g | FF+PID RMSE | FF+PID max | FF+PID air g |")
    for label, r in results.items():
        print(f"| {label} | {r['pid']['rmse']:.4f} | {r['pid']['max']:.3f} | {r['pid']['air_g']:.3f} | "
              f"{r['ff_pid']['rmse']:.4f} | {r['ff_pid']['max']:.3f} | {r['ff_pid']['air_g']:.3f} |")
    return results


@pytest.mark.slow
@pytest.mark.parametrize("label", list(SCENARIOS))
def test_targets_ordering_and_air_in_every_scenario(full_runs, label):
    r = full_runs[label]
    assert r["ff_pid"]["rmse"] < r["pid"]["rmse"]
    assert r["ff_pid"]["air_g"] <= r["pid"]["air_g"]


@pytest.mark.slow
def test_targets_accuracy(full_runs):
    nominal = full_runs["nominal"]
    assert nominal["ff_pid"]["rmse"] <= 0.05
    assert nominal["pid"]["rmse"] >= 3.0 * nominal["ff_pid"]["rmse"]
    for label in ("mass +50%", "mass -50%", "friction +50%", "friction -50%"):
        assert full_runs[label]["ff_pid"]["rmse"] <= 0.3, label
    assert full_runs["noise 0.5 deg"]["ff_pid"]["rmse"] <= 0.15


@pytest.mark.slow
def test_targets_air_with_noise(full_runs):
    assert full_runs["noise 0.5 deg"]["ff_pid"]["air_g"] <= 2.0 * full_runs["nominal"]["ff_pid"]["air_g"]


def test_the_estimator_is_not_fed_accelerations_no_knee_can_have():
    """Issue #8 item 12 (in part): a reference far faster than any knee must not drive the
    knee estimate; the bound is the device's largest cable torque plus gravity over J."""
    from types import SimpleNamespace

    from hurex_mj.physics import pma

    nominal = TwinParams()
    ctrl = make_controller("pid")
    knees = np.linspace(-nominal.knee_limit, nominal.knee_limit, 61)
    contraction = pma.contraction_from_knee(knees)
    forces = pma.force_from_pressure(100.0 * contraction / 0.3, nominal.supply_pressure_bar)
    torque = np.max(forces) * nominal.pulley_radius
    expected = (torque + nominal.gravity_coefficient) / nominal.knee_inertia
    assert ctrl.acceleration_limit == pytest.approx(expected, rel=1e-12)
    reading = SimpleNamespace(knee=0.0, knee_velocity=0.0)
    fast, bounded = make_controller("pid"), make_controller("pid")
    for k in range(5):
        a = fast.estimate(reading, ReferenceSample(angle=0.0, acceleration=1.0e5))
        b = bounded.estimate(reading, ReferenceSample(angle=0.0, acceleration=expected))
        assert a == b
    raw = TrackingFilter(fast.estimator.bandwidth, fast.sample_time, damping=fast.estimator.damping)
    for _ in range(5):
        raw.update(0.0, 1.0e5)
    assert abs(raw.velocity) > 100.0 * abs(fast.estimator.velocity)  # what the bound spares the estimate


def test_a_controller_period_beyond_a_second_is_rejected():
    with pytest.raises(ValueError, match=r"sample_time.*\(0, 1\] s"):
        make_controller("pid", sample_time=1e300)
