"""The plant's ocean current V_c(t) in the world frame (params.Current, the truth only)."""

import math

from ..jit import jitable


@jitable
def current_at(c, t: float):
    """Return the plant's world current (x, y) [m/s] at time t [s] (params.Current)."""
    if c.rotation_rate == 0.0 and c.strength_amplitude == 0.0:
        if c.speed == 0.0:  # x + 0 cos(.) is x: no trigonometry in the hot path
            return c.x, c.y
        return (c.x + c.speed * math.cos(math.radians(c.direction_deg)),
                c.y + c.speed * math.sin(math.radians(c.direction_deg)))
    x = c.x + c.speed * math.cos(math.radians(c.direction_deg))
    y = c.y + c.speed * math.sin(math.radians(c.direction_deg))
    a = math.radians(c.rotation_rate) / 60.0 * t
    k = 1.0 + c.strength_amplitude * math.sin(2.0 * math.pi * t / c.strength_period)
    ca, sa = math.cos(a), math.sin(a)
    return k * (ca * x - sa * y), k * (sa * x + ca * y)


def is_steady(c) -> bool:
    """Tell whether current section c is constant in time (no rotation, no strength swing)."""
    return c.rotation_rate == 0.0 and c.strength_amplitude == 0.0
