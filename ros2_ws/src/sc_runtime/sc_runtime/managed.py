"""Managed components: the ROS 2 node life cycle (rclpy.lifecycle) on a component, as ros2_control's hardware.

    unconfigured --configure--> inactive --activate--> active --deactivate--> inactive
    inactive --cleanup--> unconfigured;  any primary state --shutdown--> finalized

The node answers the standard lifecycle services (~/change_state, ~/get_state, ~/get_available_states,
~/get_available_transitions; `ros2 lifecycle set`, here launch_scripts/lifecycle.py), served by the
runtime with the node's other services. What each state means is the node's (:meth:`configure`,
:meth:`activate`, :meth:`deactivate`, :meth:`cleanup`); shutdown ends its run, which reports as any
other. With the read-only parameter ``autostart`` (true in the shipped parameter files) the node
configures and activates itself when created, so that a node started by hand runs as an unmanaged one
would; run_system starts the drive with ``autostart: false`` and drives the transitions itself.
"""

from __future__ import annotations

from rclpy.lifecycle import LifecycleNodeMixin, LifecycleState, TransitionCallbackReturn

from sc_runtime.component import Component
from sc_runtime.diagnostics import WARN

SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE


class ManagedComponent(LifecycleNodeMixin, Component):
    """A :class:`~sc_runtime.component.Component` with the managed-node state machine."""

    def __init__(self, node_name: str, **kwargs) -> None:
        Component.__init__(self, node_name, **kwargs)
        LifecycleNodeMixin.__init__(self, enable_communication_interface=True)
        self.transitions = 0  # transitions done (for /diagnostics)

    @property
    def lifecycle_state(self) -> str:
        """unconfigured, inactive, active, finalized (or a transition state while one runs)."""
        return self._state_machine.current_state[1]

    def autostart(self) -> None:
        """configure, then activate: what ``autostart: true`` does at the end of the node's construction."""
        self.trigger_configure()
        self.trigger_activate()

    # -- what the states mean (the node's) ------------------------------------------------------
    def configure(self) -> str | None:
        """unconfigured -> inactive; None, or why the node cannot be configured."""
        return None

    def activate(self) -> str | None:
        """inactive -> active; None, or why not."""
        return None

    def deactivate(self) -> None:
        """active -> inactive: the safe state."""

    def cleanup(self) -> None:
        """inactive -> unconfigured: forget the run (the next activation starts a new one)."""

    # -- rclpy's transition callbacks -----------------------------------------------------------
    def _transition(self, name: str, hook) -> TransitionCallbackReturn:
        if self.finished:
            self.get_logger().warning(f"{name}: the node's run is over")
            return FAILURE
        refused = hook()
        if refused:
            self.get_logger().error(f"{name} refused: {refused}")
            return FAILURE
        self.transitions += 1
        self.get_logger().info(f"{name}: done")
        self.diagnostics.publish()
        return SUCCESS

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:  # noqa: ARG002
        return self._transition("configure", self.configure)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:  # noqa: ARG002
        return self._transition("activate", self.activate)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:  # noqa: ARG002
        return self._transition("deactivate", self.deactivate)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:  # noqa: ARG002
        return self._transition("cleanup", self.cleanup)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:  # noqa: ARG002
        """Any state -> finalized: the run ends here (its report goes out) and the process exits with the rest."""
        if not self.finished:
            self.get_logger().info("shutdown: the run ends")
            self.on_stop()  # as a stop signal would end it
        return SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:  # noqa: ARG002
        self.get_logger().error("a transition raised: back to unconfigured")
        return SUCCESS

    # -- /diagnostics ---------------------------------------------------------------------------
    def diagnostic_state(self) -> tuple[bytes, str]:
        level, message = super().diagnostic_state()
        if not self.finished and self.lifecycle_state != "active" and level < WARN:
            return WARN, f"{self.lifecycle_state} (lifecycle): {message}"
        return level, message

    def lifecycle_values(self) -> dict[str, object]:
        return {"lifecycle state": self.lifecycle_state, "lifecycle transitions": self.transitions}
