"""
Managed (lifecycle) nodes: the transitions as the house wires them, and autoactivate.

rclpy.lifecycle's state machine (unconfigured -> inactive -> active -> ... finalized),
driven over DDS through the node's lifecycle services (`<node>/change_state`,
`<node>/get_state`, as `ros2 lifecycle set` or a lifecycle manager does), or by the
node itself at start when `autoactivate` is true (the default: every workflow of a
plain node goes on unchanged). A subclass implements configure() (read and validate
the parameters, create what it needs; raise ParameterError to refuse), activate(),
deactivate() and release() (cleanup and shutdown: close the transport, drop what
configure made). A refused or failed transition is logged as one line, never raised
out of a service callback; at start with autoactivate it is raised, so the program
exits with that one line (ros/run.py).
"""

import sys

from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

from .events import overrides_count, params_files, start_events
from .paramfiles import check_node_blocks
from .params import parameter_overrides
from ..core.params import ParameterError, shown

OK, FAILED = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE


def raw_publish(pub):
    """
    Return a function that publishes CDR bytes on pub: the publisher's own publish_raw.

    It skips Publisher.publish's type check, context guard and a lifecycle publisher's
    enabled check (docs/design.md, "Publishing bytes"): call it with bytes only and, on
    a lifecycle publisher, only while the node is active (enabled before `active`,
    disabled after, see ManagedNode). A publish wrapped on the instance (ros/tap's,
    which records the message in a --processes bag) is returned instead.
    """
    return pub.__dict__.get('publish') or pub.handle.publish_raw


class ManagedNode(LifecycleNode):
    """A lifecycle node whose transitions call configure/activate/deactivate/release."""

    def __init__(self, name: str, autoactivate_default: bool = True, **kwargs):
        """Create the node unconfigured; the caller then calls start()."""
        super().__init__(name, **kwargs)
        self._cli_args = kwargs.get('cli_args') or []
        self.configured = self.active = False
        self.refused = None  # the ParameterError of the last failed configure
        value = parameter_overrides(self).get('autoactivate', autoactivate_default)
        if not isinstance(value, bool):
            raise ParameterError(f'autoactivate: wrong type (expected true or false, got '
                                 f'{shown(value)})')
        self.autoactivate = value
        self._owned = []  # (destroy function, entity) made by configure, released in order
        self._starting = False

    def destroy_node(self):
        """
        Destroy the node, its lifecycle state machine included, so that it leaves the graph.

        The state machine holds the rcl node and the lifecycle services; it is destroyed
        here, not left to the garbage collector (docs/design.md, "Lifecycle nodes").
        """
        super().destroy_node()
        self._state_machine.destroy_when_not_in_use()

    def own(self, entity, destroy=None):
        """Keep an entity configure made, to destroy it on release; return it."""
        self._owned.append((destroy or self._destroyer(entity), entity))
        return entity

    def _destroyer(self, entity):
        from rclpy.lifecycle import LifecyclePublisher
        from rclpy.publisher import Publisher
        from rclpy.subscription import Subscription
        from rclpy.timer import Timer
        if isinstance(entity, LifecyclePublisher):
            return self.destroy_lifecycle_publisher
        for cls, fn in ((Publisher, self.destroy_publisher),
                        (Subscription, self.destroy_subscription),
                        (Timer, self.destroy_timer)):
            if isinstance(entity, cls):
                return fn
        raise TypeError(f'cannot own a {type(entity).__name__}')

    def disown(self, entity):
        """Destroy one entity own() kept, now."""
        for i, (destroy, e) in enumerate(self._owned):
            if e is entity:
                del self._owned[i]
                destroy(e)
                return

    def release_owned(self):
        """Destroy what own() kept, newest first."""
        while self._owned:
            destroy, entity = self._owned.pop()
            destroy(entity)

    def start(self):
        """
        Check the params files, then with autoactivate configure and activate now.

        A params file with no block for this node is refused here (ParameterError), before
        configure logs the parameter source: the program then exits with one line.
        """
        argv = sys.argv if self._cli_args == [] else []
        check_node_blocks(params_files(self._cli_args, argv), self.get_fully_qualified_name())
        if not self.autoactivate:
            self.get_logger().info('unconfigured: waiting for the lifecycle transitions '
                                   '(configure, activate) on ~/change_state')
            return
        self._starting = True
        try:
            configured = self.trigger_configure()
        finally:
            self._starting = False
        if configured != OK:
            raise self.refused or RuntimeError('configure failed (see the log)')
        if self.trigger_activate() != OK:
            raise RuntimeError('activate failed (see the log)')

    # --- to implement ------------------------------------------------------------------

    def configure(self):
        """Read and validate the parameters, create the node's entities."""

    def activate(self):
        """Start publishing."""

    def deactivate(self):
        """Stop publishing."""

    def release(self):
        """Release what configure made (transport, entities)."""

    # --- the lifecycle callbacks -------------------------------------------------------

    def on_configure(self, state):
        """Unconfigured -> inactive: configure(); a ParameterError refuses (one line)."""
        try:
            self.configure()
        except Exception as e:  # noqa: B902 - rclpy would swallow it without a word
            self.refused = ParameterError(str(e)) if isinstance(e, ValueError) and not \
                isinstance(e, ParameterError) else e
            if not self._starting:  # at start the program exits with it, in one line
                self.get_logger().error(f'configure refused: {e}')
            self.release()
            return FAILED
        self.configured = True
        return super().on_configure(state)

    def on_activate(self, state):
        """Inactive -> active: enable the lifecycle publishers, then activate()."""
        ret = super().on_activate(state)
        self.active = True
        self.activate()
        self.get_logger().info('active')
        return ret

    def on_deactivate(self, state):
        """Active -> inactive: deactivate() while the publishers still work, then quiet."""
        self.deactivate()
        self.active = False
        self.get_logger().info('inactive')
        return super().on_deactivate(state)

    def on_cleanup(self, state):
        """Inactive -> unconfigured: release()."""
        self.release()
        self.configured = False
        self.get_logger().info('cleaned up (unconfigured)')
        return super().on_cleanup(state)

    def on_shutdown(self, state):
        """Any -> finalized: deactivate if active, then release()."""
        if self.active:
            self.deactivate()
            self.active = False
        self.release()
        self.configured = False
        return super().on_shutdown(state)

    def on_error(self, state):
        """Log a failed transition, release, and go back to unconfigured."""
        self.get_logger().error(f'error in transition from {state.label}; released')
        self.active = False
        self.release()
        self.configured = False
        return OK

    # --- logging -----------------------------------------------------------------------

    def announce(self, key_values: dict):
        """Log where the parameters came from and their key values (WARN: no file)."""
        argv = sys.argv if self._cli_args == [] else []
        files = params_files(self._cli_args, argv)
        self.log(start_events(files, overrides_count(self._cli_args, argv), key_values))

    def log(self, events):
        """Hand (level, line) pairs to the node's logger: console and /rosout."""
        logger = self.get_logger()
        for level, line in events:  # one call site per severity (rclpy requires it)
            if level == 'warn':
                logger.warning(line)
            else:
                logger.info(line)
