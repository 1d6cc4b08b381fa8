# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Conversions between standard ROS messages and the core's numpy types, with validation.

Every ``*_from_msg`` either returns clean core data or raises :class:`RejectedInput` with a short
machine-readable reason (used as the counter name in ``/diagnostics``). Nodes call these and never
touch message fields themselves.
"""

import json
import math
import struct

from geometry_msgs.msg import Pose, PoseArray, PoseStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.serialization import deserialize_message
from std_msgs.msg import (
    Float32MultiArray,
    Int32MultiArray,
    MultiArrayDimension,
    String,
    UInt8MultiArray,
)

from mission_common.operator_state import parse_state_message
from mission_common.progress import CANCELLED


class RejectedInput(ValueError):
    """A message that fails validation; ``reason`` is the diagnostics counter name."""

    def __init__(self, reason: str, detail: str = ''):
        super().__init__(f'{reason}: {detail}' if detail else reason)
        self.reason = reason
        self.detail = detail


def _check_frame(frame_id: str, expected: str):
    if not frame_id:
        raise RejectedInput('empty_frame_id', f'expected {expected!r}')
    if frame_id.lstrip('/') != expected.lstrip('/'):
        raise RejectedInput('wrong_frame_id', f'got {frame_id!r}, expected {expected!r}')


def _finite_pose_xy(pose: Pose, what) -> tuple[float, float]:
    """``(x, y)`` of a geometry_msgs/Pose whose position and orientation are all finite."""
    p, q = pose.position, pose.orientation
    return _finite_xy(what, p.x, p.y, p.z, q.x, q.y, q.z, q.w)


def xy_from_pose_stamped(msg: PoseStamped, frame_id: str) -> tuple[float, float]:
    _check_frame(msg.header.frame_id, frame_id)
    return _finite_pose_xy(msg.pose, 'pose')


def _finite_xy(what, x, y, z, qx, qy, qz, qw) -> tuple[float, float]:
    """:func:`_finite_pose_xy` of a pose given as its seven values."""
    isfinite = math.isfinite
    if not (isfinite(x) and isfinite(y) and isfinite(z) and isfinite(qx) and isfinite(qy)
            and isfinite(qz) and isfinite(qw)):
        raise RejectedInput('non_finite_pose', f'{what} ({x}, {y}, {z}) '
                                               f'q ({qx}, {qy}, {qz}, {qw})')
    return x, y


#: CDR encapsulation id -> (byte order, alignment of a float64): XCDR1 and plain XCDR2.
_CDR_KINDS = {0x0000: ('>', 8), 0x0001: ('<', 8), 0x0006: ('>', 4), 0x0007: ('<', 4)}
_CDR_UINT32 = {order: struct.Struct(f'{order}I') for order in '<>'}
_CDR_POSE = {order: struct.Struct(f'{order}7d') for order in '<>'}
#: Bytes of an Odometry from its pose on: pose, its covariance, twist, its covariance (float64s).
_CDR_POSE_TO_END = 8 * (7 + 36 + 6 + 36)


def odometry_pose_from_cdr(data: bytes):
    """Return ``(frame_id, (x, y, z, qx, qy, qz, qw))`` of a serialised nav_msgs/Odometry.

    Reads only the header's frame and the pose out of the CDR bytes a raw subscription takes,
    as the full deserialisation would give them (a string ends at its first NUL; invalid UTF-8
    is replaced). None for an encapsulation it does not know or bytes it cannot read (also
    too few for the fixed-size rest of the message): then deserialise the whole message.
    """
    kind = _CDR_KINDS.get(int.from_bytes(data[:2], 'big'))
    if kind is None:
        return None
    order, align = kind
    uint32 = _CDR_UINT32[order]
    try:
        # Offsets count from the end of the 4-byte encapsulation header: stamp (8 bytes),
        # frame_id (uint32 length with the NUL, chars), child_frame_id (same), then the pose.
        n = uint32.unpack_from(data, 12)[0]
        frame = data[16:16 + n]
        offset = (8 + 4 + n + 3) & ~3
        offset += 4 + uint32.unpack_from(data, 4 + offset)[0]
        offset = (offset + align - 1) & -align
        pose = _CDR_POSE[order].unpack_from(data, 4 + offset)
    except struct.error:
        return None
    if len(frame) != n or len(data) < 4 + offset + _CDR_POSE_TO_END:
        return None
    return frame.split(b'\0', 1)[0].decode('utf-8', 'replace'), pose


def xy_from_odometry(msg, frame_id: str) -> tuple[float, float]:
    """Position of a nav_msgs/Odometry in ``frame_id`` (its whole pose must be finite).

    ``msg`` may also be the message's serialised bytes (a raw subscription): the same result,
    without building the Python message (read by :func:`odometry_pose_from_cdr`). Bytes that
    are no Odometry are rejected as ``malformed_message``.
    """
    if isinstance(msg, bytes):
        read = odometry_pose_from_cdr(msg)
        if read is not None:
            _check_frame(read[0], frame_id)
            return _finite_xy('odometry', *read[1])
        try:
            msg = deserialize_message(msg, Odometry)
        except Exception as exc:  # rclpy raises RMWError (a RuntimeError) or worse
            raise RejectedInput('malformed_message',
                                f'{len(msg)} bytes that are no nav_msgs/Odometry') from exc
    _check_frame(msg.header.frame_id, frame_id)
    return _finite_pose_xy(msg.pose.pose, 'odometry')


def xy_from_pose_with_covariance(msg, frame_id: str) -> tuple[float, float]:
    """Position of a geometry_msgs/PoseWithCovarianceStamped (Nav2's ``amcl_pose``)."""
    _check_frame(msg.header.frame_id, frame_id)
    return _finite_pose_xy(msg.pose.pose, 'pose')


def xy_from_pose_array(msg: PoseArray, frame_id: str, expected_len=None) -> np.ndarray:
    _check_frame(msg.header.frame_id, frame_id)
    if expected_len is not None and len(msg.poses) != expected_len:
        raise RejectedInput('wrong_size', f'{len(msg.poses)} poses, expected {expected_len}')
    return np.array([_finite_pose_xy(p, f'task pose {j}') for j, p in enumerate(msg.poses)],
                    dtype=float).reshape(-1, 2)


#: The orientation of a task pose without a heading: a half turn about x (a unit quaternion, so
#: RViz shows it, as yaw 0; never the heading of a planar pose, whose x and y are 0).
NO_HEADING = (1.0, 0.0, 0.0, 0.0)


def heading_of(q) -> float:
    """Return the yaw (rad) of the planar orientation ``q`` (x, y, z, w), or nan for none.

    None is :data:`NO_HEADING`, a zero quaternion, or any orientation mostly about x or y.
    """
    qx, qy, qz, qw = (float(v) for v in q)
    norm2 = qx * qx + qy * qy + qz * qz + qw * qw
    if not math.isfinite(norm2) or norm2 < 1e-12 or qx * qx + qy * qy > 0.5 * norm2:
        return math.nan
    return math.remainder(2.0 * math.atan2(qz, qw), 2.0 * math.pi)


def _orientation(q, yaw) -> None:
    """Set the orientation ``q`` to the planar heading ``yaw`` (nan/None: :data:`NO_HEADING`)."""
    if yaw is None or not math.isfinite(yaw):
        q.x, q.y, q.z, q.w = NO_HEADING
    else:
        q.x, q.y, q.z, q.w = 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


def headings_from_pose_array(msg: PoseArray) -> np.ndarray:
    """Return ``(m,)`` each pose's yaw (rad), nan for a task without a heading."""
    return np.array([heading_of((p.orientation.x, p.orientation.y, p.orientation.z,
                                 p.orientation.w)) for p in msg.poses], dtype=float)


def heading_from_pose_stamped(msg: PoseStamped) -> float:
    """Return the yaw (rad) of a PoseStamped, nan for none (:func:`heading_of`)."""
    q = msg.pose.orientation
    return heading_of((q.x, q.y, q.z, q.w))


def pose_array_msg(xy: np.ndarray, frame_id: str, stamp, yaw=None) -> PoseArray:
    """Build a PoseArray; ``yaw``: optional ``(m,)`` headings (nan: :data:`NO_HEADING`)."""
    msg = PoseArray()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    yaws = [None] * len(xy) if yaw is None else np.asarray(yaw, dtype=float).tolist()
    for (x, y), heading in zip(xy, yaws):
        pose = Pose()
        pose.position.x = float(x)
        pose.position.y = float(y)
        _orientation(pose.orientation, heading)
        msg.poses.append(pose)
    return msg


def pose_stamped_msg(x: float, y: float, frame_id: str, stamp, yaw: float = 0.0) -> PoseStamped:
    """Build a PoseStamped at ``(x, y)`` facing ``yaw`` (rad)."""
    msg = PoseStamped()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    msg.pose.position.x = float(x)
    msg.pose.position.y = float(y)
    _orientation(msg.pose.orientation, yaw)
    return msg


def odometry_msg(x: float, y: float, yaw: float, speed: float, frame_id: str,
                 child_frame_id: str, stamp, *, yaw_rate: float = 0.0,
                 position_variance: float = 0.0) -> Odometry:
    """Build a planar nav_msgs/Odometry: pose in ``frame_id``, twist in ``child_frame_id``.

    :param speed: forward speed along the body x axis (m/s); :param yaw_rate: rad/s.
    :param position_variance: variance of x and y on the pose covariance diagonal.
    """
    msg = Odometry()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    msg.child_frame_id = child_frame_id
    msg.pose.pose.position.x = float(x)
    msg.pose.pose.position.y = float(y)
    msg.pose.pose.orientation.z = math.sin(yaw / 2.0)
    msg.pose.pose.orientation.w = math.cos(yaw / 2.0)
    if position_variance:
        covariance = [0.0] * 36
        covariance[0] = covariance[7] = float(position_variance)
        msg.pose.covariance = covariance
    msg.twist.twist.linear.x = float(speed)
    msg.twist.twist.angular.z = float(yaw_rate)
    return msg


def task_names_msg(names) -> String:
    """Return the ``tasks/names`` message: the names as a JSON list (task index = position)."""
    return String(data=json.dumps([str(name) for name in names], separators=(',', ':')))


def task_names_from_msg(msg: String) -> list[str]:
    """Return the task names of a ``tasks/names`` message; RejectedInput ``malformed_names``."""
    try:
        names = json.loads(msg.data)
    except ValueError as exc:
        raise RejectedInput('malformed_names', str(exc)) from None
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise RejectedInput('malformed_names', 'expected a JSON list of strings')
    return names


def cost_matrix_msg(costs: np.ndarray) -> Float32MultiArray:
    """Row-major agents x tasks matrix with ``layout.dim`` labelled ``agents`` and ``tasks``."""
    n, m = costs.shape
    msg = Float32MultiArray()
    msg.layout.dim = [MultiArrayDimension(label='agents', size=n, stride=n * m),
                      MultiArrayDimension(label='tasks', size=m, stride=m)]
    msg.data = np.asarray(costs, dtype=np.float32).ravel().tolist()
    return msg


def cost_matrix_from_msg(msg: Float32MultiArray, n_agents=None, n_tasks=None) -> np.ndarray:
    """Validate the layout and values; ``inf`` (forbidden pair) is allowed, NaN and < 0 are not."""
    dims = msg.layout.dim
    if len(dims) != 2 or dims[0].label != 'agents' or dims[1].label != 'tasks':
        raise RejectedInput('wrong_layout', 'expected dims labelled agents, tasks')
    n, m = dims[0].size, dims[1].size
    if (n_agents is not None and n != n_agents) or (n_tasks is not None and m != n_tasks):
        raise RejectedInput('wrong_size', f'{n}x{m}, expected {n_agents}x{n_tasks}')
    if len(msg.data) != n * m or msg.layout.data_offset != 0:
        raise RejectedInput('wrong_size', f'{len(msg.data)} values for {n}x{m}')
    costs = np.asarray(msg.data, dtype=float).reshape(n, m)
    if np.isnan(costs).any():
        raise RejectedInput('nan_cost')
    if (costs < 0).any():
        raise RejectedInput('negative_cost')
    return costs


def status_msg(status: np.ndarray) -> UInt8MultiArray:
    msg = UInt8MultiArray()
    msg.layout.dim = [MultiArrayDimension(label='tasks', size=len(status), stride=len(status))]
    msg.data = bytes(np.asarray(status, dtype=np.uint8).tolist())
    return msg


def status_from_msg(msg: UInt8MultiArray, n_tasks=None) -> np.ndarray:
    """Status per task; an empty ``layout.dim`` is accepted, else the one dim ``tasks``."""
    status = np.frombuffer(bytes(msg.data), dtype=np.uint8).astype(np.int64)
    dims = msg.layout.dim
    if msg.layout.data_offset != 0 or (dims and (len(dims) != 1 or dims[0].label != 'tasks'
                                                 or dims[0].size != len(status))):
        raise RejectedInput('wrong_layout', 'expected one dim labelled tasks')
    if n_tasks is not None and len(status) != n_tasks:
        raise RejectedInput('wrong_size', f'{len(status)} statuses, expected {n_tasks}')
    if (status > CANCELLED).any():
        raise RejectedInput('status_out_of_range')
    return status


def operator_state_from_msg(msg, n_agents=None, agents=None):
    """Return the ``operator/state`` JSON (std_msgs/String) as an ``OperatorState``.

    :param agents: the receiver's agent names: the state's must be the same, in the same order.
    :raises RejectedInput: ``malformed_state`` (not the task server's JSON), ``wrong_agents``
        (another fleet size than ``n_agents``, or other names or order than ``agents``).
    """
    try:
        state, names, _ = parse_state_message(msg.data)
    except ValueError as exc:
        raise RejectedInput('malformed_state', str(exc)) from None
    if n_agents is not None and len(names) != n_agents:
        raise RejectedInput('wrong_agents', f'{len(names)} agents, expected {n_agents}')
    if agents is not None and agents_mismatch(names, agents):
        raise RejectedInput('wrong_agents', agents_mismatch(names, agents))
    return state


def agents_mismatch(theirs, ours) -> str:
    """Say how the task server's agent names differ from this node's ('' when they do not)."""
    theirs, ours = [str(a) for a in theirs], [str(a) for a in ours]
    if theirs == ours:
        return ''
    return (f"the task server's agents {theirs} are not this planner's {ours} (the same names "
            f'in the same order): allocations, by agent index, would name the wrong robots')


def state_agents(msg) -> list | None:
    """Return the agent names of an ``operator/state`` message, or None when it is malformed."""
    try:
        return parse_state_message(msg.data)[1]
    except ValueError:
        return None


def allocation_msg(alloc) -> Int32MultiArray:
    msg = Int32MultiArray()
    alloc = [int(a) for a in alloc]
    msg.layout.dim = [MultiArrayDimension(label='agents', size=len(alloc), stride=len(alloc))]
    msg.data = alloc
    return msg


def allocation_from_msg(msg: Int32MultiArray, n_agents: int, n_tasks=None) -> np.ndarray:
    """Task index per agent (-1 = none); unknown tasks/agents and dual allocations are rejected.

    An empty ``layout.dim`` is accepted (a hand-written message); otherwise it must be the one
    dimension ``agents`` of :func:`allocation_msg`. ``n_tasks=None`` (an agent, which does not
    know the task count) only rejects indices below -1.
    """
    alloc = np.asarray(msg.data, dtype=np.int64)
    dims = msg.layout.dim
    if msg.layout.data_offset != 0 or (dims and (len(dims) != 1 or dims[0].label != 'agents'
                                                 or dims[0].size != len(alloc))):
        raise RejectedInput('wrong_layout', 'expected one dim labelled agents')
    if len(alloc) != n_agents:
        raise RejectedInput('unknown_agent', f'{len(alloc)} entries for {n_agents} agents')
    if ((alloc < -1) | (alloc >= (np.iinfo(np.int64).max if n_tasks is None else n_tasks))).any():
        raise RejectedInput('unknown_task', f'{alloc.tolist()} with {n_tasks} tasks')
    taken = alloc[alloc >= 0]
    if len(np.unique(taken)) != len(taken):
        raise RejectedInput('dual_allocation', f'{alloc.tolist()}')
    return alloc
