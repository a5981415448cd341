"""The callbacks' physics, written once: plain functions over the parameter vector and mjData arrays.

Both backends run these bodies. The Python backend (:mod:`hurex_mj.plant.callbacks`) calls
them as they are, with the twin's parameter vector as a list of floats and the mjData
fields as numpy views (``d.act``, ``d.userdata``, ...); the native backend
(:mod:`hurex_mj.plant.native.compiled`) compiles the same source with numba
(``register_jitable``) and calls it with typed pointers into the raw mjData memory, which
index like arrays (both through the copies :mod:`hurex_mj.plant.law_bodies` makes for
the registered muscle laws). So a muscle law, a plant fault or the hip drive is one piece of code,
and the backends agree bit for bit because they perform the same float operations in the
same order.

Arguments: `p` the parameter vector (:data:`hurex_mj.plant.layout.W` names its words),
`pma` 0 (flexor) or 1 (extensor), `i` the PMA's actuator id, and 1-D float arrays named
after the mjData fields (`act`, `act_dot`, `user` = ``userdata``, `length` =
``actuator_length``, `velocity` = ``actuator_velocity``, ...). Only plain float
arithmetic and the kernels of :mod:`hurex_mj.physics` (no numpy calls, no Python
objects): what numba compiles.
"""

from __future__ import annotations

from hurex_mj.physics import pneumatic_kernel as _kernel
from hurex_mj.physics.muscle_laws import registered_laws
from hurex_mj.plant import layout as L


def clip_duty(duty: float) -> float:
    """Clip a duty to [-1, 1] (plain float math)."""
    return -1.0 if duty < -1.0 else (1.0 if duty > 1.0 else duty)


def valve_areas(area: float, leak: float, duty: float) -> tuple[float, float]:
    """(inlet, exhaust) m^2 of a proportional valve pair of full-open `area` and always-open
    exhaust `leak` (m^2) at `duty` (clipped): inlet u A for u >= 0, else exhaust leak - u A."""
    u = clip_duty(duty)
    if u >= 0.0:
        return u * area, leak
    return 0.0, leak - u * area


def pma_of(p, i):
    """0 / 1 when actuator `i` is the flexor / extensor PMA, else -1."""
    if i == int(p[L.W.flexor_actuator]):
        return 0
    if i == int(p[L.W.extensor_actuator]):
        return 1
    return -1


def contraction(p, pma, i, length, user):
    """PMA contraction, m (eq 14 through the tendon length, plus a slack cable's fault word)."""
    return p[L.W.contraction_at_zero_angle] - length[i] + user[L.U_CABLE_SLACK[0] + pma]


# ---- the muscle law: the one seam (p[W.muscle] is the law's code) ----
# A PMA's act holds [air in, air out, the law's states..., pressure]; `states` is the
# address of its first state, p[L.LAW_WORDS:] the law's words. These three are the plain
# Python form (the registry looked up at each call); the backends run the copies of these
# bodies that :mod:`hurex_mj.plant.law_bodies` makes, whose seam calls each registered law's
# functions directly.

def muscle_gain(p, c, act, states):
    """d(tendon force)/d(P abs), N/Pa, at contraction `c` m: the cable pulls (negative)."""
    return _law_of(p).tendon_gain(p, L.LAW_WORDS, c, act, states)


def muscle_bias(p, c, act, states):
    """Tendon force at P = 0 abs, N, at contraction `c` m."""
    return _law_of(p).tendon_bias(p, L.LAW_WORDS, c, act, states, p[L.W.atmosphere_pa])


def muscle_state_rates(p, act, act_dot, states, contraction_rate):
    """Write the law's state rates into `act_dot` (`contraction_rate` m/s)."""
    _law_of(p).state_rates(p, L.LAW_WORDS, act, act_dot, states, contraction_rate)


def _law_of(p):
    return registered_laws()[int(p[L.W.muscle])]


# ---- the actuator callbacks' bodies ----
def pma_rates(p, pma, i, inlet_area, exhaust_area, act, act_dot, user, length, velocity):
    """act_dyn: write PMA `pma`'s act_dot [inlet kg/s, exhaust kg/s, law states, dP/dt Pa/s]
    (eqs 7-9, 14) for the valve areas its duty commands (m^2), after the plant faults."""
    adr = int(p[L.W.flexor_actadr + pma])
    pressure_at = adr + int(p[L.W.pressure_offset])
    pressure = act[pressure_at]
    c = contraction(p, pma, i, length, user)
    full_area = p[L.W.flexor_area + pma]
    stuck = user[L.U_INLET_STUCK[0] + pma]
    if stuck != 0.0:  # the inlet spool holds its stuck opening whatever the duty
        inlet_area = (stuck - 1.0) * full_area
    stuck = user[L.U_EXHAUST_STUCK[0] + pma]
    if stuck != 0.0:
        exhaust_area = p[L.W.flexor_leak + pma] + (stuck - 1.0) * full_area
    exhaust_area = exhaust_area + user[L.U_EXTRA_LEAK[0] + pma]
    supply = p[L.W.supply_pa] - user[L.U_SUPPLY_DROP]
    cf, cr, g = p[L.W.discharge], p[L.W.critical_ratio], p[L.W.gamma]
    ch, un = p[L.W.choked], p[L.W.unchoked]
    inflow = _kernel.mass_flow(inlet_area, supply, pressure, cf, cr, g, ch, un) if inlet_area > 0.0 else 0.0
    outflow = (_kernel.mass_flow(exhaust_area, pressure, p[L.W.atmosphere_pa], cf, cr, g, ch, un)
               if exhaust_area > 0.0 else 0.0)
    volume = _kernel.volume_m3(c)
    volume_rate = -_kernel.volume_slope_m2(c) * velocity[i]
    rate = _kernel.pressure_rate(pressure, volume, volume_rate, inflow - outflow, g, p[L.W.gas_constant],
                                 p[L.W.temperature])
    act_dot[adr + L.ACT_AIR_IN] = inflow
    act_dot[adr + L.ACT_AIR_OUT] = outflow
    act_dot[pressure_at] = rate
    muscle_state_rates(p, act, act_dot, adr + L.ACT_HYSTERESIS, -velocity[i])
    user[L.U_PREDICTED_PRESSURE[0] + pma] = pressure + rate * p[L.W.timestep]  # MuJoCo's explicit Euler step
    user[L.U_PREDICTED_FOR[0] + pma] = user[L.U_CURRENT_STEP] + 1.0


def pma_dyn(p, pma, i, act, act_dot, ctrl, user, length, velocity):
    """act_dyn with the twin's proportional valves (their areas in `p`): :func:`pma_rates` at
    the areas of the actuator's duty ``ctrl[i]``."""
    inlet_area, exhaust_area = valve_areas(p[L.W.flexor_area + pma], p[L.W.flexor_leak + pma], ctrl[i])
    pma_rates(p, pma, i, inlet_area, exhaust_area, act, act_dot, user, length, velocity)


def tendon_gain(p, pma, i, act, user, length):
    """act_gain: d(tendon force)/d(P abs) of PMA `pma`, N/Pa (0 when its cable is broken)."""
    if user[L.U_CABLE_BROKEN[0] + pma] != 0.0:
        return 0.0
    states = int(p[L.W.flexor_actadr + pma]) + L.ACT_HYSTERESIS
    return muscle_gain(p, contraction(p, pma, i, length, user), act, states)


def tendon_bias(p, pma, i, act, user, length):
    """act_bias: tendon force of PMA `pma` at P = 0 abs, N (0 when its cable is broken)."""
    if user[L.U_CABLE_BROKEN[0] + pma] != 0.0:
        return 0.0
    states = int(p[L.W.flexor_actadr + pma]) + L.ACT_HYSTERESIS
    return muscle_bias(p, contraction(p, pma, i, length, user), act, states)


# ---- the control callback's bodies ----
def count_step(p, time, act, user):
    """Step bookkeeping (in ``userdata``, see :mod:`hurex_mj.plant.layout`).

    The control callback runs at the start of every mj_step (and every mj_forward).
    ``steps_seen`` counts the consecutive timesteps from the time origin at whose start
    it ran; ``step_missed`` is set when it first runs at a later timestep than the next
    expected one, or when a PMA's pressure is not where the previous step's act_dyn said
    its Euler step would put it (a step without the callbacks leaves act unchanged).
    """
    step = float(round((time - user[L.U_TIME_ORIGIN]) / p[L.W.timestep]))
    user[L.U_CURRENT_STEP] = step  # read by act_dyn, which runs after this in the same forward
    seen = user[L.U_STEPS_SEEN]
    if step == seen:
        user[L.U_STEPS_SEEN] = seen + 1.0
        for k in range(2):
            if user[L.U_PREDICTED_FOR[0] + k] == step:
                predicted = user[L.U_PREDICTED_PRESSURE[0] + k]
                pressure = act[int(p[L.W.flexor_actadr + k]) + int(p[L.W.pressure_offset])]
                if abs(pressure - predicted) > 1e-9 * abs(predicted):
                    user[L.U_STEP_MISSED] = 1.0
    elif step > seen:
        user[L.U_STEP_MISSED] = 1.0


def drive(p, hip_angle, hip_velocity, hip_acceleration, knee_torque, qpos, qvel, act, length, user, passive, bias,
          mass, applied, ctrl):
    """Write the knee loads' sum `knee_torque` (N m) into the knee's ``qfrc_applied`` and the hip
    drive's torque into its actuator's ``ctrl``: the torque that gives the hip its commanded
    acceleration (the trajectory's plus a stiff PD on the residual).

    M [a_h, a_k]^T = f + [tau_h, 0]^T with f the bias, passive, applied and cable forces,
    all from the current state (the cable force law evaluated here, since MuJoCo computes
    ``qfrc_actuator`` after this callback), so a step depends on the state alone; the
    knee's joint-limit reaction is left to the PD.
    """
    k, h = int(p[L.W.knee_dof]), int(p[L.W.hip_dof])
    applied[k] = knee_torque
    hip_cmd = (hip_acceleration + p[L.W.hip_kv] * (hip_velocity - qvel[h])
               + p[L.W.hip_kp] * (hip_angle - qpos[int(p[L.W.hip_qpos])]))
    cable_torque = 0.0
    force_min = p[L.W.force_min]
    for pma in range(2):
        if user[L.U_CABLE_BROKEN[0] + pma] != 0.0:
            continue
        i = int(p[L.W.flexor_actuator + pma])
        adr = int(p[L.W.flexor_actadr + pma])
        c = contraction(p, pma, i, length, user)
        states = adr + L.ACT_HYSTERESIS
        force = _kernel.tendon_force(muscle_gain(p, c, act, states), muscle_bias(p, c, act, states),
                                     act[adr + int(p[L.W.pressure_offset])], force_min)
        cable_torque += p[L.W.flexor_coef + pma] * force
    f_knee = passive[k] - bias[k] + knee_torque + cable_torque
    f_hip = passive[h] - bias[h]
    m_hh, m_kk, m_hk = mass[int(p[L.W.hip_mass_diag])], mass[int(p[L.W.knee_mass_diag])], mass[int(p[L.W.hip_knee_mass])]
    knee_acc = (f_knee - m_hk * hip_cmd) / m_kk
    ctrl[int(p[L.W.hip_actuator])] = m_hh * hip_cmd + m_hk * knee_acc - f_hip


#: The functions of this module the callbacks run, callees first (the muscle seam, which
#: :mod:`hurex_mj.plant.law_bodies` generates per set of laws, apart).
FUNCTIONS = (clip_duty, valve_areas, pma_of, contraction, pma_rates, pma_dyn, tendon_gain, tendon_bias, count_step,
             drive)
#: The muscle seam: the functions that call the law.
SEAM = ("muscle_gain", "muscle_bias", "muscle_state_rates")
