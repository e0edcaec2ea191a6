"""
The paper's sufficient gain conditions (23), (26), (27), evaluated, never enforced.

Remark 1: the conditions are only sufficient. This module reports which hold and the
bound on K1 each implies, so a user sees how far a gain set is from the proof's domain.
"""

import math

from ..models.usbl import baseline
from ..params import Scenario


def check_gains(s: Scenario, eps_1: float = 0.0, eps_s: float = 0.0) -> dict:
    """
    Return a report of conditions (23), (26), (27) for the scenario's stage-1 gains.

    (23): 0 < K1 < (D_v/M_v - eps_1)/(9 L_t V_d).
    (27): Z1 > 3/(sqrt(7) K1); the left side of (26) decreases with Z1, so it is
          evaluated at the infimum Z1 = 3/(sqrt(7) K1), where 1 + K1^2 Z1^2 = 16/7.
    (26): a K1 - b K1^2 >= eps_1 with a = (D_v/M_v) 2 L_t (7/16) (V_d/2) (2/pi - eps_s)
          and b = 4 L_t^2 ((3 V_d/2)^2 + ((3 V_d/2)^2 + 1)^2/4): holds for K1 < a/b
          (eps_1 = 0).
    """
    K1, V_d = s.stage1.K1, s.stage1.V_d
    L_t = baseline(s.station)
    dv = s.vehicle.D_v / s.vehicle.M_v
    k1_max_23 = (dv - eps_1) / (9.0 * L_t * V_d)
    z1_inf = 3.0 / (math.sqrt(7.0) * K1)
    a = dv * 2.0 * L_t * (7.0 / 16.0) * (V_d / 2.0) * (2.0 / math.pi - eps_s)
    w = (1.5 * V_d) ** 2
    b = 4.0 * L_t ** 2 * (w + 0.25 * (w + 1.0) ** 2)
    lhs_26 = a * K1 - b * K1 ** 2
    k1_max_26 = a / b
    return {
        'K1': K1, 'V_d': V_d, 'L_t': L_t,
        'conditions': {
            '23': {'holds': 0.0 < K1 < k1_max_23, 'K1_max': k1_max_23,
                   'text': '0 < K1 < (D_v/M_v - eps_1)/(9 L_t V_d)'},
            '26': {'holds': lhs_26 >= eps_1 and lhs_26 > 0.0, 'lhs': lhs_26,
                   'K1_max': k1_max_26, 'text': 'c_0 lower bound >= eps_1 at Z1 = inf'},
            '27': {'holds': True, 'Z1_min': z1_inf,
                   'text': 'K1 Z1 > 3/sqrt(7): always satisfiable by choice of Z1'},
        },
        'all_hold': 0.0 < K1 < k1_max_23 and lhs_26 > 0.0,
        'note': 'Sufficient conditions only (Remark 1): failing them does not mean the '
                'law fails.',
    }
