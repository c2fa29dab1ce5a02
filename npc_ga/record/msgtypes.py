"""The npc_ga_msgs types in a rosbags typestore, and CDR <-> plain dict conversion.

The `.msg` texts come from the installed interface package (the ament index, or
`<prefix>/share/npc_ga_msgs/msg` of this interpreter), falling back to the repo's
`msg_defs/msg`, so that what rosbags serializes is what rosidl generated.
"""

from __future__ import annotations

import os
import sys
from functools import lru_cache
from pathlib import Path

import numpy as np
from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from npc_ga.record.topics import MSG_NAMES, PACKAGE

_REPO_MSG_DIR = Path(__file__).resolve().parents[2] / "msg_defs" / "msg"


def msg_dir() -> Path:
    """Return the directory that holds the npc_ga_msgs `.msg` files."""
    candidates = []
    if os.environ.get("AMENT_PREFIX_PATH"):
        try:
            from ament_index_python.packages import get_package_share_directory

            candidates.append(Path(get_package_share_directory(PACKAGE)) / "msg")
        except Exception:  # noqa: BLE001, S110 - any failure of the index means: look elsewhere
            pass
    candidates += [Path(sys.prefix) / "share" / PACKAGE / "msg", _REPO_MSG_DIR]
    for path in candidates:
        if all((path / f"{name}.msg").is_file() for name in MSG_NAMES):
            return path
    raise FileNotFoundError(f"no {PACKAGE} .msg files in any of {[str(c) for c in candidates]}")


@lru_cache(maxsize=1)
def get_npc_typestore():
    """Return the ROS 2 Jazzy typestore with the npc_ga_msgs types registered (cached)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    folder = msg_dir()
    types = {}
    for name in MSG_NAMES:
        types.update(get_types_from_msg((folder / f"{name}.msg").read_text(), f"{PACKAGE}/msg/{name}"))
    store.register(types)
    return store


def to_plain(value):
    """Convert a deserialized rosbags message into dicts, lists and numpy arrays."""
    if hasattr(value, "__dataclass_fields__"):
        return {k: to_plain(getattr(value, k)) for k in value.__dataclass_fields__ if k != "__msgtype__"}
    if isinstance(value, np.ndarray):
        return value
    if isinstance(value, (list, tuple)):
        return [to_plain(v) for v in value]
    return value


def decode(data: bytes, msgtype: str) -> dict:
    """Deserialize CDR bytes of `msgtype` into a plain dict."""
    return to_plain(get_npc_typestore().deserialize_cdr(data, msgtype))


def encode(fields: dict, msgtype: str) -> bytes:
    """Serialize a dict of the fields of `msgtype` to CDR bytes (missing fields take defaults)."""
    store = get_npc_typestore()
    return bytes(store.serialize_cdr(build(fields, msgtype), msgtype))


def build(fields: dict, msgtype: str):
    """Build a rosbags message object of `msgtype` from a (possibly partial) dict."""
    store = get_npc_typestore()
    cls = store.types[msgtype]
    fieldtypes = store.fielddefs[msgtype][1]
    kwargs = {}
    for name, fdef in fieldtypes:
        kwargs[name] = _build_field(fields.get(name), fdef, store)
    return cls(**kwargs)


def _build_field(value, fdef, store):
    kind, spec = fdef
    if kind == Nodetype.BASE:
        base = spec[0]
        if value is None:
            return "" if base == "string" else (False if base == "bool" else (0.0 if base.startswith("float") else 0))
        return value
    if kind == Nodetype.NAME:
        return build(value or {}, spec)
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        sub, _ = spec
        if sub[0] == Nodetype.BASE and sub[1][0] != "string":
            dtype = {
                "float32": np.float32,
                "float64": np.float64,
                "int32": np.int32,
                "uint32": np.uint32,
                "int64": np.int64,
                "uint64": np.uint64,
                "int8": np.int8,
                "uint8": np.uint8,
                "int16": np.int16,
                "uint16": np.uint16,
                "bool": np.bool_,
            }[sub[1][0]]
            return np.asarray(value if value is not None else [], dtype=dtype).ravel()
        return [_build_field(v, sub, store) for v in (value or [])]
    raise TypeError(f"unsupported field kind {kind}")
