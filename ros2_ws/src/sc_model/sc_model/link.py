"""The controller's link: what the network between the drive and the position controller does to the loop.

One block of the closed loop (sc_system.loop), no ROS. The position controller samples the drive's joints at
the position ticks t_k and answers each sample with a current command; the link between them is

    latency      L [s]: the command answering the sample stamped t_k is due at the drive at
                 d_k = t_k + L + j_k, applied from the first current-loop period that starts at or after d_k
    jitter       J [s]: j_k uniform in [0, J), seeded
    sample_loss  the probability that the sample t_k never reaches the controller (seeded): it gets no answer and
                 moves none of the controller's state
    command_loss the probability that the command answering t_k never reaches the drive (seeded)
    outages      intervals [start, end) of simulated time in which both directions are lost: a sample stamped in
                 one, and a command due in one
    seed         the draws' seed

Until the first command is due the drive applies none (iq* = 0); it holds the last command it applied until a
newer one is due; a newer command always wins over an older one that comes due later (the older is never
applied). Each draw is a pure function of (seed, direction, stamp) (:func:`draw`), so in lock-step both ends
know what the link loses and nobody waits for a lost message. The delay line lives at the drive's end
(:func:`send_command` into it, :func:`command_in_force` out of it; foc_node and the loop's period call them).

The drive's communication-loss watchdog (:func:`command_in_force`, as CiA 402 has it) counts from the time the
command in force came due: a steady latency does not trip it, an outage longer than ``command_watchdog`` does.
Tripped, iq* ramps to zero at ``ramp_rate`` and stays there (latched) until a reset.

Defaults (latency 0, no jitter, no loss, no outage) are the ideal link: every command applies at the period of
its sample, as with no link at all, bit for bit.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from sc_model.kernel import kernel, pack
from sc_model.link_params import PREFIX, LinkParams, check_link, is_ideal, link_from_mapping, link_specs_table  # noqa: F401

SAMPLE, COMMAND, JITTER = 1, 2, 3  # the draws' directions
_MASK = 0xFFFFFFFF
_MIX = 0x45D9F3B  # (< 2**27: every product of the hash fits in 63 bits, Python and compiled alike)
NO_STAMP = -1
SENT, LOST, FULL = 1, 0, -1  # what became of a command sent into the link (send_command)


class LinkConfig(NamedTuple):
    """The link as the compiled blocks take it (packed), with the drive's communication-loss watchdog."""

    latency_ns: int
    jitter_ns: int
    sample_loss: float
    command_loss: float
    seed: int
    ideal: bool  # no latency, jitter, loss or outage: a command applies at its sample's period
    watchdog_ns: int  # the drive's command_watchdog [ns]
    ramp_rate: float  # iq* to zero after a trip [A/s]
    compensation_ns: int  # the controller's latency compensation horizon [ns], 0 = none (sc_controller.laws.predictor)


class CommandState(NamedTuple):
    """The drive's end of the link between two periods (foc_node's; sc_system.loop.LoopState has the same fields)."""

    command_iq: float = 0.0  # the command in force [A]
    command_stamp: int = NO_STAMP  # the stamp of the sample it answers [ns]
    command_due: int = NO_STAMP  # when it came due [ns]
    watchdog_latched: bool = False
    applied_iq: float = 0.0  # iq* applied: the command, or its ramp to zero once latched [A]
    applied_time: int = NO_STAMP  # the period it was applied at [ns]


def _ns(value: float) -> int:
    return round(value * 1e9)


def link_config(link: LinkParams, command_watchdog: float, ramp_rate: float, compensation: float = 0.0) -> LinkConfig:
    """The compiled blocks' form of ``link`` with the drive's watchdog (``command_watchdog`` [s], ``ramp_rate``
    [A/s]) and the controller's latency compensation horizon (``compensation`` [s], 0 = none)."""
    return LinkConfig(_ns(link.latency), _ns(link.jitter), float(link.sample_loss), float(link.command_loss),
                      int(link.seed), is_ideal(link), _ns(command_watchdog), float(ramp_rate), _ns(compensation))


def compensation_horizon(link: LinkParams, compensate: bool, scale: float) -> float:
    """The latency-aware law's horizon [s]: the link's known latency (latency + jitter / 2) times ``scale``, or 0."""
    return scale * (link.latency + 0.5 * link.jitter) if compensate else 0.0


def outage_table(link: LinkParams, rows: int = 0) -> np.ndarray:
    """The outages as [start, end) rows in ns (int64), padded to ``rows`` with empty intervals."""
    table = np.zeros((max(len(link.outage_starts), rows, 1), 2), dtype=np.int64)
    for i, (start, end) in enumerate(zip(link.outage_starts, link.outage_ends, strict=True)):
        table[i] = _ns(start), _ns(end)
    return table


def delay_line(link: LinkParams, position_period: float) -> np.ndarray:
    """An empty delay line for commands answering samples ``position_period`` [s] apart: row 0 holds (first, count),
    each further row (stamp [ns], due [ns], iq* [A]) of a command not yet applied, in the order sent."""
    rows = int(math.ceil((link.latency + link.jitter) / position_period)) + 4
    return np.zeros((rows + 1, 3))


@kernel
def _hash(x: int) -> int:
    """A 32-bit integer hash (x < 2**32; the product < 2**59 fits int64, so Python and compiled agree)."""
    x = ((x >> 16) ^ x) & _MASK
    x = (x * _MIX) & _MASK
    x = ((x >> 16) ^ x) & _MASK
    x = (x * _MIX) & _MASK
    return ((x >> 16) ^ x) & _MASK


@kernel
def draw(seed: int, direction: int, stamp_ns: int) -> float:
    """A number uniform in [0, 1), a pure function of (``seed``, ``direction``, ``stamp_ns``)."""
    h = _hash(seed & _MASK)
    h = _hash(h ^ ((seed >> 32) & _MASK))
    h = _hash(h ^ direction)
    h = _hash(h ^ (stamp_ns & _MASK))
    h = _hash(h ^ ((stamp_ns >> 32) & _MASK))
    return h / 4294967296.0


@kernel
def _in_outage(stamp_ns: int, outages) -> bool:
    for i in range(outages.shape[0]):
        if outages[i, 0] <= stamp_ns < outages[i, 1]:
            return True
    return False


@kernel
def sample_lost(stamp_ns: int, link, outages) -> bool:
    """True when the link loses the sample stamped ``stamp_ns`` (``link``: packed LinkConfig; ``outages``:
    :func:`outage_table`)."""
    c = link[0]
    if c.ideal:
        return False
    return _in_outage(stamp_ns, outages) or draw(c.seed, SAMPLE, stamp_ns) < c.sample_loss


@kernel
def command_due(stamp_ns: int, link) -> int:
    """When the command answering the sample stamped ``stamp_ns`` comes due at the drive [ns]."""
    c = link[0]
    return stamp_ns + c.latency_ns + int(math.floor(draw(c.seed, JITTER, stamp_ns) * c.jitter_ns))


@kernel
def send_command(r, stamp_ns: int, iq_ref: float, line, link, outages) -> int:
    """The command ``iq_ref`` [A] answering the sample ``stamp_ns`` into the link: into the drive's delay ``line``
    unless lost (ideal: in force at once, in ``r``, a CommandState record). SENT, LOST, or FULL when the line has no
    room (the caller grows it and sends again)."""
    c = link[0]
    if c.ideal:
        r.command_iq, r.command_stamp, r.command_due = iq_ref, stamp_ns, stamp_ns
        return SENT
    due = command_due(stamp_ns, link)
    if _in_outage(due, outages) or draw(c.seed, COMMAND, stamp_ns) < c.command_loss:
        return LOST  # never applied
    first, count = int(line[0, 0]), int(line[0, 1])
    rows = line.shape[0] - 1
    if count == rows:
        return FULL
    row = 1 + (first + count) % rows
    line[row, 0], line[row, 1], line[row, 2] = stamp_ns, due, iq_ref
    line[0, 1] = count + 1
    return SENT


@kernel
def command_in_force(r, now_ns: int, line, link) -> float:
    """The drive's iq* [A] for the period starting at ``now_ns``: the newest command of the delay ``line`` due by
    then takes force (the older ones in the line are dropped), and the communication-loss watchdog runs: once the
    command in force is more than ``watchdog_ns`` past its due time, a latched trip, and from there iq* ramps to
    zero.
    Updates ``r`` (a CommandState record)."""
    c = link[0]
    if not c.ideal:
        first, count = int(line[0, 0]), int(line[0, 1])
        rows = line.shape[0] - 1
        newest = -1
        for i in range(count):
            row = 1 + (first + i) % rows
            if line[row, 0] + c.latency_ns > now_ns:
                break  # neither this command nor a newer one can be due yet
            if line[row, 1] <= now_ns:
                newest = i
        if newest >= 0:
            row = 1 + (first + newest) % rows
            r.command_stamp, r.command_due, r.command_iq = int(line[row, 0]), int(line[row, 1]), line[row, 2]
            line[0, 0] = (first + newest + 1) % rows
            line[0, 1] = count - newest - 1
    if r.command_due != NO_STAMP and not r.watchdog_latched and now_ns - r.command_due > c.watchdog_ns:
        r.watchdog_latched = True  # the trip: this period still the command in force, the ramp from here
        r.applied_iq = r.command_iq
    elif r.watchdog_latched:
        dt = (now_ns - r.applied_time) * 1e-9 if r.applied_time != NO_STAMP else 0.0
        r.applied_iq = math.copysign(max(abs(r.applied_iq) - c.ramp_rate * max(dt, 0.0), 0.0), r.applied_iq)
    else:
        r.applied_iq = r.command_iq
    r.applied_time = now_ns
    return r.applied_iq


@kernel
def drive_send(state, stamp_ns: int, iq_ref: float, line, link, outages) -> int:
    """:func:`send_command` for the drive's packed CommandState ``state`` (foc_node's)."""
    return send_command(state[0], stamp_ns, iq_ref, line, link, outages)


@kernel
def drive_command(state, now_ns: int, line, link) -> float:
    """:func:`command_in_force` for the drive's packed CommandState ``state`` (foc_node's) [A]."""
    return command_in_force(state[0], now_ns, line, link)


def grown(line: np.ndarray) -> np.ndarray:
    """``line`` (or any ring of this layout: row 0 (first, count), then one row per entry) with twice its rows, its
    entries kept in order (a ring that was full)."""
    first, count = int(line[0, 0]), int(line[0, 1])
    rows = line.shape[0] - 1
    out = np.zeros((2 * rows + 1, line.shape[1]))
    out[1:count + 1] = [line[1 + (first + i) % rows] for i in range(count)]
    out[0, 1] = count
    return out


def load_blocks() -> None:
    """Load (compile, the first time) the drive's and the controller's compiled blocks of the link, ideal and lossy,
    so that none loads at a run's first sample (the nodes call this at start, make setup once)."""
    for link in (LinkParams(), LinkParams(latency=0.001, command_loss=0.5, sample_loss=0.5)):
        packed, state, outages = pack(link_config(link, 1.0, 1.0)), pack(CommandState()), outage_table(link)
        line = delay_line(link, 1e-3)
        drive_send(state, 0, 0.0, line, packed, outages)
        drive_command(state, 0, line, packed)
        sample_lost(0, packed, outages)
