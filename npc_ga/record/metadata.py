"""rosbag2 `metadata.yaml` (version 9), written fast and atomically.

The writer rewrites this file at every generation, so it is emitted by hand
(block style YAML, strings as JSON, i.e. double-quoted YAML scalars) instead
of through ruamel, which is about ten times slower.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from rosbags.rosbag2.metadata import dump_qos_v9

from npc_ga import __version__
from npc_ga.record.topics import TOPICS, rosbags_qos

BAG_FORMAT = "npc_ga.bag"
BAG_FORMAT_VERSION = 1  # bump on an incompatible change of what npc_ga puts in a bag
ROSBAG2_VERSION = 9
ROS_DISTRO = "jazzy"


def _scalar(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if v is None:
        return "null"
    return json.dumps(str(v))


class Rendered(dict):
    """A mapping that is never changed, whose YAML is worked out once per indent.

    A topic's metadata (name, type, QoS) is the same in every rewrite of the file,
    and rendering it was most of a rewrite's cost.
    """

    def __init__(self, items: dict):
        super().__init__(items)
        self._yaml: dict = {}

    def yaml(self, indent: int) -> str:
        """Return dump_yaml(self, indent)."""
        text = self._yaml.get(indent)
        if text is None:
            text = self._yaml[indent] = dump_yaml(dict(self), indent)
        return text


def dump_yaml(obj, indent: int = 0) -> str:
    """Return `obj` (dicts, lists, scalars) as block-style YAML."""
    pad = " " * indent
    lines: list[str] = []
    if isinstance(obj, dict):
        for k, v in obj.items():
            if isinstance(v, Rendered) and v:
                lines.append(f"{pad}{k}:")
                lines.append(v.yaml(indent + 2))
            elif isinstance(v, (dict, list)) and v:
                lines.append(f"{pad}{k}:")
                lines.append(dump_yaml(v, indent + 2))
            else:
                lines.append(f"{pad}{k}: {'{}' if v == {} else '[]' if v == [] else _scalar(v)}")
    else:
        for v in obj:
            if isinstance(v, (dict, list)) and v:
                inner = dump_yaml(v, indent + 2).split("\n")
                lines.append(f"{pad}- {inner[0].lstrip()}")
                lines.extend(inner[1:])
            else:
                lines.append(f"{pad}- {_scalar(v)}")
    return "\n".join(lines)


def topic_metadata(name: str, msgtype: str, digest: str, qos=None) -> Rendered:
    """Return one topic's `topic_metadata` (its QoS: npc_ga's own for its topics if not given)."""
    if qos is None:
        qos = rosbags_qos(name) if name in TOPICS else []
    return Rendered(
        {
            "name": name,
            "type": msgtype,
            "serialization_format": "cdr",
            "offered_qos_profiles": dump_qos_v9(qos),
            "type_description_hash": digest,
        }
    )


def counted(topic: Rendered, count: int) -> dict:
    """Return one `topics_with_message_count` entry: a topic's metadata and its message count."""
    return {"topic_metadata": topic, "message_count": count}


def topic_entry(name: str, msgtype: str, digest: str, count: int, qos=None) -> dict:
    """Return one `topics_with_message_count` entry."""
    return counted(topic_metadata(name, msgtype, digest, qos), count)


def build(
    *,
    storage: str,
    filename: str,
    topics: list[dict],
    start: int,
    end: int,
    compression_mode: str = "",
    compression_format: str = "",
    custom: dict | None = None,
) -> dict:
    """Return the rosbag2_bagfile_information mapping of one single-file bag."""
    count = sum(t["message_count"] for t in topics)
    start = start if count else 0
    duration = max(0, end - start) if count else 0
    custom_data = {"format": BAG_FORMAT, "format_version": str(BAG_FORMAT_VERSION), "npc_ga_version": __version__}
    custom_data.update({k: str(v) for k, v in (custom or {}).items()})
    return {
        "version": ROSBAG2_VERSION,
        "storage_identifier": storage,
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": topics,
        "compression_format": compression_format,
        "compression_mode": compression_mode,
        "relative_file_paths": [filename],
        "files": [
            {
                "path": filename,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration},
                "message_count": count,
            }
        ],
        "custom_data": custom_data,
        "ros_distro": ROS_DISTRO,
    }


def write(bag_dir: Path, info: dict, fsync: bool = False) -> None:
    """Replace `bag_dir/metadata.yaml` atomically (a reader sees the old or the new file, whole)."""
    text = dump_yaml({"rosbag2_bagfile_information": info}) + "\n"
    tmp = bag_dir / "metadata.yaml.tmp"
    with open(tmp, "w", encoding="utf8") as f:
        f.write(text)
        if fsync:
            f.flush()
            os.fsync(f.fileno())
    os.replace(tmp, bag_dir / "metadata.yaml")
