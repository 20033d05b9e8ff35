"""The ROS 2 type hash (``RIHS01_...``, REP 2011) of the message types navguard's MCAP files carry.

rosbag2 (Jazzy and later) records each topic's type hash, as ``topic_type_hash`` in the channel
metadata and ``type_description_hash`` in the bag's metadata, and a reader may use it to check
that its own definition of the type is the writer's. The hash is the SHA-256 of a fixed JSON form
of the type's description: its fields (name, type id, array capacity, string capacity, nested
type) and those of every type it uses, sorted by name, default values left out. The field lists
are :data:`navguard.report.ros_msgdefs.FIELDS`; ``tests/report/test_mcap_rosbags.py`` compares
every hash with rosbags' own for its Kilted typestore.
"""

from __future__ import annotations

import hashlib
import json
import re
from typing import Any

from navguard.report.ros_msgdefs import FIELDS

TYPE_IDS = {"nested": 1, "int8": 2, "uint8": 3, "int16": 4, "uint16": 5, "int32": 6, "uint32": 7, "int64": 8,
            "uint64": 9, "float32": 10, "float64": 11, "char": 13, "wchar": 14, "bool": 15, "byte": 16,
            "string": 17, "wstring": 18, "bounded_string": 21, "bounded_wstring": 22}
"""``type_description_interfaces/FieldType`` ids of the basic types."""
FIXED_ARRAY, BOUNDED_SEQUENCE, SEQUENCE = 48, 96, 144
"""What an array, a bounded sequence and a sequence add to the element's type id."""


def _full(name: str) -> str:
    pkg, typ = name.replace("/msg/", "/").split("/")
    return f"{pkg}/msg/{typ}"


def _field(line: str) -> dict[str, Any]:
    """One field line of :data:`FIELDS` (``float64[9] k``, ``string frame_id``, ...) as REP 2011 describes it."""
    typ, name = line.split()[:2]
    m = re.fullmatch(r"([\w/]+?)(?:<=(\d+))?(?:\[(<=)?(\d*)\])?", typ)
    if m is None:
        raise ValueError(f"cannot read the field type {typ!r}")
    base, str_cap, bounded, count = m.group(1), m.group(2), m.group(3), m.group(4)
    add, capacity = 0, 0
    if m.group(0).endswith("]"):
        if count and not bounded:
            add, capacity = FIXED_ARRAY, int(count)
        elif count:
            add, capacity = BOUNDED_SEQUENCE, int(count)
        else:
            add = SEQUENCE
    nested = ""
    if "/" in base:
        tid, nested = TYPE_IDS["nested"], _full(base)
    elif str_cap and base in ("string", "wstring"):
        tid = TYPE_IDS[f"bounded_{base}"]
    else:
        tid = TYPE_IDS[base]
    return {"name": name, "type": {"type_id": tid + add, "capacity": capacity,
                                   "string_capacity": int(str_cap or 0), "nested_type_name": nested}}


def _description(datatype: str) -> dict[str, Any]:
    key = datatype.replace("/msg/", "/")
    return {"type_name": _full(key), "fields": [_field(x) for x in FIELDS[key].splitlines()]}


def type_hash(datatype: str) -> str:
    """``RIHS01_<sha256 hex>`` of ``datatype`` (``package/Type`` or ``package/msg/Type``)."""
    main = _description(datatype)
    seen: dict[str, dict[str, Any]] = {}
    todo = [f["type"]["nested_type_name"] for f in main["fields"] if f["type"]["nested_type_name"]]
    while todo:
        name = todo.pop()
        if name not in seen:
            seen[name] = _description(name)
            todo += [f["type"]["nested_type_name"] for f in seen[name]["fields"] if f["type"]["nested_type_name"]]
    doc = {"type_description": main, "referenced_type_descriptions": [seen[k] for k in sorted(seen)]}
    text = json.dumps(doc, ensure_ascii=True, allow_nan=False, separators=(", ", ": "))
    return "RIHS01_" + hashlib.sha256(text.encode()).hexdigest()
