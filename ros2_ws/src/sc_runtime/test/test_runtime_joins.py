"""The current loop's real-time join: the controller link's latency on the drive's clock."""

from sc_runtime.joins import LockstepJoin, RealtimeJoin


def test_the_link_latency_runs_from_a_position_tick_to_the_command_answering_it():
    join = RealtimeJoin(None, 0.0, None)
    assert join.metrics() == {} and join.diagnostic_values() == {}  # no answered tick yet
    join.sample(1_000_000, True, None, ())
    join.sample(1_200_000, False, None, ())  # not a position tick: no command answers it
    join.command(1_000_000)
    join.command(1_200_000)  # (a command of no recorded tick adds nothing)
    assert len(join.link_latencies) == 1 and join.link_latencies[0] >= 0.0
    metrics = join.metrics()
    assert set(metrics) == {"controller_link_p50", "controller_link_p99", "controller_link_max"}
    assert metrics["controller_link_max"] == join.link_latencies[0]
    assert set(join.diagnostic_values()) == {f"controller link latency {q}, last period [us]"
                                             for q in ("p50", "p99", "max")}
    assert join.diagnostic_values() == {}  # (none since: the last period's)
    join.sample(2_000_000, True, None, ())
    join.command(2_000_000)
    recent = join.diagnostic_values()
    assert recent["controller link latency max, last period [us]"] == join.link_latencies[1] * 1e6
    assert join.metrics()["controller_link_max"] == max(join.link_latencies)  # (the run's)


def test_ticks_no_command_answers_are_forgotten():
    join = RealtimeJoin(None, 0.0, None)
    for k in range(20):  # the controller lost: twenty ticks unanswered
        join.sample(k * 1_000_000, True, None, ())
    join.command(25_000_000)  # then a newer command
    assert join._ticks == {} and join.link_latencies == []


def test_lock_step_reports_no_link_latency():
    join = LockstepJoin.__new__(LockstepJoin)
    assert join.metrics() == {}
