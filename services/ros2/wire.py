"""rmw_zenoh's wire format: data keys, type hashes, attachments, liveliness tokens, QoS strings.

May touch: nothing (strings, bytes and one hash function). Pure.

Facts from ros2/rmw_zenoh (Jazzy >= 0.2.4, Kilted 0.6.x, Rolling): ``docs/design.md``
("Topic and Service name mapping", "Graph cache"), ``rmw_zenoh_cpp/src/detail/
liveliness_utils.cpp`` (token layout, name mangling, ``qos_to_keyexpr``, the GID),
``attachment_helpers.cpp`` (the attachment, since PR #601), ``qos.cpp`` (rmw_zenoh's own QoS
defaults) and ``rmw_publisher_data.cpp`` (sequence numbers from 1, source timestamps in wall
clock ns). Type hashes are REP 2016 ``RIHS01`` (sha256 of the type description).

- Data key: ``<domain>/<topic without leading and trailing '/'>/<dds type>/<type hash>``,
  e.g. ``0/own/scan/sensor_msgs::msg::dds_::LaserScan_/RIHS01_64c1...``.
- Attachment (33 bytes): int64 LE sequence number, int64 LE source timestamp (ns since the
  UNIX epoch), a length byte (16, zenoh-ext's LEB128 length of the array) and the 16-byte GID.
- Liveliness token (``@ros2_lv`` admin space): node
  ``@ros2_lv/<domain>/<zid>/<nid>/<nid>/NN/<enclave>/<namespace>/<name>``; publisher (MP) or
  subscription (MS) ``.../<nid>/<id>/MP/<enclave>/<namespace>/<name>/<topic>/<dds type>/<hash>/<qos>``,
  every ``/`` inside a part mangled to ``%`` (``/`` itself is ``%``).
- GID of an entity: XXH3-128 of its liveliness key, low 64 bits then high 64 bits, little-endian.
- QoS string: ``reliability:durability:history,depth:deadline_s,ns:lifespan_s,ns:liveliness,s,ns``
  with every field equal to rmw_zenoh's default (reliable, volatile, keep last, depth 42,
  infinite durations, automatic) left empty.
"""

from __future__ import annotations

import re
import struct
from dataclasses import dataclass

import xxhash

ADMIN_SPACE = "@ros2_lv"

#: ROS 2 message types used here: name -> (DDS type name, RIHS01 type hash). The hashes are
#: the published ones (Jazzy, Kilted and Rolling agree; Humble has none); a test checks that
#: rosbags' message definitions give the same.
TYPES: dict[str, tuple[str, str]] = {
    "sensor_msgs/msg/LaserScan": (
        "sensor_msgs::msg::dds_::LaserScan_",
        "RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828",
    ),
    "nav_msgs/msg/Odometry": (
        "nav_msgs::msg::dds_::Odometry_",
        "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
    ),
    "tf2_msgs/msg/TFMessage": (
        "tf2_msgs::msg::dds_::TFMessage_",
        "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
    ),
    "rosgraph_msgs/msg/Clock": (
        "rosgraph_msgs::msg::dds_::Clock_",
        "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564",
    ),
    "geometry_msgs/msg/Twist": (
        "geometry_msgs::msg::dds_::Twist_",
        "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a",
    ),
}

# rmw enums (rmw/types.h): reliability 1 reliable, 2 best effort; durability 1 transient
# local, 2 volatile; history 1 keep last, 2 keep all; liveliness 1 automatic.
RELIABLE, BEST_EFFORT = 1, 2
TRANSIENT_LOCAL, VOLATILE = 1, 2
KEEP_LAST, KEEP_ALL = 1, 2


@dataclass(frozen=True)
class QoS:
    """A QoS profile (durations infinite, liveliness automatic: rmw_zenoh's defaults)."""

    reliability: int = RELIABLE
    durability: int = VOLATILE
    history: int = KEEP_LAST
    depth: int = 42


#: rmw_zenoh's own defaults (qos.cpp): the fields equal to these are left empty.
DEFAULT_QOS = QoS()
#: rclcpp's ``SystemDefaultsQoS``-like reliable depth 10 (publishers of /tf, odometry, cmd_vel).
RELIABLE_10 = QoS(depth=10)
#: tf2's ``TransformBroadcaster`` (``/tf``): reliable, depth 100.
TF = QoS(depth=100)
#: ``SensorDataQoS``: best effort, depth 5 (LaserScan).
SENSOR_DATA = QoS(reliability=BEST_EFFORT, depth=5)
#: tf2's static broadcaster: reliable, transient local, depth 1 (``/tf_static``).
STATIC = QoS(durability=TRANSIENT_LOCAL, depth=1)
#: ``/clock``: reliable, depth 10.
CLOCK = QoS(depth=10)

_NAME_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def ros_name_problem(name: str) -> str | None:
    """Why ``name`` is not a valid ROS 2 node name or topic token (rcl's rules: letters,
    digits, underscores; not starting with a digit; no ``__``), or None if it is."""
    if not _NAME_TOKEN.fullmatch(name):
        return f"{name!r} is not a valid ROS 2 name (letters, digits and _, not starting with a digit)"
    if "__" in name:
        return f"{name!r} is not a valid ROS 2 name (no repeated underscores)"
    return None


def qos_string(q: QoS) -> str:
    """The QoS field of a liveliness token (``qos_to_keyexpr``): ``::,10:,:,:,,`` for
    reliable depth 10, ``2::,5:,:,:,,`` for SensorDataQoS."""
    d = DEFAULT_QOS

    def f(value: int, default: int) -> str:
        return "" if value == default else str(value)

    return (
        f"{f(q.reliability, d.reliability)}:{f(q.durability, d.durability)}:"
        f"{f(q.history, d.history)},{f(q.depth, d.depth)}:,:,:,,"
    )


def mangle(name: str) -> str:
    """Every ``/`` of a name as ``%`` (an empty enclave or namespace ``/`` is ``%``)."""
    return name.replace("/", "%")


def data_key(domain: int, topic: str, ros_type: str) -> str:
    """The Zenoh key of a topic's samples."""
    dds, type_hash = TYPES[ros_type]
    return f"{domain}/{topic.strip('/')}/{dds}/{type_hash}"


def node_token(domain: int, zid: str, nid: int, namespace: str, name: str, enclave: str = "/") -> str:
    """The liveliness key of a node (entity NN; its entity id is its node id)."""
    return f"{ADMIN_SPACE}/{domain}/{zid}/{nid}/{nid}/NN/{mangle(enclave)}/{mangle(namespace)}/{mangle(name)}"


def endpoint_token(
    domain: int,
    zid: str,
    nid: int,
    eid: int,
    kind: str,
    namespace: str,
    name: str,
    topic: str,
    ros_type: str,
    qos: QoS,
    enclave: str = "/",
) -> str:
    """The liveliness key of a publisher (``MP``) or subscription (``MS``)."""
    if kind not in ("MP", "MS"):
        raise ValueError(f"endpoint kind must be MP or MS, got {kind!r}")
    dds, type_hash = TYPES[ros_type]
    return (
        f"{ADMIN_SPACE}/{domain}/{zid}/{nid}/{eid}/{kind}/{mangle(enclave)}/{mangle(namespace)}/{mangle(name)}/"
        f"{mangle(topic)}/{dds}/{type_hash}/{qos_string(qos)}"
    )


def gid(token: str) -> bytes:
    """An entity's 16-byte GID: XXH3-128 of its liveliness key, low then high 64 bits (LE)."""
    h = xxhash.xxh3_128_intdigest(token.encode())
    return struct.pack("<QQ", h & (2**64 - 1), h >> 64)


_ATTACHMENT = struct.Struct("<qqB16s")
ATTACHMENT_SIZE = _ATTACHMENT.size  # 33


def attachment(sequence: int, source_timestamp_ns: int, source_gid: bytes) -> bytes:
    """The 33-byte attachment of a sample."""
    if len(source_gid) != 16:
        raise ValueError(f"a GID has 16 bytes, got {len(source_gid)}")
    return _ATTACHMENT.pack(sequence, source_timestamp_ns, 16, source_gid)


def parse_attachment(data: bytes) -> tuple[int, int, bytes]:
    """``(sequence, source timestamp ns, gid)`` of an attachment; ValueError if malformed."""
    if len(data) != ATTACHMENT_SIZE:
        raise ValueError(f"attachment of {len(data)} bytes, expected {ATTACHMENT_SIZE}")
    seq, ts, n, g = _ATTACHMENT.unpack(data)
    if n != 16:
        raise ValueError(f"attachment GID length byte {n}, expected 16")
    return seq, ts, g
