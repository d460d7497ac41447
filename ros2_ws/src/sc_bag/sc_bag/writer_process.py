"""The recorder's bag writer in a process of its own, fed through a pipe.

The recorder takes every message of a run in the process of the nodes it records (composed: in the
control loop's own thread); building MCAP records and compressing chunks there would cost that loop
~20 us per message. :class:`BagWriterClient` has the interface of :class:`~sc_bag.bag_writer.BagWriter`
but only frames each message into a buffer and hands the buffer to a child process
(``python -m sc_bag.writer_process``), which writes the bag with the ``mcap`` library on another CPU.
(rosbag2 does the same with a writer thread; Python threads would share one interpreter lock.)

Frames on the pipe: kind (1 byte) + payload length (uint32) + payload:
    T  a topic: JSON {name, type, definition, qos}; its index is the order of declaration
    M  messages: repeated (topic index uint16, log time uint64 [ns], size uint32, CDR bytes)
    C  close: the bag is complete
At the end of the pipe (the recorder closed it, or died) the child closes the bag with its index and
exits; a crash of both loses at most the chunk being written, as before.
"""

from __future__ import annotations

import json
import os
import signal
import struct
import subprocess
import sys
from dataclasses import dataclass

from sc_bag.bag_writer import BagWriter

_FRAME = struct.Struct("<cI")
_MESSAGE = struct.Struct("<HQI")
FLUSH_BYTES = 1 << 16  # hand the buffer over once it holds this much (a pipe takes 64 KiB at once)
PIPE_SIZE = 1 << 20  # the pipe's capacity: ~0.7 s of the recorded run, so the loop never waits for the writer


@dataclass
class _Topic:
    index: int
    count: int = 0


class BagWriterClient:
    """The recorder's side: the interface of BagWriter, the work in a child process."""

    def __init__(self, directory: str, compression: str = "zstd", chunk_size: int = 1 << 20,
                 custom_data: dict[str, str] | None = None) -> None:
        self.directory = directory
        self._proc = subprocess.Popen([sys.executable, "-m", "sc_bag.writer_process", str(directory), compression,
                                       str(chunk_size), json.dumps(custom_data or {})], stdin=subprocess.PIPE,
                                      bufsize=0)
        self._fd = self._proc.stdin.fileno()
        _beside(self._proc.pid)
        try:
            import fcntl

            fcntl.fcntl(self._fd, fcntl.F_SETPIPE_SZ, PIPE_SIZE)
        except (ImportError, OSError, AttributeError):
            pass  # the system's default capacity
        self.topics: dict[str, _Topic] = {}
        self._buffer = bytearray()
        self.closed = False

    def add_topic(self, name: str, type_name: str, definition: str, offered_qos_profiles: list[dict]) -> None:
        """Declare a topic (its schema and channel are written by the child)."""
        self.topics[name] = _Topic(len(self.topics))
        self._flush()
        self._send(b"T", json.dumps({"name": name, "type": type_name, "definition": definition,
                                     "qos": offered_qos_profiles}).encode())

    def write(self, topic: str, log_time: int, data: bytes) -> None:
        """Append one serialised message of ``topic``, stamped ``log_time`` [ns]."""
        info = self.topics[topic]
        info.count += 1
        buffer = self._buffer
        buffer += _MESSAGE.pack(info.index, log_time, len(data))
        buffer += data
        if len(buffer) >= FLUSH_BYTES:
            self._flush()

    def close(self, timeout: float = 30.0) -> None:
        """Hand over the rest, tell the child to close the bag and wait (``timeout`` [s] at most) until it has."""
        if self.closed:
            return
        self.closed = True
        try:
            self._flush()
            self._send(b"C", b"")
            self._proc.stdin.close()
        except BrokenPipeError:
            pass
        try:
            code = self._proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            raise RuntimeError(f"the bag writer of {self.directory} did not finish in {timeout:g} s") from None
        if code != 0:
            raise RuntimeError(f"the bag writer of {self.directory} exited with code {code}")

    def _flush(self) -> None:
        if self._buffer:
            self._send(b"M", self._buffer)
            self._buffer = bytearray()

    def _send(self, kind: bytes, payload: bytes | bytearray) -> None:
        data = memoryview(_FRAME.pack(kind, len(payload)) + payload)
        while data:
            data = data[os.write(self._fd, data):]


WRITER_NICENESS = 10  # the bag writer is background work: the control loop and the middleware's threads first


def _beside(pid: int) -> None:
    """The writer yields the CPU to the recorder's process (niceness +10: it has the pipe's 1 MiB of slack);
    a recorder pinned to one CPU (run_system --pin: the control loop's) gets its writer on the others."""
    try:
        os.setpriority(os.PRIO_PROCESS, pid, os.getpriority(os.PRIO_PROCESS, 0) + WRITER_NICENESS)
    except OSError:
        pass
    mine = os.sched_getaffinity(0)
    others = set(range(os.cpu_count() or 1)) - mine
    if len(mine) == 1 and others:
        try:
            os.sched_setaffinity(pid, others)
        except OSError:
            pass  # not allowed here (a cpuset): it shares the recorder's CPU


def _read_exactly(stream, n: int) -> bytes | None:
    data = stream.read(n)
    return data if data is not None and len(data) == n else None


def serve(directory: str, compression: str, chunk_size: int, stream, custom_data: dict[str, str] | None = None) -> int:
    """The child: write what comes on ``stream`` into the bag (``custom_data``: the entries of its metadata's
    custom_data, sc_bag.run_metadata) until it ends; 0 when the recorder closed it."""
    writer = BagWriter(directory, compression, chunk_size, custom_data=custom_data)
    names: list[str] = []
    closed = False
    try:
        while not closed:
            head = _read_exactly(stream, _FRAME.size)
            if head is None:
                break  # the recorder is gone: close what we have
            kind, size = _FRAME.unpack(head)
            payload = _read_exactly(stream, size) if size else b""
            if payload is None:
                break
            if kind == b"T":
                topic = json.loads(payload)
                writer.add_topic(topic["name"], topic["type"], topic["definition"], topic["qos"])
                names.append(topic["name"])
            elif kind == b"M":
                offset, view = 0, memoryview(payload)
                while offset < size:
                    index, log_time, length = _MESSAGE.unpack_from(payload, offset)
                    offset += _MESSAGE.size
                    writer.write(names[index], log_time, view[offset:offset + length].tobytes())
                    offset += length
            elif kind == b"C":
                closed = True
    finally:
        writer.close()
    return 0 if closed else 3


def main(argv: list[str] | None = None) -> int:
    """``python -m sc_bag.writer_process DIRECTORY COMPRESSION CHUNK_SIZE [CUSTOM_DATA_JSON]`` (the recorder
    starts it)."""
    directory, compression, chunk_size, *custom = (sys.argv[1:] if argv is None else argv)
    for signum in (signal.SIGINT, signal.SIGTERM):  # the recorder decides the end (by closing the pipe),
        signal.signal(signum, signal.SIG_IGN)        # not a Ctrl-C that reaches its whole process group
    return serve(directory, compression, int(chunk_size), sys.stdin.buffer, json.loads(custom[0]) if custom else {})


if __name__ == "__main__":
    sys.exit(main())
