"""
The paper's gains scaled to another vehicle: the start of `docking_tune`'s search.

The laws cancel the modelled dynamics (eqs. (9), (15), (29), (30)), so a gain is the
rate of an error's closed-loop decay, whatever the mass. Two things bound that rate:
the vehicle's authority (a faster loop saturates its command) and the sensor noise
(Section 4's, the same for every vehicle: a faster loop passes more of it to the
thrusters). The reference (Table I with the paper's gains, `REFERENCE`) shows a
bandwidth that copes with that noise; a vehicle's gain keeps the reference's ratio to
the time or speed scale of the axis it acts on, and a rate never exceeds the
reference's (`slower(k) = min(1, k)`), so the reference gives back the paper's gains:

    U     surge authority:  D_u U + D_u|u| U^2 = tau_u_max              [m/s]
    v_lim sway authority:   D_v v + D_v|v| v^2 = tau_v_max              [m/s]
    r_max yaw authority:    D_w r + D_w|w| r^2 = tau_w_max              [rad/s]
    (core/tune/feasibility.py, params.drag_speed)
    T_u = M_u U / tau_u_max, T_v = M_v v_lim / tau_v_max, T_w = J r_max / tau_w_max  [s]
    R = V_d / r_max (turning radius) [m];  g_v = (D_v + 2 D_v|v| v_lim) / M_v [1/s]

and (subscript 0: the reference; k_X = X / X_0):

    V_d = V_d0 k_U                    cruise at the same fraction of the surge authority
    K2 = K2_0 slower(1 / k_Tu)        surge speed loop, eq. (9): M_u K2 z2 within tau_u
    K1 = K1_0 / (max(1, k_R) k_Lt)    approach length 1/(2 K1 L_t): >= the reference's,
                                      and a fixed number of turning radii
    K3 = K3_0 slower(k_rmax) / k_Vd   heading rate K3 V_d of eq. (16) within r_max
    K4, K8 = (K4_0, K8_0) slower(1 / k_Tw)   yaw-rate loops, eqs. (15), (30)
    K6 = K6_0 slower(k_rmax)          stage-2 heading rate omega_d2 = K6 z7 within r_max
    K7 = K7_0 slower(1 / k_Tv)        stage-2 velocity loop, eq. (29): M K7 z8 within tau_v
    v_peak = v_peak0 min(v_lim, U)/min(v_lim, U)_0, at most PEAK_CRUISE V_d
    switch range, approach lengths: x max(1, k_R) (never shorter: the USBL noise stays)
    K5 = K5_0 k_vpeak / k_switch      the position loop's speed K5 z6 within v_peak
    estimator gains x slower(k_gv)    the observer's poles at most the reference's
    sim.t_max x max(1, k_switch / min(k_Vd, k_vpeak))   the same run, slower
    K2, K4, K7, K8 at least ROBUST e D / M with a damping error e (robust_floor)

The derivation and its limits are in docs/tuning.md.
"""

from dataclasses import dataclass
import math

from .feasibility import surge_authority, sway_authority, yaw_rate_limit
from ..models.usbl import baseline
from ..params import Actuation, Scenario, Vehicle

PEAK_CRUISE = 0.5  # [-] v_peak at most this times V_d: stage 2 is the slow approach
ROBUST = 2.0  # [-] a rate loop at least this times the damping error's rate (robust_floor)


@dataclass(frozen=True)
class Scales:
    """The time and speed scales of a vehicle that the gains are scaled by (module doc)."""

    U: float  # [m/s] surge authority (top speed through the water)
    v_lim: float  # [m/s] sway authority (the cross-track current limit)
    r_max: float  # [rad/s] yaw-rate authority
    T_u: float  # [s] M_u U / tau_u_max
    T_v: float  # [s] M_v v_lim / tau_v_max
    T_w: float  # [s] J r_max / tau_w_max
    g_v: float  # [1/s] sway damping slope at v_lim, (D_v + 2 D_v|v| v_lim) / M_v


def scales(veh: Vehicle, act: Actuation) -> Scales:
    """Return the vehicle's Scales; raise ValueError if an axis has no finite authority."""
    U = surge_authority(veh, act)
    v_lim = sway_authority(veh, act)
    r_max = yaw_rate_limit(veh, act)
    for name, x in (('surge', U), ('sway', v_lim), ('yaw', r_max)):
        if not math.isfinite(x):
            raise ValueError(f'vehicle: no {name} damping, so no finite {name} authority '
                             f'to scale the gains by (give D_{name[0]} or its quadratic)')
    return Scales(U, v_lim, r_max, veh.M_u * U / act.tau_u_max, veh.M_v * v_lim / act.tau_v_max,
                  veh.J * r_max / act.tau_w_max,
                  (veh.D_v + 2.0 * veh.D_vv * v_lim) / veh.M_v)


# The paper's gains on Table I (Section 4; V_d: docs/paper.md, 'What the paper does not say').
REFERENCE = Scenario().with_values({
    'stage1.V_d': 1.6438, 'stage1.K1': 0.01, 'stage1.K2': 0.2, 'stage1.K3': 0.1,
    'stage1.K4': 2.0, 'stage2.K5': 0.025, 'stage2.K6': 0.5, 'stage2.K7': 2.0,
    'stage2.K8': 0.5, 'stage2.v_peak': 0.2, 'supervisor.switch_range': 25.0,
    'estimator.velocity_gain': 1.0, 'estimator.current_gain': 1.5})

# The parameters `scaled` sets (and `docking_tune` searches, with the range ones).
GAINS = ('stage1.V_d', 'stage1.K1', 'stage1.K2', 'stage1.K3', 'stage1.K4', 'stage2.K5',
         'stage2.K6', 'stage2.K7', 'stage2.K8', 'stage2.v_peak', 'estimator.velocity_gain',
         'estimator.current_gain')
LENGTHS = ('supervisor.switch_range', 'approach.lateral_offset',
           'approach.staging_distance', 'approach.handover_lateral')


def slower(k: float) -> float:
    """Return min(1, k): a rate follows a weaker vehicle down, never above the reference."""
    return min(1.0, k)


def _get(s: Scenario, dotted: str):
    section, _, key = dotted.partition('.')
    return getattr(getattr(s, section), key)


def robust_floor(veh: Vehicle, damping_error: float) -> dict:
    """
    Return the least rate [1/s] of each damping-cancelling loop under a damping error.

    The laws cancel the model's linear damping D x (eqs. (9), (15), (29), (30)); a
    plant with (1 - e) D leaves e D x uncancelled, a positive feedback the loop's
    M K x must dominate: K > e D / M. The floor is ROBUST times that, for K2 (surge),
    K4 and K8 (yaw) and K7 (sway); damping_error e is a fraction (0.3 for 30 %).
    """
    e = ROBUST * damping_error
    yaw = e * veh.D_w / veh.J
    return {'stage1.K2': e * veh.D_u / veh.M_u, 'stage1.K4': yaw, 'stage2.K8': yaw,
            'stage2.K7': e * veh.D_v / veh.M_v}


def scaled_values(veh: Vehicle, act: Actuation, base: Scenario,
                  ref: Scenario = REFERENCE, damping_error: float = 0.0) -> dict:
    """
    Return {'section.key': value}: ref's gains scaled to (veh, act) (module doc).

    The lengths (switch range, approach geometry) are base's times max(1, k_R), and
    sim.t_max base's times the slow-down; the station's baseline comes from base. With
    a damping_error (a fraction), no rate loop is below its `robust_floor`.
    Raises ValueError for a vehicle without a finite authority on an axis.
    """
    a, b = scales(ref.vehicle, ref.actuation), scales(veh, act)
    V_d = ref.stage1.V_d * b.U / a.U
    k_R = (V_d / b.r_max) / (ref.stage1.V_d / a.r_max)
    k_Lt = baseline(base.station) / baseline(ref.station)
    k_len = max(1.0, k_R)
    peak = min(ref.stage2.v_peak * min(b.v_lim, b.U) / min(a.v_lim, a.U), PEAK_CRUISE * V_d)
    switch = base.supervisor.switch_range * k_len
    k_switch = switch / ref.supervisor.switch_range
    g1, g2, e = ref.stage1, ref.stage2, ref.estimator
    out = {
        'stage1.V_d': V_d,
        'stage1.K1': g1.K1 / (k_len * k_Lt),
        'stage1.K2': g1.K2 * slower(a.T_u / b.T_u),
        'stage1.K3': g1.K3 * slower(b.r_max / a.r_max) / (V_d / g1.V_d),
        'stage1.K4': g1.K4 * slower(a.T_w / b.T_w),
        'stage2.K5': g2.K5 * (peak / g2.v_peak) / k_switch,
        'stage2.K6': g2.K6 * slower(b.r_max / a.r_max),
        'stage2.K7': g2.K7 * slower(a.T_v / b.T_v),
        'stage2.K8': g2.K8 * slower(a.T_w / b.T_w),
        'stage2.v_peak': peak,
        'estimator.velocity_gain': e.velocity_gain * slower(b.g_v / a.g_v),
        'estimator.current_gain': e.current_gain * slower(b.g_v / a.g_v),
    }
    for name, k in robust_floor(veh, damping_error).items():
        out[name] = max(out[name], k)
    out.update({name: _get(base, name) * k_len for name in LENGTHS})
    slow = max(1.0, k_switch / min(V_d / g1.V_d, peak / g2.v_peak))
    out['sim.t_max'] = base.sim.t_max * slow
    return out


def scaled(base: Scenario, ref: Scenario = REFERENCE, damping_error: float = 0.0) -> Scenario:
    """Return base with its own vehicle's scaled gains (`scaled_values`), validated."""
    return base.with_values(scaled_values(base.vehicle, base.actuation, base, ref,
                                          damping_error))
