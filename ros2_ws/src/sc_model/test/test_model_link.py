"""The controller's link (sc_model.link): its draws, its delay line, its watchdog and its checks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sc_model.kernel import pack
from sc_model.link import (
    COMMAND,
    FULL,
    SAMPLE,
    CommandState,
    LinkParams,
    check_link,
    command_due,
    command_in_force,
    delay_line,
    draw,
    is_ideal,
    link_config,
    link_from_mapping,
    outage_table,
    sample_lost,
    send_command,
)

MS = 1_000_000  # [ns]
TICK = MS  # the position loop's 1 kHz
PERIOD = 200_000  # the current loop's 5 kHz [ns]


def _drive(link: LinkParams, commands: dict[int, float], until_ns: int, watchdog: float = 0.05):
    """The drive's end over [0, until_ns): at each tick the command ``commands[tick]`` (if any) is sent, then at each
    period the iq* in force; returns {period stamp: iq*} and the end state."""
    config, outages = pack(link_config(link, watchdog, 2000.0)), outage_table(link)
    line, state = delay_line(link, TICK * 1e-9), pack(CommandState())
    applied = {}
    for stamp in range(0, until_ns, PERIOD):
        if stamp % TICK == 0 and stamp in commands:
            assert send_command(state[0], stamp, commands[stamp], line, config, outages) != FULL
        applied[stamp] = command_in_force(state[0], stamp, line, config)
    return applied, state.view(np.recarray)[0]


def test_draws_are_pure_uniform_and_independent_by_direction():
    stamps = np.arange(20000) * TICK
    samples = np.array([draw(7, SAMPLE, int(s)) for s in stamps])
    commands = np.array([draw(7, COMMAND, int(s)) for s in stamps])
    assert samples.min() >= 0.0 and samples.max() < 1.0
    assert abs(samples.mean() - 0.5) < 0.01 and abs(np.mean(samples < 0.05) - 0.05) < 0.005
    assert abs(np.corrcoef(samples, commands)[0, 1]) < 0.03  # the two directions draw apart
    assert abs(np.corrcoef(samples[:-1], samples[1:])[0, 1]) < 0.03  # no pattern from one stamp to the next
    assert [draw(7, SAMPLE, int(s)) for s in stamps[:50]] == list(samples[:50])  # a pure function
    assert draw(8, SAMPLE, 0) != draw(7, SAMPLE, 0)


def test_the_ideal_link_applies_each_command_at_its_own_period():
    assert is_ideal(LinkParams()) and not is_ideal(LinkParams(latency=0.001))
    applied, _ = _drive(LinkParams(), {0: 1.0, TICK: 2.0}, 2 * TICK)
    assert applied[0] == 1.0 and applied[PERIOD] == 1.0 and applied[TICK] == 2.0


def test_a_latency_applies_the_command_from_the_first_period_at_or_after_its_due_time():
    applied, _ = _drive(LinkParams(latency=0.0005), {0: 1.0, TICK: 2.0}, 3 * TICK)
    assert [applied[s] for s in (0, 200_000, 400_000)] == [0.0, 0.0, 0.0]  # none before the first: zero
    assert applied[600_000] == 1.0  # the first period starting at or after 0.5 ms
    assert applied[TICK + 400_000] == 1.0 and applied[TICK + 600_000] == 2.0


def test_a_newer_command_wins_over_an_older_one_that_comes_due_later():
    link = LinkParams(latency=0.001, jitter=0.003, seed=3)
    config = pack(link_config(link, 0.05, 2000.0))
    dues = {n * TICK: command_due(n * TICK, config) for n in range(40)}
    overtaken = [s for s in dues if any(o > s and dues[o] < dues[s] for o in dues)]
    assert overtaken  # with 3 ms of jitter at 1 kHz, commands overtake one another
    applied, _ = _drive(link, {s: 1.0 + s // TICK for s in dues}, 40 * TICK)
    values = [applied[s] for s in sorted(applied)]
    assert all(b >= a for a, b in zip(values, values[1:], strict=False))  # never back to an older command
    assert not {1.0 + s // TICK for s in overtaken} <= set(values)  # some overtaken one is never applied
    for stamp, iq in applied.items():  # what is in force is the newest command due by then
        due = [n for n, d in dues.items() if d <= stamp]
        assert iq == (1.0 + max(due) // TICK if due else 0.0)


def test_lost_commands_are_never_applied_and_lost_samples_follow_their_probability():
    link = LinkParams(command_loss=0.3, sample_loss=0.2, seed=5)
    config, outages = pack(link_config(link, 0.05, 2000.0)), outage_table(link)
    lost = [n * TICK for n in range(2000) if sample_lost(n * TICK, config, outages)]
    assert abs(len(lost) / 2000 - 0.2) < 0.03
    applied, _ = _drive(link, {n * TICK: float(n) for n in range(200)}, 200 * TICK)
    seen = set(applied.values()) - {0.0}
    kept = {float(n) for n in range(1, 200) if draw(5, COMMAND, n * TICK) >= 0.3}
    assert seen == kept  # (with no latency every kept command is in force for its tick)


def test_an_outage_loses_samples_stamped_in_it_and_commands_due_in_it():
    link = LinkParams(latency=0.002, outage_starts=(0.010,), outage_ends=(0.020,))
    config, outages = pack(link_config(link, 0.05, 2000.0)), outage_table(link)
    assert [sample_lost(n * TICK, config, outages) for n in (9, 10, 19, 20)] == [False, True, True, False]
    applied, _ = _drive(link, {n * TICK: float(n) for n in range(30)}, 30 * TICK)
    in_force = set(applied.values())
    assert 7.0 in in_force and not in_force & {float(n) for n in range(8, 18)}  # due in [10, 20) ms: lost
    assert 18.0 in in_force  # due at 20 ms, after the outage


def test_the_watchdog_counts_from_the_due_time_a_latency_does_not_trip_it_an_outage_does():
    commands = {n * TICK: 3.0 for n in range(200)}
    _, steady = _drive(LinkParams(latency=0.04), commands, 200 * TICK)
    assert not steady.watchdog_latched  # 40 ms late, every ms: never 50 ms without a new command due
    short, _ = _drive(LinkParams(outage_starts=(0.05,), outage_ends=(0.08,)), commands, 200 * TICK)
    assert min(short.values()) == 3.0  # a 30 ms outage: the last command held, no trip
    applied, state = _drive(LinkParams(outage_starts=(0.05,), outage_ends=(0.13,)), commands, 200 * TICK)
    assert state.watchdog_latched
    trip = min(s for s, iq in applied.items() if iq < 3.0) - PERIOD
    assert trip == 49 * TICK + 50 * MS + PERIOD  # the first period more than 50 ms after the last due time
    assert applied[trip] == 3.0 and applied[trip + PERIOD] == pytest.approx(3.0 - 2000.0 * PERIOD * 1e-9)  # the ramp
    assert applied[199 * TICK] == 0.0  # latched: commands are back, iq* stays at zero


@pytest.mark.parametrize(("values", "message"), [
    ({"latency": -0.001}, "link.latency must be a finite number of seconds >= 0"),
    ({"jitter": math.nan}, "link.jitter must be a finite number"),
    ({"sample_loss": 1.5}, "link.sample_loss must be a probability in [0, 1]"),
    ({"command_loss": math.nan}, "link.command_loss must be a probability"),
    ({"outage_starts": (1.0,), "outage_ends": ()}, "must have the same length"),
    ({"outage_starts": (1.0,), "outage_ends": (0.5,)}, "outage 1 ends at 0.5 s, not after it starts"),
    ({"outage_starts": (math.nan,), "outage_ends": (1.0,)}, "outage 1 must be finite times"),
])
def test_a_bad_link_is_refused_naming_the_parameter(values, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        check_link(LinkParams()._replace(**values))


def test_the_link_from_node_parameters():
    link = link_from_mapping({"link.latency": 0.003, "link.outage_starts": [2.5], "link.outage_ends": [2.53],
                              "link.seed": 4, "lambda_e": 10.0})
    assert link == LinkParams(latency=0.003, outage_starts=(2.5,), outage_ends=(2.53,), seed=4)
    check_link(link)
