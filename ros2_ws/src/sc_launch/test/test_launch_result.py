"""A run's exit code and result line from its reports: a real-time run that did not hold real time is told apart
(exit 4) from one that held (0) or tripped (3); a failure is 1 whatever else happened."""

from __future__ import annotations

import pytest
from sc_launch import RunOptions
from sc_launch.result import BEHIND_LIMIT, MISSED_SHARE_LIMIT, RunResult, summary


def _result(missed: float | None, behind: float = 0.0, trips: list[str] | None = None,
            failures: list[str] | None = None) -> RunResult:
    metrics = {"steps": 10000.0, "simulated_time": 2.0, "wall_time": 2.0, "real_time_factor": 1.0}
    if missed is not None:  # a real-time run
        metrics.update(missed_deadlines=missed, missed_deadlines_in_stalls=missed / 2, final_lateness=behind,
                       achieved_rate=5000.0, commands_late=0.0)
    report = {"status": "ok", "dropped": {}, "faults": trips or [], "metrics": metrics}
    return RunResult(reports={"plant_node": report}, failures=failures or [])


@pytest.mark.parametrize(("result", "code", "verdict"), [
    (_result(None), 0, "ok"),  # lock-step: never judged on time
    (_result(MISSED_SHARE_LIMIT * 10000), 0, "ok"),  # at the limit: held
    (_result(MISSED_SHARE_LIMIT * 10000 + 1), 4, "NOT REAL TIME: 1.0 % of the periods more than a period late"),
    (_result(0.0, BEHIND_LIMIT + 0.01), 4, "NOT REAL TIME: ended 0.060 s behind its clock"),
    (_result(2500.0, trips=["at 0.5 s: over-current"]), 4, "; TRIPPED: plant_node at at 0.5 s: over-current"),
    (_result(0.0, trips=["at 0.5 s: over-current"]), 3, "TRIPPED: plant_node at"),
    (_result(2500.0, failures=["foc_node exited"]), 1, "FAILED: foc_node exited"),
])
def test_the_exit_code_and_the_result_line(tmp_path, result, code, verdict):
    assert result.exit_code == code
    line = summary(RunOptions(out=str(tmp_path), mode="realtime"), result).splitlines()[-1]
    assert line.startswith("  result") and verdict in line, line
