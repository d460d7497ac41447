"""Accept a hot topic's messages only from the writer of the node that should send them.

In lock-step a command is recognised by its stamp, and any publisher on the topic can copy a
stamp. The middleware knows which writer sent each sample (its GID, in rmw_message_info_t), but
rclpy's take does not return it, so :class:`GidTaker` calls rcl's ``rcl_take_serialized_message``
through ctypes on the rclpy subscription's own handle and returns the bytes with the writer's
GID. :class:`WriterFilter` matches that GID against the writers the ROS graph lists for the
expected node name (ROS node names are not authenticated: this stops a wrong or broken
publisher, not an attacker who names its node like the real one; that needs SROS2).

A command sent before the filtering node was created belongs to an earlier run: a restarted plant
matches the FOC's writer and gets its transient-local history, the previous run's duties, whose stamps
a new run repeats. The writer's source timestamp (wall clock, in the same rmw_message_info_t) tells
them apart: ``source timestamp < WriterFilter.not_before`` (the clocks of two hosts must agree to better than a node's
start-up, about a second).
"""

from __future__ import annotations

import ctypes
import time

RCL_RET_OK = 0
RCL_RET_SUBSCRIPTION_TAKE_FAILED = 401
GID_SIZE = 16  # RMW_GID_STORAGE_SIZE of rmw (Jazzy)


class _Allocator(ctypes.Structure):
    _fields_ = [("allocate", ctypes.c_void_p), ("deallocate", ctypes.c_void_p), ("reallocate", ctypes.c_void_p),
                ("zero_allocate", ctypes.c_void_p), ("state", ctypes.c_void_p)]


class _Uint8Array(ctypes.Structure):  # rcutils_uint8_array_t = rcl_serialized_message_t
    _fields_ = [("buffer", ctypes.c_void_p), ("buffer_length", ctypes.c_size_t),
                ("buffer_capacity", ctypes.c_size_t), ("allocator", _Allocator)]


class _Gid(ctypes.Structure):  # rmw_gid_t
    _fields_ = [("implementation_identifier", ctypes.c_char_p), ("data", ctypes.c_uint8 * GID_SIZE)]


class _MessageInfo(ctypes.Structure):  # rmw_message_info_t
    _fields_ = [("source_timestamp", ctypes.c_int64), ("received_timestamp", ctypes.c_int64),
                ("publication_sequence_number", ctypes.c_uint64), ("reception_sequence_number", ctypes.c_uint64),
                ("publisher_gid", _Gid), ("from_intra_process", ctypes.c_bool)]


def _load(name: str) -> ctypes.CDLL:
    """The shared library rclpy has already loaded (found in this process's memory map), else by name."""
    try:
        with open("/proc/self/maps") as maps:
            for line in maps:
                path = line.split()[-1]
                if path.endswith("/" + name):
                    return ctypes.CDLL(path)
    except OSError:
        pass
    return ctypes.CDLL(name)


_rcl = _load("librcl.so")
_rcutils = _load("librcutils.so")
_rcutils.rcutils_get_default_allocator.restype = _Allocator
_rcutils.rcutils_uint8_array_init.argtypes = [ctypes.POINTER(_Uint8Array), ctypes.c_size_t,
                                              ctypes.POINTER(_Allocator)]
_rcutils.rcutils_uint8_array_fini.argtypes = [ctypes.POINTER(_Uint8Array)]
_rcl.rcl_publisher_get_rmw_handle.argtypes = [ctypes.c_void_p]
_rcl.rcl_publisher_get_rmw_handle.restype = ctypes.c_void_p
_gid_for_publisher = None  # rmw_get_gid_for_publisher of the middleware in use, found at the first call


def _rmw_gid_for_publisher():
    """The middleware's ``rmw_get_gid_for_publisher``, from the rmw implementation rclpy uses (loaded by then)."""
    global _gid_for_publisher
    if _gid_for_publisher is None:
        import rclpy

        function = _load(f"lib{rclpy.get_rmw_implementation_identifier()}.so").rmw_get_gid_for_publisher
        function.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        function.restype = ctypes.c_int32
        _gid_for_publisher = function
    return _gid_for_publisher


_take = _rcl.rcl_take_serialized_message
_take.argtypes = [ctypes.c_void_p, ctypes.POINTER(_Uint8Array), ctypes.POINTER(_MessageInfo), ctypes.c_void_p]
_take.restype = ctypes.c_int32


def publisher_gid(publisher) -> bytes:
    """The middleware's GID of an rclpy publisher's writer (what a reader's take reports as the sender's)."""
    gid = _Gid()
    with publisher.handle:
        rmw_publisher = _rcl.rcl_publisher_get_rmw_handle(publisher.handle.pointer)
        if not rmw_publisher or _rmw_gid_for_publisher()(rmw_publisher, ctypes.byref(gid)) != RCL_RET_OK:
            raise RuntimeError(f"no GID for the publisher of {publisher.topic_name}")
    return bytes(gid.data)


class GidTaker:
    """Takes serialised messages of an rclpy subscription together with the sending writer's GID."""

    def __init__(self, subscription, capacity: int = 512) -> None:
        self._subscription = subscription
        self._allocator = _rcutils.rcutils_get_default_allocator()
        self._buffer = _Uint8Array()
        if _rcutils.rcutils_uint8_array_init(ctypes.byref(self._buffer), capacity, ctypes.byref(self._allocator)):
            raise MemoryError("rcutils_uint8_array_init failed")
        self._info = _MessageInfo()
        self._buffer_ref = ctypes.byref(self._buffer)
        self._info_ref = ctypes.byref(self._info)
        self._gid_address = ctypes.addressof(self._info) + _MessageInfo.publisher_gid.offset + _Gid.data.offset
        # The rcl subscription's address, read once (the take runs many thousand times a second): the
        # subscription lives as long as its node, which the runtime destroys only after its last take.
        with subscription.handle:
            self._subscription_pointer = ctypes.c_void_p(subscription.handle.pointer)

    def take(self) -> tuple[bytes, bytes, int] | None:
        """(CDR bytes, writer GID, source timestamp [ns, wall clock]) of the next message, or None."""
        ret = _take(self._subscription_pointer, self._buffer_ref, self._info_ref, None)
        if ret == RCL_RET_SUBSCRIPTION_TAKE_FAILED:
            return None
        if ret != RCL_RET_OK:
            raise RuntimeError(f"rcl_take_serialized_message on {self._subscription.topic_name} returned {ret}")
        buffer = self._buffer
        return (ctypes.string_at(buffer.buffer, buffer.buffer_length), ctypes.string_at(self._gid_address, GID_SIZE),
                self._info.source_timestamp)

    def close(self) -> None:
        """Free the take buffer."""
        if self._buffer_ref is not None:
            _rcutils.rcutils_uint8_array_fini(self._buffer_ref)
            self._buffer_ref = None

    def __del__(self) -> None:
        self.close()


UNKNOWN_NODE_NAME = "_NODE_NAME_UNKNOWN_"  # what the graph lists before a participant's node names arrive


class WriterFilter:
    """Accepts the writers on ``topic`` that belong to node ``node_name``, by their GID in the ROS graph.

    A writer's node name reaches the graph by discovery, which may lag the writer's first sample:
    :meth:`accepts` then answers None (not known yet) and the runtime holds the message and asks
    again (the graph is updated by the middleware's own thread) for up to ``attribution_timeout``
    seconds before dropping it. A writer the graph attributes to another node is remembered as
    foreign and rejected without a look-up.
    """

    def __init__(self, node, topic: str, node_name: str, counts, attribution_timeout: float = 0.5) -> None:
        self._node = node
        self.topic = topic
        # The expected node: absolute (/axis1/foc_node), or relative to this node's namespace (foc_node).
        namespace, _, name = (node_name if node_name.startswith("/") else
                              f"{node.get_namespace().rstrip('/')}/{node_name}").rpartition("/")
        self.node_name, self.node_namespace = name, namespace or "/"
        self._counts = counts  # reports.Counts: where a rejected message is counted
        self._reason = f"from a writer that is not {self.node_name}'s"
        self.attribution_timeout = attribution_timeout
        self._trusted: set[bytes] = set()
        self._foreign: set[bytes] = set()
        self.not_before = time.time_ns()  # [ns, wall clock]: what was sent earlier is of an earlier run

    def drop_stale(self) -> None:
        """Count a message sent before ``not_before`` (this node's start): an earlier run's, dropped."""
        self._counts.drop(self.topic, "sent before this node started (an earlier run's)")

    def _writers(self) -> dict[bytes, tuple[str, str]]:
        """GID -> (namespace, name) of the writer's node, as the ROS graph lists it."""
        return {bytes(info.endpoint_gid[:GID_SIZE]): (info.node_namespace, info.node_name)
                for info in self._node.get_publishers_info_by_topic(self._node.resolve_topic_name(self.topic))}

    def _expected(self, node: tuple[str, str] | None) -> bool:
        return node == (self.node_namespace, self.node_name)

    def accepts_node(self, node: tuple[str, str]) -> bool:
        """True if a writer of the node (namespace, name) is accepted: a writer of this process, known by its node."""
        return self._expected(node)

    def accepts(self, gid: bytes) -> bool | None:
        """True if ``gid`` is a writer of the expected node, False if of another, None if not attributed yet."""
        if gid in self._trusted:
            return True
        if gid in self._foreign:
            return False
        node = self._writers().get(gid)
        if self._expected(node):
            self._trusted.add(gid)
            return True
        if node is not None and not node[1].startswith(UNKNOWN_NODE_NAME):
            self._foreign.add(gid)
            return False
        return None

    def reject(self) -> None:
        """Count a message of a writer that was not accepted as dropped."""
        self._counts.drop(self.topic, self._reason)

    def known_writer(self) -> bool:
        """True when the graph lists a writer of the expected node on the topic (then remembered)."""
        for gid, node in self._writers().items():
            if self._expected(node):
                self._trusted.add(gid)
        return bool(self._trusted)
