"""The runtime counts the time its real-time loop polls toward a deadline apart from the work of a period (the
plant's report: ``polling_time`` beside ``cpu_time`` and the loop thread's ``loop_cpu_time``; the run's summary: "CPU
per period"), and a loop with no
deadline never polls. Real rclpy nodes in this process (this session's ROS_DOMAIN_ID, conftest), no timing asserted
but what holds on any machine: the polled time and the work together never exceed the loop's wall time."""

from __future__ import annotations

import time

import rclpy
from rclpy.context import Context
from sc_interfaces.msg import DriveState
from sc_runtime.cdr import encode_drive_state
from sc_runtime.component import Component
from sc_runtime.executor import HotExecutor
from sc_runtime.qos import LOCKSTEP_QOS

STEPS = 40
LOOKS_PER_STEP = 3  # rounds in which the step waits for something (its callback says "not yet"): the loop polls
WORK = 0.0015  # [s] of the step's own work, busy: most of the 2 ms period (a polling count that took the work in
# with it would pass the wall time)


class Probe(Component):
    """Publishes to itself once (the run's first hot message), then steps: paced at 2 ms in real time, or each time a
    lock-step wait of 1 ms runs out (no deadline)."""

    def __init__(self, context: Context, paced: bool) -> None:
        super().__init__(f"polling_probe_{'paced' if paced else 'lockstep'}", context=context)
        self.reporter.match_timeout = 0.0  # nobody listens for the report here
        self.pub = self.create_hot_publisher(DriveState, "polling_probe", LOCKSTEP_QOS)
        self.create_hot_subscription(DriveState, "polling_probe", self._on_message, LOCKSTEP_QOS)
        self.timer = self.create_paced_timer(0.002, self._step) if paced else None
        self.wait = None if paced else self.create_wait(0.001, lambda: "the next step")
        self.looks = self.steps = 0
        self.work = 0.0  # [s] spent in the steps' work

    def on_start(self) -> None:
        self.pub.publish(encode_drive_state(0, (0.0,) * 10, False, 0))
        if self.timer is not None:
            self.timer.start(time.monotonic())

    def _on_message(self, data: bytes) -> None:
        if self.wait is not None:
            self.wait.arm()

    def on_timeout(self, wait) -> None:
        self._work()
        if not self.finished:
            wait.arm()

    def _step(self, n: int, lateness: float) -> bool:
        if self.looks < LOOKS_PER_STEP * (self.steps + 1):
            self.looks += 1
            return False  # not yet: called again at the next round
        self._work()
        return True

    def _work(self) -> None:
        start = time.monotonic()
        while time.monotonic() - start < WORK:
            pass
        self.work += time.monotonic() - start
        self.steps += 1
        if self.steps == STEPS:
            self.finish("ok")

    def reported(self) -> dict[str, float]:
        message = self.reporter.message
        return dict(zip(message.metric_names, message.metric_values, strict=True))


def _run(paced: bool) -> tuple[Probe, float]:
    context = Context()
    rclpy.init(context=context)
    probe = None
    try:
        probe = Probe(context, paced)
        runtime = HotExecutor([probe], context=context)
        start = time.monotonic()
        runtime.spin(lambda: False)
        wall = time.monotonic() - start
        runtime.shutdown(ack_timeout=0.0)
        return probe, wall
    finally:
        if probe is not None:
            probe.destroy_node()
        rclpy.shutdown(context=context)


def test_a_real_time_loop_reports_its_polling_apart_from_the_work():
    probe, wall = _run(paced=True)
    metrics = probe.reported()
    assert probe.status == "ok" and probe.steps == STEPS
    assert probe.looks == LOOKS_PER_STEP * STEPS  # every step was looked at before it was done
    assert metrics["polling_time"] > 0.0
    assert metrics["polling_time"] + probe.work <= wall  # the work's rounds are not polling
    assert 0.0 < metrics["loop_cpu_time"] <= metrics["cpu_time"]  # the loop's thread: part of the process's CPU


def test_a_loop_without_deadlines_never_polls():
    probe, _ = _run(paced=False)
    metrics = probe.reported()
    assert probe.status == "ok" and probe.steps == STEPS
    assert metrics["polling_time"] == 0.0 and 0.0 < metrics["loop_cpu_time"] <= metrics["cpu_time"]
