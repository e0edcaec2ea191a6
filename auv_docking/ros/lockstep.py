"""
The lockstep gate of the controller: when a step of a lockstep simulation runs (pure).

For step k the plant publishes `nav/twist` (to the controller) and `sim/odom` (to the
USBL simulator) stamped t_k; the USBL simulator answers with the fixes due, then
`sim/usbl_ready` stamped t_k whose frame_id lists them ('left=<stamp ns>;right=...').
DDS orders messages per writer only, so the controller sees these in any interleaving.
The gate steps at t_k:

- as soon as the twist of t_k and a fix of each transponder stamped t_k or later are
  in (the ideal sensor: both fixes every step), without waiting for the marker; no fix
  is stamped later than its step and each side's come in stamp order, so the marker
  can list no other fix;
- else on the marker of t_k, once the twist and the fixes it lists are in (a real USBL
  sends fixes at some steps only, stamped at their ping);
- a marker after its step was run is only recorded; a repeated marker of the last step
  (the plant's watchdog resent the step) asks for the command to be sent again.

The node feeds it the stamps of what it receives and runs the step it returns.
"""

SIDES = ('left', 'right')
RESEND = 'resend'  # on_ready's answer to a repeated marker: publish the last command again


def listed_fixes(fixes) -> str:
    """Return the marker frame_id for fixes [(side, stamp [ns]), ...] ('left=1;right=2')."""
    return ';'.join(f'{side}={t_ns}' for side, t_ns in fixes)


def expected_fixes(listed: str) -> dict:
    """Return {side: stamp [ns]} from a sim/usbl_ready frame_id ('left=1;right=2')."""
    out = {}
    for item in listed.split(';'):
        side, sep, stamp = item.partition('=')
        if sep and side in SIDES and stamp.isdigit():
            out[side] = int(stamp)
    return out


class Lockstep:
    """
    Decide from message stamps [ns] when a lockstep controller step runs.

    on_twist, on_fix and on_ready return the stamp of the step to run now, or None;
    on_ready returns RESEND for a repeated marker of the last step run. The node reports
    each step it ran with ran(t_ns) (it runs none while the controller is not active).
    """

    def __init__(self):
        self.twist_ns = -1  # stamp of the last twist
        self.fix_ns = dict.fromkeys(SIDES, -1)  # latest fix stamp of each side
        self.expected = {}  # {side: stamp} the last marker listed
        self.pending_ns = None  # the marker's step, waiting for its inputs
        self.ready_ns = -1  # stamp of the latest marker taken
        self.last_ns = None  # stamp of the last step run

    def latest_ns(self) -> int:
        """Return the latest input stamp [ns] (0 before any): the lockstep time."""
        return max(self.twist_ns, *self.fix_ns.values(), 0)

    def on_twist(self, t_ns: int):
        """Take a twist stamped t_ns; return the step due, or None."""
        self.twist_ns = t_ns
        return self.due()

    def on_fix(self, side: str, t_ns: int):
        """Take a fix of side ('left' or 'right') stamped t_ns; return the step due, or None."""
        self.fix_ns[side] = max(self.fix_ns[side], t_ns)
        return self.due()

    def on_ready(self, t_ns: int, listed: str):
        """Take the marker of step t_ns listing fixes; return the step due, RESEND or None."""
        if t_ns <= self.step_ns():
            repeat = self.last_ns is not None and t_ns == self.last_ns == self.ready_ns
            self.ready_ns = max(self.ready_ns, t_ns)  # the step ran before its marker
            return RESEND if repeat else None
        self.ready_ns = t_ns
        self.expected = expected_fixes(listed)
        self.pending_ns = t_ns
        return self.due()  # at once, or when the last input of the step comes in

    def ran(self, t_ns: int):
        """Record that the step at t_ns ran."""
        self.last_ns = t_ns

    def horizon_ns(self, period_ns: int) -> int:
        """
        Return the stamp [ns] of the step being computed; input stamps may not pass it.

        The pending marker's, else the one after the last step run (period_ns [ns] on).
        """
        nxt = self.step_ns() + period_ns
        pending = self.pending_ns
        return nxt if pending is None or pending < nxt else pending

    def step_ns(self) -> int:
        """Return the stamp [ns] of the last step run (-1 before the first)."""
        return -1 if self.last_ns is None else self.last_ns

    def inputs_in(self, t_ns: int) -> bool:
        """Tell whether the twist of step t_ns and the fixes the marker listed are in."""
        return self.twist_ns >= t_ns and all(self.fix_ns[s] >= n
                                             for s, n in self.expected.items())

    def due(self):
        """Return the step whose inputs are all in (the marker's, else the twist's), or None."""
        if self.pending_ns is not None and self.inputs_in(self.pending_ns):
            t_ns = self.pending_ns
        elif self.twist_ns > self.step_ns() and min(self.fix_ns.values()) >= self.twist_ns:
            t_ns = self.twist_ns
        else:
            return None
        self.pending_ns = None
        return t_ns
