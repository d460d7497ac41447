"""A client of a managed node's lifecycle services (what `ros2 lifecycle get/set` calls), for run_system and
launch_scripts/lifecycle.py. Errors are :class:`LifecycleError` with one line for the user."""

from __future__ import annotations

import time

import rclpy
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState

TRANSITIONS = ("configure", "activate", "deactivate", "cleanup", "shutdown")
GOAL = {"configure": "inactive", "activate": "active", "deactivate": "inactive", "cleanup": "unconfigured",
        "shutdown": "finalized"}  # the state each transition reaches


class LifecycleError(Exception):
    """A node that does not answer, or a transition it does not offer or refuses; str() is one line."""


class TransitionRefusedError(LifecycleError):
    """The node ran the transition's callback and it failed."""


class LifecycleClient:
    """The lifecycle services of the node ``node_name`` (fully qualified, e.g. /plant_node), called from ``node``
    (spun by ``executor``, or by rclpy's global one)."""

    def __init__(self, node, node_name: str, executor=None, timeout: float = 1.0) -> None:
        self.node, self.name, self.executor, self.timeout = node, node_name.rstrip("/"), executor, timeout
        self._change = node.create_client(ChangeState, f"{self.name}/change_state")
        self._get = node.create_client(GetState, f"{self.name}/get_state")
        self._available = node.create_client(GetAvailableTransitions, f"{self.name}/get_available_transitions")

    def ready(self) -> bool:
        """The node's services are there (discovered)."""
        return all(c.service_is_ready() for c in (self._change, self._get, self._available))

    def wait(self, timeout: float, alive=lambda: True) -> None:
        """Until the node's services are there (LifecycleError after ``timeout`` [s], or once ``alive()`` is
        false: the process that should host the node has ended)."""
        deadline = time.monotonic() + timeout
        while not self.ready():
            if time.monotonic() > deadline or not alive():
                raise LifecycleError(f"no service {self._change.srv_name}: is {self.name} running (a managed "
                                     "node, in this ROS_DOMAIN_ID)?")
            self._spin(0.01)

    def _spin(self, timeout: float) -> None:
        if self.executor is not None:
            self.executor.spin_once(timeout_sec=timeout)
        else:
            rclpy.spin_once(self.node, timeout_sec=timeout)

    def _call(self, client, request, attempts: int = 3):
        """The answer, or None after ``attempts`` unanswered requests (a server may answer before it has
        matched our response reader: the request is sent again)."""
        for _ in range(attempts):
            future = client.call_async(request)
            deadline = time.monotonic() + self.timeout
            while not future.done() and time.monotonic() < deadline:
                self._spin(0.01)
            if future.done():
                return future.result()
            client.remove_pending_request(future)
        return None

    def state(self) -> str:
        """The node's lifecycle state (unconfigured, inactive, active, finalized)."""
        answer = self._call(self._get, GetState.Request())
        if answer is None:
            raise LifecycleError(f"{self._get.srv_name} did not answer")
        return answer.current_state.label

    def available(self) -> list[str]:
        """The transitions the node offers in its present state."""
        answer = self._call(self._available, GetAvailableTransitions.Request())
        if answer is None:
            raise LifecycleError(f"{self._available.srv_name} did not answer")
        return [t.transition.label for t in answer.available_transitions]

    def change(self, transition: str) -> str:
        """Do ``transition``; return the state reached (LifecycleError when it is not offered,
        TransitionRefusedError when the node's callback failed)."""
        if transition not in TRANSITIONS:
            raise LifecycleError(f"unknown transition {transition!r} (one of {', '.join(TRANSITIONS)})")
        request = ChangeState.Request(transition=Transition(label=transition))
        for _ in range(3):
            answer = self._call(self._change, request, attempts=1)
            if answer is not None:
                break
            state = self.state()  # no answer: the request or only the response was lost? (not sent twice)
            if state == GOAL[transition]:
                return state
        else:
            raise LifecycleError(f"{self._change.srv_name} did not answer")
        if answer.success:
            return GOAL[transition]
        state, offered = self.state(), self.available()
        if transition not in offered:
            raise LifecycleError(f"{self.name}: {transition} is not a transition of state {state} (it offers "
                                 f"{', '.join(offered) or 'none'})")
        raise TransitionRefusedError(f"{self.name}: {transition} refused in state {state} (the node's log "
                                     "says why)")
