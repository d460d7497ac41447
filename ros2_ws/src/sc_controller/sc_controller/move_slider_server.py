"""The ~/move_slider action server of position_controller_node: MoveSlider goal handles mapped onto the
controller's goal schedule (sc_controller.goals), which moves the slider sample by sample.

A goal is checked when it comes (refused: its execution aborts at once with the reason) and starts at the
first sample at or after its start_time; its execution waits (an rclpy task, not blocking) for the result the
schedule gives; feedback at a motion's first sample, every FEEDBACK_EVERY samples and its last; a cancel
decelerates the running motion to rest and holds there (its result: cancelled), or ends a waiting goal.
"""

from __future__ import annotations

from collections.abc import Callable

from rclpy.action import ActionServer, CancelResponse
from rclpy.qos import QoSProfile
from rclpy.task import Future
from sc_interfaces.action import MoveSlider
from sc_runtime.messages import to_stamp

from sc_controller.goals import Ended, Goal, GoalSchedule
from sc_controller.motion import MotionResult

FEEDBACK_EVERY = 10  # position samples between two MoveSlider feedbacks (100 Hz of simulated time at 1 kHz)
FEEDBACK_DEPTH = 100  # feedback messages kept for a reader that lags (1 s of them)


class MoveSliderServer:
    """``~/move_slider`` of ``node`` onto ``goals``. ``gains()`` and ``branch_angle()``: the law's in force;
    ``last_position()``: (time [s], slider [m]) of the last sample, or None before the first."""

    def __init__(self, node, goals: GoalSchedule, gains: Callable, branch_angle: Callable[[], float],
                 last_position: Callable[[], tuple[float, float] | None]) -> None:
        self.goals = goals
        self._gains, self._branch_angle, self._last_position = gains, branch_angle, last_position
        self._handles: dict[bytes, tuple] = {}  # goal id -> (goal handle, Future of its MotionResult)
        self._feedback_key: bytes | None = None
        self._samples = 0  # of the motion that has the feedback
        # Feedback at 100 Hz of simulated time: a second of it kept for a reader that lags (rclpy's default, 10, lost
        # samples to a client starved for 60 ms on a busy machine: reliable, but overwritten before acknowledged).
        self.server = ActionServer(node, MoveSlider, "~/move_slider", execute_callback=self._execute,
                                   handle_accepted_callback=self._on_accepted, cancel_callback=self._on_cancel,
                                   feedback_pub_qos_profile=QoSProfile(depth=FEEDBACK_DEPTH))

    def _on_accepted(self, goal_handle) -> None:
        """Check the goal (refused: its execution aborts at once with the reason); it starts at its start time."""
        g = goal_handle.request
        key = bytes(goal_handle.goal_id.uuid)
        now, position = self._last_position() or (None, None)
        self._handles[key] = (goal_handle, Future())
        refusal = self.goals.submit(key, Goal(g.profile, g.target_position, g.duration, g.cycles, g.tolerance,
                                              g.start_time), self._gains(), self._branch_angle(), now, position)
        if refusal is not None:
            self.finish([Ended(key, refusal)])
        goal_handle.execute()

    async def _execute(self, goal_handle):
        """Wait (not blocking: rclpy's task) until the goal ends, and say how."""
        result: MotionResult = await self._handles[bytes(goal_handle.goal_id.uuid)][1]
        self._handles.pop(bytes(goal_handle.goal_id.uuid), None)
        if result.succeeded and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        elif result.succeeded:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return MoveSlider.Result(final_error=result.final_error, rms_tracking_error=result.rms_tracking_error,
                                 max_tracking_error=result.max_tracking_error, peak_current=result.peak_current,
                                 message=result.message)

    def _on_cancel(self, goal_handle) -> CancelResponse:
        """The running motion decelerates to rest and holds there (its result: cancelled); a waiting one ends."""
        last = self._last_position()
        ended = self.goals.cancel(bytes(goal_handle.goal_id.uuid), last[0] if last is not None else 0.0)
        if ended is None:
            return CancelResponse.REJECT
        self.finish(ended)
        return CancelResponse.ACCEPT

    def finish(self, ended: list[Ended]) -> None:
        """The goals' results to their handles (their execution returns them)."""
        for key, result in ended:
            handle = self._handles.get(key)
            if handle is not None and not handle[1].done():
                handle[1].set_result(result)

    def feedback(self, key: bytes, stamp: int, time_s: float, slider: float, desired: float, surface: float,
                 last: bool) -> None:
        """MoveSlider feedback of the sample at ``stamp`` [ns] / ``time_s`` [s] (positions [m], the sliding surface
        [1/s]) at a motion's first sample, every FEEDBACK_EVERY samples and at its ``last`` one."""
        if key != self._feedback_key:
            self._feedback_key, self._samples = key, 0
        handle = self._handles.get(key)
        if handle is not None and (self._samples % FEEDBACK_EVERY == 0 or last):
            motion = self.goals.motion
            handle[0].publish_feedback(MoveSlider.Feedback(
                stamp=to_stamp(stamp), desired_position=desired, position=slider, error=slider - desired,
                sliding_surface=surface, progress=1.0 if last or motion is None else motion.progress(time_s)))
        self._samples += 1
