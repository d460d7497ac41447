#!/usr/bin/env python3
"""The floor of the lock-step exchange: a DriveState -> PwmCommand round trip between two processes.

``pingpong.py echo SECONDS`` answers every DriveState on /bench/state with a PwmCommand on /bench/pwm;
``pingpong.py ping N`` sends N DriveStates, one at a time, and prints the round-trip times as JSON. The
same message types and sizes, QoS, codec and runtime (sc_runtime.HotExecutor) as the system, no computation.
"""

from __future__ import annotations

import json
import sys
import time

from sc_interfaces.msg import DriveState, PwmCommand
from sc_runtime.cdr import encode_drive_state, encode_pwm
from sc_runtime.component import Component
from sc_runtime.process import run_components
from sc_runtime.qos import LOCKSTEP_QOS

WARM_UP = 200


class Echo(Component):
    NODE_NAME = "bench_echo"

    def __init__(self) -> None:
        super().__init__(self.NODE_NAME)
        self.pub = self.create_hot_publisher(PwmCommand, "/bench/pwm", LOCKSTEP_QOS)
        self.create_hot_subscription(DriveState, "/bench/state", self._on_state, LOCKSTEP_QOS)
        self.answer = encode_pwm(0, 0.5, 0.5, 0.5)
        self.deadline = time.monotonic() + float(sys.argv[2])
        self.end_wait = self.create_wait(float(sys.argv[2]), lambda: "the end")

    def on_start(self) -> None:
        self.end_wait.arm()

    def on_timeout(self, wait) -> None:
        self.finish("ok")

    def _on_state(self, data: bytes) -> None:
        self.pub.publish(self.answer)


class Ping(Component):
    NODE_NAME = "bench_ping"

    def __init__(self) -> None:
        super().__init__(self.NODE_NAME)
        self.n = int(sys.argv[2])
        self.pub = self.create_hot_publisher(DriveState, "/bench/state", LOCKSTEP_QOS)
        self.sub = self.create_hot_subscription(PwmCommand, "/bench/pwm", self._on_answer, LOCKSTEP_QOS)
        self.samples: list[float] = []
        self.k = 0
        self.sent = 0.0

    def not_ready(self) -> str | None:
        if self.pub.get_subscription_count() < 1 or self.sub.subscription.get_publisher_count() < 1:
            return "the echo"
        return None

    def on_start(self) -> None:
        self._send()

    def _send(self) -> None:
        data = encode_drive_state(self.k * 200_000, (0.0,) * 10, False, 0)
        self.sent = time.perf_counter()
        self.pub.publish(data)

    def _on_answer(self, data: bytes) -> None:
        if self.k >= WARM_UP:
            self.samples.append(time.perf_counter() - self.sent)
        self.k += 1
        if self.k == self.n + WARM_UP:
            print(json.dumps(self.samples), flush=True)
            self.finish("ok")
        else:
            self._send()


def main(argv: list[str]) -> int:
    return run_components([Echo if argv[1] == "echo" else Ping], argv[:1])


if __name__ == "__main__":
    sys.exit(main(sys.argv))
