"""Small ROS bags of ``sensor_msgs/JointState`` written with rosbags' own writers (tests)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

Message = tuple[float, Sequence[str], Sequence[float]]
"""(header stamp in s, joint names, positions)."""


def write_bag(
    path: Path,
    topics: dict[str, list[Message]],
    *,
    ros: int = 2,
    storage: str = "sqlite3",
    others: Sequence[str] = (),
    stamp_offset: float = 1.7e9,
) -> Path:
    """Write a bag with one JointState connection per topic (messages in the given order,
    receive time = header stamp + 1 ms; a stamp ``None`` leaves the header stamp 0 and
    receives at 250 Hz) and a ``std_msgs/String`` connection per name in
    ``others``. ROS 1: ``path`` is the ``.bag`` file; ROS 2: ``path`` is the bag directory
    and the storage file (``.db3`` or ``.mcap``) inside it is returned."""
    from rosbags.typesys import Stores, get_typestore

    if ros == 1:
        from rosbags.rosbag1 import Writer as Writer1

        ts = get_typestore(Stores.ROS1_NOETIC)
        writer: object = Writer1(path)
        serialize = ts.serialize_ros1
    else:
        from rosbags.rosbag2 import StoragePlugin
        from rosbags.rosbag2 import Writer as Writer2

        ts = get_typestore(Stores.ROS2_HUMBLE)
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        writer = Writer2(path, version=9, storage_plugin=plugin)
        serialize = ts.serialize_cdr
    joint_state = ts.types["sensor_msgs/msg/JointState"]
    header = ts.types["std_msgs/msg/Header"]
    time = ts.types["builtin_interfaces/msg/Time"]
    string = ts.types["std_msgs/msg/String"]
    with writer as w:  # type: ignore[attr-defined]
        for name in others:
            conn = w.add_connection(name, string.__msgtype__, typestore=ts)
            w.write(conn, int(stamp_offset * 1e9), serialize(string(data="hi"), string.__msgtype__))
        for topic, messages in topics.items():
            conn = w.add_connection(topic, joint_state.__msgtype__, typestore=ts)
            for seq, (stamp, names, positions) in enumerate(messages):
                ns = round((stamp + stamp_offset) * 1e9) if stamp is not None else 0
                sec, nanosec = divmod(ns, 10**9)
                hdr_kw = {"seq": seq} if ros == 1 else {}
                msg = joint_state(
                    header=header(**hdr_kw, stamp=time(sec=sec, nanosec=nanosec), frame_id=""),
                    name=list(names),
                    position=np.asarray(positions, dtype=float),
                    velocity=np.zeros(0),
                    effort=np.zeros(0),
                )
                at = stamp if stamp is not None else 0.004 * seq  # unset header: receive at 250 Hz
                log_ns = round((at + stamp_offset) * 1e9) + 1_000_000
                w.write(conn, log_ns, serialize(msg, joint_state.__msgtype__))
    if ros == 1:
        return path
    suffix = ".mcap" if storage == "mcap" else ".db3"
    return next(path.glob(f"*{suffix}"))


def motion(n: int = 200, names: Sequence[str] = ("j1", "j2"), rate: float = 250.0) -> list[Message]:
    """``n`` samples of a smooth motion of ``names`` at ``rate`` Hz."""
    t = np.arange(n) / rate
    s = (1 - np.cos(np.pi * t / t[-1])) / 2
    return [
        (float(ti), names, [0.1 * (k + 1) * si for k in range(len(names))])
        for ti, si in zip(t, s, strict=True)
    ]
