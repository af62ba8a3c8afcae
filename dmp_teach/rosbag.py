"""Recordings from ROS bags: ``sensor_msgs/JointState`` messages as a :class:`Trajectory`.

Reads ROS 1 bags (``.bag``) and ROS 2 bags (a bag directory with ``metadata.yaml``, or a
single ``.db3`` / ``.mcap`` storage file) with the pure-Python ``rosbags`` package: no ROS
installation is needed. The format is documented in ``docs/formats.md`` ("ROS bags"):

* the **topic** is the only ``sensor_msgs/JointState`` topic of the bag unless one is named;
  a bag with none or several says which topics it has;
* **time** comes from the message headers (``header.stamp``), counted from the first message,
  so ``t[0] = 0``; messages are sorted by it (a bag stores them in receive order, which may
  differ); only when *every* header stamp is zero (a publisher that never sets it) the bag's
  receive times are used instead;
* **joints**: by default the names of the messages (they must all carry the same names);
  ``joints`` picks and orders joints by name, and only the messages that carry all of them
  are used — so one topic shared by several robots gives each robot's recording;
* the number of messages is bounded before any is decoded (the limits of
  :data:`~dmp_teach.dmp.trajectory.RECORDING_LIMITS`, unless ``force``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dmp_teach.dmp.trajectory import RECORDING_LIMITS, Trajectory, TrajectoryKind
from dmp_teach.errors import InvalidTrajectory

BAG_SUFFIXES = (".bag", ".db3", ".mcap")
"""File name endings of the bags read here (a ROS 2 bag may also be its directory)."""

JOINT_STATE = "sensor_msgs/msg/JointState"
"""The message type read (``rosbags`` names ROS 1's ``sensor_msgs/JointState`` so too)."""


def is_bag(path: str | Path) -> bool:
    """Whether ``path`` names a ROS bag: a ``.bag``/``.db3``/``.mcap`` file or a ROS 2 bag
    directory (one with ``metadata.yaml``)."""
    p = Path(path)
    return p.suffix.lower() in BAG_SUFFIXES or (p.is_dir() and (p / "metadata.yaml").is_file())


def _open(p: Path) -> Any:
    """An open ``AnyReader`` on bag ``p`` (ROS 2 bags without type definitions: Humble's)."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    if not p.exists():
        raise InvalidTrajectory(f"{p}: no such file")
    try:
        reader = AnyReader([p], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except Exception as exc:  # rosbags raises many types for a damaged/foreign file
        raise InvalidTrajectory(f"{p}: not a readable ROS bag ({_why(exc)})") from None
    return reader


def _why(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return text.splitlines()[0][:200]


def joint_state_topics(path: str | Path) -> dict[str, int]:
    """The ``sensor_msgs/JointState`` topics of a bag and their message counts."""
    p = Path(path)
    reader = _open(p)
    try:
        return _joint_topics(reader)
    finally:
        reader.close()


def _joint_topics(reader: Any) -> dict[str, int]:
    return {
        name: int(info.msgcount)
        for name, info in sorted(reader.topics.items())
        if info.msgtype == JOINT_STATE
    }


def _choose_topic(p: Path, reader: Any, topic: str | None) -> str:
    joint_topics = _joint_topics(reader)
    if topic is not None:
        if topic in joint_topics:
            return topic
        others = reader.topics
        what = (
            f"is of type {others[topic].msgtype}, not sensor_msgs/JointState"
            if topic in others
            else "is not in the bag"
        )
        listed = ", ".join(joint_topics) or "none"
        raise InvalidTrajectory(
            f"{p}: topic {topic} {what}; its JointState topics: {listed}", param="topic"
        )
    if len(joint_topics) == 1:
        return next(iter(joint_topics))
    if not joint_topics:
        present = ", ".join(f"{n} ({i.msgtype})" for n, i in sorted(reader.topics.items()))
        raise InvalidTrajectory(
            f"{p}: no sensor_msgs/JointState topic in the bag (its topics: {present or 'none'})"
        )
    listed = ", ".join(f"{n} ({c} messages)" for n, c in joint_topics.items())
    raise InvalidTrajectory(
        f"{p}: {len(joint_topics)} JointState topics ({listed}); name the one to read",
        param="topic",
    )


def read_joint_states(
    path: str | Path,
    *,
    topic: str | None = None,
    joints: Sequence[str] | None = None,
    kind: TrajectoryKind = "demonstration",
    force: bool = False,
) -> Trajectory:
    """Read a joint trajectory from the ``sensor_msgs/JointState`` messages of a bag.

    Parameters
    ----------
    path : str or Path
        ``.bag`` (ROS 1), ``.db3`` / ``.mcap`` or a bag directory (ROS 2).
    topic : str, optional
        The topic to read (default: the bag's only JointState topic).
    joints : sequence of str, optional
        Joint names to keep, in this order (default: the messages' names).
    kind : str
        The trajectory kind to label it with.
    force : bool
        Read more messages than the recording limits allow.

    Returns
    -------
    Trajectory
        ``t`` shape (N,) from the header stamps (``t[0] = 0``), ``y`` shape (N, n_joints).

    Raises
    ------
    InvalidTrajectory
        Not a bag, no/several/unknown JointState topics (``param="topic"``), unknown or
        inconsistent joints (``param="joints"``), too many messages (``param="force"``),
        missing positions, two messages with the same stamp and different positions.
    """
    p = Path(path)
    reader = _open(p)
    try:
        chosen = _choose_topic(p, reader, topic)
        connections = [c for c in reader.connections if c.topic == chosen]
        count = sum(int(c.msgcount) for c in connections)
        limit = RECORDING_LIMITS.max_grid_samples
        if not force and count > limit:
            raise InvalidTrajectory(
                f"{p}: {chosen} has {count} messages; at most {limit} samples are accepted "
                "(limits: docs/limits.md)",
                param="force",
            )
        samples = []
        try:
            for connection, log_ns, raw in reader.messages(connections=connections):
                msg = reader.deserialize(raw, connection.msgtype)
                stamp = msg.header.stamp
                samples.append(
                    (
                        int(stamp.sec) * 10**9 + int(stamp.nanosec),
                        int(log_ns),
                        tuple(msg.name),
                        np.asarray(msg.position, dtype=float),
                    )
                )
        except Exception as exc:  # a damaged message or chunk
            raise InvalidTrajectory(f"{p}: cannot read {chosen} ({_why(exc)})") from None
    finally:
        reader.close()
    return _to_trajectory(p, chosen, samples, joints, kind)


def _to_trajectory(
    p: Path,
    topic: str,
    samples: list[tuple[int, int, tuple[str, ...], np.ndarray]],
    joints: Sequence[str] | None,
    kind: TrajectoryKind,
) -> Trajectory:
    """Select the joints, sort by stamp and check the messages of ``topic``."""
    where = f"{p}: {topic}"
    if not samples:
        raise InvalidTrajectory(f"{where}: no messages")
    if joints:
        names = tuple(joints)
        if len(set(names)) != len(names):
            raise InvalidTrajectory(f"{where}: a joint is named twice in {list(names)}")
        kept = [s for s in samples if set(names) <= set(s[2])]
        if not kept:
            seen = sorted({n for s in samples for n in s[2]})
            missing = sorted(set(names) - set(seen))
            raise InvalidTrajectory(
                f"{where}: no message carries all of {', '.join(names)}"
                + (f" ({', '.join(missing)} never appears)" if missing else "")
                + f"; its joints: {', '.join(seen)}",
                param="joints",
            )
        samples = kept
    else:
        sets = sorted({s[2] for s in samples})
        if len(sets) > 1:
            counts = [
                f"[{', '.join(names)}] in {sum(1 for s in samples if s[2] == names)}"
                for names in sets
            ]
            raise InvalidTrajectory(
                f"{where}: the messages carry different joints ({'; '.join(counts)} messages); "
                "choose the joints to read",
                param="joints",
            )
        names = sets[0]
    y = np.empty((len(samples), len(names)))
    for i, (_, _, msg_names, position) in enumerate(samples):
        if position.shape[0] != len(msg_names):
            raise InvalidTrajectory(
                f"{where}: message {i + 1} has {position.shape[0]} positions for "
                f"{len(msg_names)} joint names"
            )
        index = {n: k for k, n in enumerate(msg_names)}
        y[i] = position[[index[n] for n in names]]
    header_ns = np.array([s[0] for s in samples], dtype=np.int64)
    stamps = header_ns if np.any(header_ns != 0) else np.array([s[1] for s in samples])
    order = np.argsort(stamps, kind="stable")
    stamps, y = stamps[order], y[order]
    same = np.flatnonzero(np.diff(stamps) == 0)
    if same.size:
        if not np.array_equal(y[same], y[same + 1]):
            k = int(same[np.flatnonzero(np.any(y[same] != y[same + 1], axis=1))[0]])
            raise InvalidTrajectory(
                f"{where}: two messages have the same time stamp "
                f"({stamps[k] / 1e9:.9f} s) but different positions"
            )
        keep = np.ones(stamps.shape[0], dtype=bool)
        keep[same + 1] = False  # exact repeats (a message recorded twice)
        stamps, y = stamps[keep], y[keep]
    t = (stamps - stamps[0]).astype(float) * 1e-9
    try:
        return Trajectory(t, y, names, kind)
    except InvalidTrajectory as exc:
        raise InvalidTrajectory(f"{where}: {exc}") from None
