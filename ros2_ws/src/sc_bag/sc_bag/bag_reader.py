"""Read a bag (a rosbag2 directory or a bare .mcap file), strictly or up to where a cut-short file ends.

Errors are :class:`BagError` with one line that says what is wrong.

Topics are named as at the root namespace ("/drive/state", sc_bag.topics): the bag of an axis recorded
in a namespace ("/axis1/drive/state") reads the same, its namespace found in the file or given.
"""

from __future__ import annotations

import pathlib
from collections.abc import Iterable, Iterator
from typing import NamedTuple

import yaml
from mcap.reader import NonSeekingReader, SeekingReader
from mcap_ros2.decoder import DecoderFactory

from sc_bag.topics import NAMESPACED, in_namespace


class BagError(Exception):
    """A bag that cannot be read; str() is one line for the user."""


class RawMessage(NamedTuple):
    """One message as stored."""

    topic: str
    type: str  # pkg/msg/Name
    log_time: int  # [ns]
    data: bytes  # CDR


def mcap_path(path: str | pathlib.Path) -> pathlib.Path:
    """The .mcap file of a bag directory (via metadata.yaml) or the path itself if it is one."""
    path = pathlib.Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such file or directory")
    if path.is_file():
        if path.suffix != ".mcap":
            raise BagError(f"{path}: not a bag (neither a rosbag2 directory nor a .mcap file)")
        return path
    meta = _metadata(path)
    if meta is not None:
        info, names = meta
        files = [path / name for name in names]
        if info.get("storage_identifier") != "mcap":
            raise BagError(f"{path}: storage {info.get('storage_identifier')!r} is not mcap")
        if not files or not files[0].is_file():
            raise BagError(f"{path}: metadata.yaml names {files[0].name if files else 'no file'}, which is missing")
        return files[0]
    found = sorted(path.glob("*.mcap"))
    if not found:
        raise BagError(f"{path}: not a bag (no metadata.yaml and no .mcap file)")
    return found[0]


def _metadata(directory: pathlib.Path) -> tuple[dict, list[str]] | None:
    """The rosbag2 information of ``directory``/metadata.yaml and the names of the files it lists; None without
    one; BagError when it is not rosbag2 metadata."""
    meta = directory / "metadata.yaml"
    if not meta.is_file():
        return None
    try:
        info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
        return info, [pathlib.PurePath(p).name for p in info["relative_file_paths"]]
    except (yaml.YAMLError, KeyError, TypeError) as error:
        raise BagError(f"{meta}: not rosbag2 metadata ({type(error).__name__})") from None


def custom_data(path: str | pathlib.Path) -> dict[str, str]:
    """The custom_data of a bag's metadata.yaml (a bag directory, or a .mcap file that the metadata.yaml beside it
    names); {} without a readable one."""
    path = pathlib.Path(path)
    try:
        meta = _metadata(path if path.is_dir() else path.parent)
    except BagError:
        return {}
    if meta is None or (path.is_file() and path.name not in meta[1]):
        return {}
    data = meta[0].get("custom_data")
    return {str(key): str(value) for key, value in data.items()} if isinstance(data, dict) else {}


def axis_namespace(topics: Iterable[str]) -> set[str]:
    """The namespaces of the axes whose topics are among ``topics`` (bag names)."""
    return {topic[:-len(root)] or "/" for topic in topics for root in NAMESPACED if topic.endswith(root)}


class Bag:
    """A bag opened for reading. ``recover``: read a cut-short file up to its last complete record.

    ``namespace``: the axis to read in a bag that holds several (None: the bag's only one).
    """

    def __init__(self, path: str | pathlib.Path, recover: bool = False, namespace: str | None = None) -> None:
        self.path = mcap_path(path)
        self.custom_data = custom_data(path)  # metadata.yaml's: closed_cleanly, the run's own account
        self.recover = recover
        self.truncated = False
        summary = None
        if not recover:
            try:
                with open(self.path, "rb") as stream:
                    summary = SeekingReader(stream).get_summary()
            except Exception as error:  # mcap raises McapError, struct.error, EOFError... on a broken file
                raise BagError(f"{self.path}: the MCAP file is truncated or corrupt ({error}); "
                               "--recover reads it up to its last complete chunk") from None
            if summary is None:
                raise BagError(f"{self.path}: the MCAP file has no summary (cut short?); "
                               "--recover reads it up to its last complete chunk")
        found = axis_namespace(c.topic for c in summary.channels.values()) if summary else self._first_axis()
        if namespace is None:
            if len(found) > 1:
                raise BagError(f"{self.path}: the bag holds the axes {', '.join(sorted(found))}: name one "
                               "(--namespace)")
            namespace = found.pop() if found else "/"
        elif found and namespace not in found:
            raise BagError(f"{self.path}: no axis in namespace {namespace} (the bag holds "
                           f"{', '.join(sorted(found))})")
        self.namespace = "/" + namespace.strip("/") if namespace.strip("/") else "/"
        self._bag_name = {root: in_namespace(root, self.namespace) for root in NAMESPACED}
        self._root_name = {bag: root for root, bag in self._bag_name.items()}

    def _first_axis(self) -> set[str]:
        """The namespace of the first axis topic in a file without a summary (a cut-short one)."""
        with open(self.path, "rb") as stream:
            try:
                for _schema, channel, _message in NonSeekingReader(stream).iter_messages():
                    found = axis_namespace([channel.topic])
                    if found:
                        return found
            except Exception:  # a broken tail: what was read is all there is
                pass
        return set()

    def _reader(self, stream):
        if self.recover:
            return NonSeekingReader(stream, validate_crcs=True)
        return SeekingReader(stream, validate_crcs=True)

    def _iterate(self, topics: Iterable[str] | None) -> Iterator:
        wanted = [self._bag_name.get(t, t) for t in topics] if topics is not None else None
        with open(self.path, "rb") as stream:
            reader = self._reader(stream)
            it = reader.iter_messages(topics=wanted, log_time_order=False)
            try:
                yield from it
            except Exception as error:  # the mcap readers raise several types on a broken tail
                if not self.recover:
                    raise BagError(f"{self.path}: unreadable record ({error})") from None
                self.truncated = True  # a cut-short file: everything before this point was read

    def raw(self, topics: Iterable[str] | None = None) -> Iterator[RawMessage]:
        """Messages in file order (the recorder writes in arrival order)."""
        for schema, channel, message in self._iterate(topics):
            yield RawMessage(self._root_name.get(channel.topic, channel.topic), schema.name if schema else "",
                             message.log_time, message.data)

    def decoded(self, topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, object]]:
        """(topic, log_time [ns], decoded message) in file order.

        Messages by the mcap_ros2 decoder from their schema, except an action's (``pkg/action/Name_FeedbackMessage``,
        whose name that decoder refuses): those by rclpy, as the generated class."""
        decoders: dict[int, object] = {}
        for schema, channel, message in self._iterate(topics):
            decode = decoders.get(channel.schema_id)
            if decode is None:
                decode = decoders[channel.schema_id] = _decoder(schema)
            yield self._root_name.get(channel.topic, channel.topic), message.log_time, decode(message.data)

    def topic_counts(self) -> dict[str, int]:
        """Messages per topic, counted by reading the file."""
        counts: dict[str, int] = {}
        for msg in self.raw():
            counts[msg.topic] = counts.get(msg.topic, 0) + 1
        return counts


def _decoder(schema):
    """A function CDR bytes -> message for ``schema``."""
    if schema is not None and "/action/" in schema.name:
        from rclpy.serialization import deserialize_message

        from sc_bag.topics import message_class

        kind = message_class(schema.name)
        return lambda data: deserialize_message(bytes(data), kind)
    decoder = DecoderFactory().decoder_for("cdr", schema)
    if decoder is None:
        raise BagError(f"no decoder for the schema {schema.name if schema else '(none)'}")
    return decoder
