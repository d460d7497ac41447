"""A node's scripted parameter changes (its ``scheduled_parameters``: a JSON list of [time [s], {name: value}], from
run_system --events, sc_system.events): each applied, as the node's own parameter change, at the first sample whose
stamp is at or after its time."""

from __future__ import annotations

import json


class ScheduledParameters:
    """The changes still to come, in time order; :meth:`apply_due` at each sample."""

    def __init__(self, node, text: str) -> None:
        self.node = node
        try:
            entries = json.loads(text) if text else []
            self.pending = sorted(((round(float(time) * 1e9), dict(changes)) for time, changes in entries),
                                  key=lambda entry: entry[0])
        except (ValueError, TypeError) as error:
            raise ValueError(f"scheduled_parameters is not a JSON list of [time, {{name: value}}]: {error}") from None
        self.applied = 0  # changes applied this run

    def due(self, stamp_ns: int) -> bool:
        """Whether a change is due at the sample stamped ``stamp_ns`` [ns]."""
        return bool(self.pending) and self.pending[0][0] <= stamp_ns

    def apply_due(self, stamp_ns: int) -> None:
        """Apply every change due at the sample stamped ``stamp_ns`` [ns] (refused ones are logged, as a refused
        ``ros2 param set`` is answered)."""
        while self.pending and self.pending[0][0] <= stamp_ns:
            _, changes = self.pending.pop(0)
            from rclpy.parameter import Parameter

            results = self.node.set_parameters([Parameter(name, value=value) for name, value in changes.items()])
            refused = [r.reason for r in results if not r.successful]
            if refused:
                self.node.get_logger().error(f"scheduled change {changes} refused: {'; '.join(refused)}")
            else:
                self.applied += 1
