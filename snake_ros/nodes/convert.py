"""
Pure conversions between core arrays and ROS messages (no node, no context needed).

Times on the wire are ``builtin_interfaces/Time``; internally they are integer
nanoseconds (exact, hashable) so that stamps can be matched in lockstep.
"""

import functools
import json
import math

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, Pose, PoseArray, PoseStamped, Quaternion, TwistStamped
import numpy as np
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

NS = 1_000_000_000


class ConversionError(ValueError):
    """A message that cannot be turned into a valid command, state or reference."""


def ns_to_stamp(ns):
    """Integer nanoseconds to ``builtin_interfaces/Time``."""
    ns = int(ns)
    return Time(sec=ns // NS, nanosec=ns % NS)


def stamp_to_ns(stamp):
    """``builtin_interfaces/Time`` to integer nanoseconds."""
    return int(stamp.sec) * NS + int(stamp.nanosec)


def ns_to_sec(ns):
    """Integer nanoseconds to seconds [s] (float)."""
    return int(ns) / NS


def sec_to_ns(t):
    """Seconds [s] to integer nanoseconds (rounded)."""
    return int(round(float(t) * NS))


def yaw_to_quaternion(yaw):
    """Rotation about z by ``yaw`` [rad] as (x, y, z, w)."""
    return 0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw)


def quaternion_to_yaw(q):
    """Yaw [rad] of a ``geometry_msgs/Quaternion`` (rotation about z)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def wrap_angle(a):
    """Wrap an angle [rad] to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@functools.lru_cache(maxsize=64)
def _joint_names(n_joints):
    return tuple(f'joint_{i + 1}' for i in range(n_joints))


def joint_names(n_joints):
    """``joint_1`` .. ``joint_{N-1}`` (a new list)."""
    return list(_joint_names(n_joints))


def state_names(model, n_links):
    """
    Names of the ``model_state`` entries (positions; velocities are their rates).

    complex: theta_1..theta_N, p_x, p_y (velocity = thetadot, pdot, world frame).
    simplified: phi_1..phi_{N-1}, theta, p_x, p_y (velocity = v_phi, v_theta, and
    for p_x, p_y the robot-frame v_t, v_n, as in the state of (7)).
    """
    return list(_state_names(model, n_links))


@functools.lru_cache(maxsize=64)
def _state_names(model, n_links):
    if model == 'complex':
        return tuple(f'theta_{i + 1}' for i in range(n_links)) + ('p_x', 'p_y')
    return tuple(f'phi_{i + 1}' for i in range(n_links - 1)) + ('theta', 'p_x', 'p_y')


def clock_msg(ns):
    """``rosgraph_msgs/Clock`` at ``ns``."""
    return Clock(clock=ns_to_stamp(ns))


def model_state_msg(ns, x, model, n_links, frame_id='world'):
    """
    Convert the full plant state ``x`` (2N + 4) to ``sensor_msgs/JointState``.

    position = x[:N + 2], velocity = x[N + 2:], effort empty.
    """
    x = np.asarray(x, float)
    half = n_links + 2
    msg = JointState()
    msg.header.stamp = ns_to_stamp(ns)
    msg.header.frame_id = frame_id
    msg.name = state_names(model, n_links)
    msg.position = x[:half].tolist()
    msg.velocity = x[half:].tolist()
    return msg


def model_state_from_msg(msg):
    """
    (stamp ns, state x) of a ``model_state`` message.

    Raises
    ------
    ConversionError
        If positions and velocities differ in length or are not finite.

    """
    pos = np.asarray(msg.position, float)
    vel = np.asarray(msg.velocity, float)
    if pos.shape != vel.shape or pos.size < 3:
        raise ConversionError(f'model_state needs equal position/velocity sizes >= 3, got '
                              f'{pos.size} and {vel.size}')
    x = np.concatenate([pos, vel])
    if not np.isfinite(x).all():
        raise ConversionError('model_state is not finite')
    return stamp_to_ns(msg.header.stamp), x


def joint_state_msg(ns, phi, phidot, effort, n_joints=None):
    """``joint_states``: position phi [rad], velocity phidot [rad/s], effort u [N m]."""
    msg = JointState()
    msg.header.stamp = ns_to_stamp(ns)
    msg.name = joint_names(len(phi) if n_joints is None else n_joints)
    msg.position = np.asarray(phi, float).tolist()
    msg.velocity = np.asarray(phidot, float).tolist()
    msg.effort = np.asarray(effort, float).tolist()
    return msg


def command_msg(ns, u):
    """``joint_commands``: JointState with effort = u [N m] (or [N]), stamp = answered state."""
    msg = JointState()
    msg.header.stamp = ns_to_stamp(ns)
    msg.name = joint_names(len(u))
    msg.effort = np.asarray(u, float).tolist()
    return msg


def command_from_msg(msg, n_joints):
    """
    (stamp ns, u) of a ``joint_commands`` message.

    Raises
    ------
    ConversionError
        If effort does not have ``n_joints`` entries or is not finite.

    """
    u = np.asarray(msg.effort, float)
    if u.shape != (n_joints,):
        raise ConversionError(f'command has {u.size} efforts, expected {n_joints}')
    if not np.isfinite(u).all():
        raise ConversionError('command is not finite (NaN or inf)')
    return stamp_to_ns(msg.header.stamp), u


def references_msg(ns, refs):
    """
    (9)-(11) as ``trajectory_msgs/JointTrajectory`` with one point.

    positions phi_ref [rad], velocities [rad/s], accelerations [rad/s^2];
    header.stamp = the sim time the references are for; time_from_start = 0.
    """
    phi, phid, phidd = (np.asarray(r, float) for r in refs)
    msg = JointTrajectory()
    msg.header.stamp = ns_to_stamp(ns)
    msg.joint_names = joint_names(phi.size)
    pt = JointTrajectoryPoint()
    pt.positions = phi.tolist()
    pt.velocities = phid.tolist()
    pt.accelerations = phidd.tolist()
    msg.points = [pt]
    return msg


def references_from_msg(msg):
    """
    (stamp ns, (phi_ref, phidot_ref, phiddot_ref)) of a ``joint_references`` message.

    Raises
    ------
    ConversionError
        Without exactly one point with equal-sized finite fields.

    """
    if len(msg.points) != 1:
        raise ConversionError(f'references need one point, got {len(msg.points)}')
    pt = msg.points[0]
    refs = tuple(np.asarray(v, float) for v in (pt.positions, pt.velocities, pt.accelerations))
    if not (refs[0].shape == refs[1].shape == refs[2].shape) or refs[0].size == 0:
        raise ConversionError('references need equal, non-empty positions, velocities and '
                              'accelerations')
    if not all(np.isfinite(r).all() for r in refs):
        raise ConversionError('references are not finite')
    return stamp_to_ns(msg.header.stamp), refs


def pose_msg(ns, frame_id, x, y, yaw):
    """``geometry_msgs/PoseStamped`` at (x, y) [m] with yaw [rad]."""
    msg = PoseStamped()
    msg.header.stamp = ns_to_stamp(ns)
    msg.header.frame_id = frame_id
    msg.pose.position.x = float(x)
    msg.pose.position.y = float(y)
    q = yaw_to_quaternion(float(yaw))
    (msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z,
     msg.pose.orientation.w) = q
    return msg


def twist_msg(ns, frame_id, vx, vy, wz):
    """``geometry_msgs/TwistStamped``: linear (vx, vy) [m/s] in ``frame_id``, angular z [rad/s]."""
    msg = TwistStamped()
    msg.header.stamp = ns_to_stamp(ns)
    msg.header.frame_id = frame_id
    msg.twist.linear.x = float(vx)
    msg.twist.linear.y = float(vy)
    msg.twist.angular.z = float(wz)
    return msg


def _slow_planar_pose(x, y, qz, qw):
    p = Pose()
    p.position.x, p.position.y = x, y
    p.orientation.z, p.orientation.w = qz, qw
    return p


_new = object.__new__


def _fast_planar_pose(x, y, qz, qw):
    # the generated __init__ builds a default Point and Quaternion for every field, even
    # when given one, and imports them on each call: 6 us a pose, against 1 us here
    pt = _new(Point)
    pt._x, pt._y, pt._z = x, y, 0.0
    q = _new(Quaternion)
    q._x, q._y, q._z, q._w = 0.0, 0.0, qz, qw
    p = _new(Pose)
    p._position, p._orientation = pt, q
    if _CHECK_SLOT:
        pt._check_fields = q._check_fields = p._check_fields = False
    return p


def _choose_planar_pose():
    """Return the fast constructor if the message classes have the slots it fills and agree."""
    expected = {Point: {'_x', '_y', '_z'}, Quaternion: {'_x', '_y', '_z', '_w'},
                Pose: {'_position', '_orientation'}}
    try:
        if not all(set(cls.__slots__) - {'_check_fields'} == slots
                   for cls, slots in expected.items()):
            return _slow_planar_pose
        sample = (0.25, -1.5, math.sin(0.3), math.cos(0.3))
        fast = _fast_planar_pose(*sample)
        if fast == _slow_planar_pose(*sample) and repr(fast) == repr(_slow_planar_pose(*sample)):
            return _fast_planar_pose
    except Exception:  # noqa: B902 - any surprise in generated code: the plain path
        pass
    return _slow_planar_pose


_CHECK_SLOT = '_check_fields' in Pose.__slots__
planar_pose = _choose_planar_pose()
planar_pose.__doc__ = """
``geometry_msgs/Pose`` at (x, y, 0) [m] rotated about z by quaternion (0, 0, qz, qw).

Bypasses the generated constructor when the message classes have exactly the
slots it fills and the result equals the constructor's (checked at import).
"""


def pose_array_msg(ns, frame_id, positions, yaws):
    """``geometry_msgs/PoseArray`` of the link CMs, shape (N, 2) [m], and link angles [rad]."""
    msg = PoseArray()
    msg.header.stamp = ns_to_stamp(ns)
    msg.header.frame_id = frame_id
    msg.poses = [planar_pose(px, py, *yaw_to_quaternion(yaw)[2:]) for (px, py), yaw in zip(
        np.asarray(positions, float).tolist(), np.asarray(yaws, float).tolist())]
    return msg


def float_array_msg(values):
    """``std_msgs/Float64MultiArray`` holding ``values`` (no layout)."""
    return Float64MultiArray(data=[float(v) for v in values])


def json_msg(data):
    """``std_msgs/String`` with ``data`` as compact, key-sorted JSON."""
    return String(data=json.dumps(data, sort_keys=True, separators=(',', ':')))


def json_from_msg(msg):
    """Return the mapping of a JSON ``std_msgs/String``; raise ConversionError otherwise."""
    try:
        data = json.loads(msg.data)
    except ValueError:
        raise ConversionError('not JSON') from None
    if not isinstance(data, dict):
        raise ConversionError('JSON is not an object')
    return data


def diagnostic_status(name, hardware_id, level, message, values):
    """``diagnostic_msgs/DiagnosticStatus`` with ``values`` (mapping) as key/values."""
    return DiagnosticStatus(level=bytes([int(level)]), name=name, message=message,
                            hardware_id=hardware_id,
                            values=[KeyValue(key=str(k), value=str(v))
                                    for k, v in values.items()])
