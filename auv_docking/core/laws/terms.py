"""
What a control step reports, by name: the error variables of the stage that ran.

Stage 1 (and homing): z1, z2, z3 = (z3x, z3y), z4, eqs. (4), (7), (8), (12); stage 2:
z6 = (z6x, z6y), z7, z8 = (z8x, z8y), z9 and the reference l_xd, eqs. (19)-(28); NaN where
the stage has none. The name groups make the offline log's columns (core.sim.loop.COLS)
and docking/errors (core.onboard.runtime.ERROR_NAMES).
"""

import math

from .stage1 import Stage1Terms
from .stage2 import Stage2Terms
from ..jit import jitable

STEP = ('stage', 'range', 'l_x', 'l_y', 'alpha_1')  # code, [m], [m], [m], [rad]
TERMS = ('z1', 'z2', 'z3x', 'z3y', 'z4', 'z6x', 'z6y', 'z7', 'z8x', 'z8y', 'z9', 'l_xd')
TAU_CMD = ('tau_u_cmd', 'tau_v_cmd', 'tau_w_cmd')  # [N, N, N m] before saturation
ESTIMATES = ('psi_hat_Du', 'psi_hat_Duu', 'psi_hat_Dv', 'psi_hat_Dvv', 'psi_hat_Dw',
             'psi_hat_Dww')  # the stage-2 damping estimates, eqs. (31)-(32)
CURRENT = ('current_x', 'current_y')  # [m/s] the onboard estimate, station frame
NAN = math.nan
NONE = (NAN,) * len(TERMS)


@jitable
def stage1_terms(a):
    """Return the TERMS of Stage1Terms a (NaN for stage 2's)."""
    return (a.z1, a.z2, a.z3[0], a.z3[1], a.z4, NAN, NAN, NAN, NAN, NAN, NAN, NAN)


@jitable
def stage2_terms(b, l_xd: float):
    """Return the TERMS of Stage2Terms b with its reference l_xd [m] (NaN for stage 1's)."""
    return (NAN, NAN, NAN, NAN, NAN, b.z6[0], b.z6[1], b.z7, b.z8[0], b.z8[1], b.z9, l_xd)


def law_terms(terms, l_xd: float) -> tuple:
    """Return the TERMS of Stage1Terms or Stage2Terms (with l_xd [m]); all NaN for None."""
    if isinstance(terms, Stage1Terms):
        return stage1_terms(terms)
    if isinstance(terms, Stage2Terms):
        return stage2_terms(terms, l_xd)
    return NONE
