"""An MCAP writer that writes what rosbag2's own MCAP storage writes, so every ROS 2 tool reads it.

rosbag2 (``ros2 bag record -s mcap``), rosbags and Foxglove agree on these conventions, and a
file that differs from them opens in one reader and not in another:

- the header's profile is ``ros2``; each schema is named ``package/msg/Type`` (encoding
  ``ros2msg``: the type's fields, then each type it uses after a ``MSG: package/Type`` line);
- each channel has message encoding ``cdr`` and the metadata ``offered_qos_profiles`` (the
  publisher's QoS as YAML, rosbag2 metadata version 9) and ``topic_type_hash`` (the type's
  ``RIHS01_`` hash, :mod:`navguard.report.ros_type_hash`);
- a metadata record ``rosbag2`` holds ``serialized_metadata``, the bag's ``metadata.yaml``
  (topics with their types, QoS and message counts, start time and duration).

YAML is written in its JSON form (JSON is YAML 1.2), so no YAML library is needed. Messages
are plain dicts, encoded to CDR by ``mcap-ros2-support``'s encoder for each schema.
"""

from __future__ import annotations

import json
from typing import IO, Any

from navguard.errors import ConfigError
from navguard.report.ros_msgdefs import msgdef
from navguard.report.ros_type_hash import type_hash
from navguard.robots.ros_conventions import offered_qos

METADATA_VERSION = 9
"""rosbag2's metadata version these files follow (Jazzy and Kilted write 9)."""
ROS_DISTRO = "kilted"


def ros2_type(datatype: str) -> str:
    """``sensor_msgs/msg/LaserScan`` for ``sensor_msgs/LaserScan`` (either spelling in)."""
    parts = datatype.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return datatype
    if len(parts) != 2:
        raise ValueError(f"not a ROS message type: {datatype!r}")
    return f"{parts[0]}/msg/{parts[1]}"


class Rosbag2McapWriter:
    """Write ROS 2 messages (dicts) to an open binary file as rosbag2 does; :meth:`finish` once."""

    def __init__(self, fh: IO[bytes], *, library: str = "navguard") -> None:
        try:
            from mcap.writer import CompressionType, Writer
            from mcap_ros2._dynamic import serialize_dynamic  # the encoder mcap_ros2.writer itself uses
        except ImportError as exc:
            raise ConfigError("export --mcap needs mcap and mcap-ros2-support: pip install 'navguard[mcap]'") from exc
        self._serialize = serialize_dynamic
        self._writer = Writer(fh, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library=library)
        self._schemas: dict[str, tuple[int, Any]] = {}
        self._channels: dict[str, tuple[int, str]] = {}
        self.counts: dict[str, int] = {}
        """messages written per topic."""
        self._first: int | None = None
        self._last: int | None = None

    def _schema(self, datatype: str) -> tuple[int, Any]:
        name = ros2_type(datatype)
        if name not in self._schemas:
            text = msgdef(datatype)
            sid = self._writer.register_schema(name, "ros2msg", text.encode())
            self._schemas[name] = (sid, self._serialize(name, text)[name])
        return self._schemas[name]

    def write(self, topic: str, datatype: str, ns: int, message: dict[str, Any]) -> None:
        """Write one ``message`` of ``datatype`` on ``topic`` at log and publish time ``ns``."""
        name = ros2_type(datatype)
        sid, encode = self._schema(name)
        if topic not in self._channels:
            meta = {"offered_qos_profiles": json.dumps(offered_qos(topic)), "topic_type_hash": type_hash(name)}
            self._channels[topic] = (self._writer.register_channel(topic, "cdr", sid, meta), name)
        cid, registered = self._channels[topic]
        if registered != name:
            raise ValueError(f"topic {topic} carries {registered}, not {name}")
        self._writer.add_message(channel_id=cid, log_time=ns, data=encode(message), publish_time=ns)
        self.counts[topic] = self.counts.get(topic, 0) + 1
        self._first = ns if self._first is None else min(self._first, ns)
        self._last = ns if self._last is None else max(self._last, ns)

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record of the file (key-value strings)."""
        self._writer.add_metadata(name, data)

    def bag_metadata(self, file_name: str) -> dict[str, Any]:
        """The ``rosbag2_bagfile_information`` of what was written (``metadata.yaml``'s content)."""
        start = self._first or 0
        duration = (self._last or 0) - start
        total = sum(self.counts.values())
        topics = [{"topic_metadata": {"name": topic, "type": name, "serialization_format": "cdr",
                                      "offered_qos_profiles": offered_qos(topic),
                                      "type_description_hash": type_hash(name)},
                   "message_count": self.counts.get(topic, 0)}
                  for topic, (_, name) in self._channels.items()]
        return {"version": METADATA_VERSION, "storage_identifier": "mcap", "relative_file_paths": [file_name],
                "duration": {"nanoseconds": duration}, "starting_time": {"nanoseconds_since_epoch": start},
                "message_count": total, "topics_with_message_count": topics, "compression_format": "",
                "compression_mode": "", "files": [{"path": file_name, "starting_time":
                                                   {"nanoseconds_since_epoch": start},
                                                   "duration": {"nanoseconds": duration}, "message_count": total}],
                "custom_data": {}, "ros_distro": ROS_DISTRO}

    def finish(self, file_name: str) -> None:
        """Write the ``rosbag2`` metadata record and the file's summary."""
        self._writer.add_metadata("rosbag2", {"serialized_metadata": json.dumps(self.bag_metadata(file_name))})
        self._writer.finish()
