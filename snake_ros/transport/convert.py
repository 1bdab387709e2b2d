"""
Message objects from the nodes' arrays, and arrays (checked) from message objects.

Pure functions: no node, no context needed. Times on the wire are
``builtin_interfaces/Time``; internally they are integer nanoseconds (exact,
hashable) so that stamps can be matched in lockstep. Units are SI and radians
(REP 103); planar poses lie in the z = 0 plane and rotate about z.

What each loop message holds is written once, in the ``*_fields`` functions
(:func:`model_state_fields`, :func:`joint_state_fields`, :func:`command_fields`,
:func:`references_fields`, :func:`pose_values`, :func:`twist_values`,
:func:`link_pose_values`); the message objects here and the CDR bytes of
:mod:`snake_ros.transport.wire` are both made from them. The per-period messages
are built by the constructor-free builders of :mod:`snake_ros.transport._fast_msgs`
where those agree with the generated constructors (:data:`PUBLIC_BUILDERS`), else
by the constructors.
"""

import array
import functools
import json
import math
from typing import Mapping, Sequence, Tuple

from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import (Point, Pose, PoseArray, PoseStamped, Quaternion, Twist,
                               TwistStamped, Vector3)
from nav_msgs.msg import Path as NavPath
import numpy as np
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header, String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from . import _fast_msgs
from ..core.kernels import all_finite

NS = 1_000_000_000
"""Nanoseconds in a second."""


class ConversionError(ValueError):
    """A message that cannot be turned into a valid command, state or reference."""


# --- times, angles, names ----------------------------------------------------------

def ns_to_stamp(ns: int) -> Time:
    """
    Integer nanoseconds to ``builtin_interfaces/Time``.

    Parameters
    ----------
    ns : int
        Time [ns], not negative.

    Returns
    -------
    builtin_interfaces.msg.Time
        ``sec = ns // 10^9``, ``nanosec = ns % 10^9``.

    """
    sec, nanosec = divmod(int(ns), NS)
    return Time(sec=sec, nanosec=nanosec)


def stamp_to_ns(stamp: Time) -> int:
    """
    ``builtin_interfaces/Time`` (or ``Duration``) to integer nanoseconds.

    Parameters
    ----------
    stamp : builtin_interfaces.msg.Time
        ``sec`` [s] and ``nanosec`` [ns].

    Returns
    -------
    int
        ``sec * 10^9 + nanosec`` [ns].

    """
    return int(stamp.sec) * NS + int(stamp.nanosec)


def ns_to_sec(ns: int) -> float:
    """
    Integer nanoseconds to seconds.

    Parameters
    ----------
    ns : int
        Time [ns].

    Returns
    -------
    float
        Time [s].

    """
    return int(ns) / NS


def sec_to_ns(t: float) -> int:
    """
    Seconds to integer nanoseconds (rounded to the nearest).

    Parameters
    ----------
    t : float
        Time [s].

    Returns
    -------
    int
        Time [ns].

    """
    return int(round(float(t) * NS))


def yaw_to_quaternion(yaw: float) -> Tuple[float, float, float, float]:
    """
    Rotation about z by ``yaw`` as a unit quaternion.

    Parameters
    ----------
    yaw : float
        Angle [rad], counter-clockwise seen from +z.

    Returns
    -------
    tuple of 4 float
        (x, y, z, w) = (0, 0, sin(yaw / 2), cos(yaw / 2)).

    """
    return 0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw)


def quaternion_to_yaw(q: Quaternion) -> float:
    """
    Yaw of a ``geometry_msgs/Quaternion``: its rotation about z.

    Parameters
    ----------
    q : geometry_msgs.msg.Quaternion
        Any object with ``x``, ``y``, ``z``, ``w``.

    Returns
    -------
    float
        Yaw [rad] in [-pi, pi] (:func:`yaw_of`).

    """
    return yaw_of(q.x, q.y, q.z, q.w)


def yaw_of(x: float, y: float, z: float, w: float) -> float:
    """
    Yaw of the quaternion (x, y, z, w): atan2(2 (w z + x y), 1 - 2 (y^2 + z^2)).

    Parameters
    ----------
    x, y, z, w : float
        A unit quaternion.

    Returns
    -------
    float
        Yaw [rad] in [-pi, pi].

    """
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def wrap_angle(a: float) -> float:
    """
    Wrap an angle to [-pi, pi).

    Parameters
    ----------
    a : float
        Angle [rad].

    Returns
    -------
    float
        ``a`` plus a multiple of 2 pi, in [-pi, pi) [rad].

    """
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@functools.lru_cache(maxsize=64)
def joint_names(n_joints: int) -> Tuple[str, ...]:
    """
    Names of the joints: ``joint_1`` .. ``joint_{N-1}``.

    Parameters
    ----------
    n_joints : int
        N - 1.

    Returns
    -------
    tuple of str
        The same (cached) tuple for the same ``n_joints``.

    """
    return tuple(f'joint_{i + 1}' for i in range(n_joints))


@functools.lru_cache(maxsize=64)
def state_names(model: str, n_links: int) -> Tuple[str, ...]:
    """
    Names of the ``model_state`` entries (positions; the velocities are their rates).

    Parameters
    ----------
    model : {'complex', 'simplified'}
        The plant model.
    n_links : int
        N.

    Returns
    -------
    tuple of str
        complex: theta_1..theta_N, p_x, p_y (velocity = thetadot, pdot, world
        frame). simplified: phi_1..phi_{N-1}, theta, p_x, p_y (velocity = v_phi,
        v_theta, and for p_x, p_y the robot-frame v_t, v_n, as in the state of
        (7)). The same (cached) tuple for the same arguments.

    """
    if model == 'complex':
        return tuple(f'theta_{i + 1}' for i in range(n_links)) + ('p_x', 'p_y')
    return tuple(f'phi_{i + 1}' for i in range(n_links - 1)) + ('theta', 'p_x', 'p_y')


# --- what the loop messages hold (shared with transport.wire) ----------------------

def model_state_fields(x, model: str, n_links: int) -> tuple:
    """
    Return the ``model_state`` JointState fields of a plant state.

    Parameters
    ----------
    x : array_like, shape (2N + 4,)
        The plant state: positions (N + 2), then velocities (N + 2); see
        :func:`state_names`.
    model : {'complex', 'simplified'}
        The plant model.
    n_links : int
        N.

    Returns
    -------
    tuple
        (names, position, velocity, effort): ``state_names(model, n_links)``,
        ``x[:N + 2]``, ``x[N + 2:]`` (float arrays) and an empty effort.

    """
    x = np.asarray(x, float)
    half = n_links + 2
    return state_names(model, n_links), x[:half], x[half:], ()


def joint_state_fields(phi, phidot, effort, n_joints: int = None) -> tuple:
    """
    Return the ``joint_states`` JointState fields: (names, position, velocity, effort).

    Parameters
    ----------
    phi : array_like, shape (N - 1,)
        Joint angles [rad].
    phidot : array_like, shape (N - 1,)
        Joint rates [rad/s].
    effort : array_like, shape (N - 1,)
        Applied joint torques u [N m] (or empty).
    n_joints : int, optional
        N - 1 for the names; default ``len(phi)``.

    Returns
    -------
    tuple
        ``joint_names(n_joints)``, ``phi``, ``phidot``, ``effort``.

    """
    return joint_names(len(phi) if n_joints is None else n_joints), phi, phidot, effort


def command_fields(u) -> tuple:
    """
    Return the ``joint_commands`` JointState fields: (names, position, velocity, effort).

    Parameters
    ----------
    u : array_like, shape (N - 1,)
        Joint torques [N m] (or joint forces [N]).

    Returns
    -------
    tuple
        ``joint_names(len(u))``, empty position and velocity, ``u``.

    """
    return joint_names(len(u)), (), (), u


def references_fields(refs) -> tuple:
    """
    Return the ``joint_references`` fields: (names, phi_ref, phidot_ref, phiddot_ref).

    Parameters
    ----------
    refs : tuple of 3 array_like
        phi_ref [rad], phidot_ref [rad/s], phiddot_ref [rad/s^2] of (9)-(11), each of
        shape (N - 1,) for one point or (H, N - 1) for H points.

    Returns
    -------
    tuple
        ``joint_names(N - 1)`` and the three references as float arrays of shape
        (H, N - 1), one row per trajectory point.

    """
    phi, phid, phidd = (np.atleast_2d(np.asarray(r, float)) for r in refs)
    return joint_names(phi.shape[1]), phi, phid, phidd


def pose_values(x: float, y: float, yaw: float) -> Tuple[float, ...]:
    """
    Return a planar ``geometry_msgs/Pose`` as its 7 doubles, in field order.

    Parameters
    ----------
    x, y : float
        Position [m].
    yaw : float
        Rotation about z [rad].

    Returns
    -------
    tuple of 7 float
        (x, y, 0, 0, 0, sin(yaw / 2), cos(yaw / 2)): position, then the quaternion.

    """
    _, _, qz, qw = yaw_to_quaternion(float(yaw))
    return float(x), float(y), 0.0, 0.0, 0.0, qz, qw


def twist_values(vx: float, vy: float, wz: float) -> Tuple[float, ...]:
    """
    Return a planar ``geometry_msgs/Twist`` as its 6 doubles, in field order.

    Parameters
    ----------
    vx, vy : float
        Linear velocity [m/s].
    wz : float
        Angular velocity about z [rad/s].

    Returns
    -------
    tuple of 6 float
        (vx, vy, 0, 0, 0, wz): linear, then angular.

    """
    return float(vx), float(vy), 0.0, 0.0, 0.0, float(wz)


def link_pose_values(positions, yaws) -> list:
    """
    Return the link poses of ``link_poses``: (x, y, qz, qw) per link.

    Parameters
    ----------
    positions : array_like, shape (N, 2)
        The links' centres of mass [m].
    yaws : array_like, shape (N,)
        The link angles theta_i [rad].

    Returns
    -------
    list of tuple of 4 float
        Position and the z, w of the quaternion of theta_i (``math.sin``, ``math.cos``
        of theta_i / 2; x = y = z = 0 and qx = qy = 0 in the messages).

    """
    sin, cos = math.sin, math.cos
    return [(px, py, sin(0.5 * yaw), cos(0.5 * yaw)) for (px, py), yaw in zip(
        np.asarray(positions, float).tolist(), np.asarray(yaws, float).tolist())]


# --- builders with the generated constructors (the public path) --------------------

def _doubles(values):
    """``array.array('d')`` of ``values`` (the type the generated setters store)."""
    return array.array('d', np.asarray(values, float).tobytes())


def _header(ns, frame_id):
    return Header(stamp=ns_to_stamp(ns), frame_id=frame_id)


def _clock(ns):
    return Clock(clock=ns_to_stamp(ns))


def _joint_state(ns, frame_id, names, position, velocity, effort):
    return JointState(header=_header(ns, frame_id), name=list(names),
                      position=_doubles(position), velocity=_doubles(velocity),
                      effort=_doubles(effort))


def _trajectory(ns, names, phi, phid, phidd, step_ns):
    points = []
    for j in range(len(phi)):
        sec, nanosec = divmod(j * step_ns, NS)
        points.append(JointTrajectoryPoint(
            positions=_doubles(phi[j]), velocities=_doubles(phid[j]),
            accelerations=_doubles(phidd[j]),
            time_from_start=Duration(sec=sec, nanosec=nanosec)))
    return JointTrajectory(header=_header(ns, ''), joint_names=list(names), points=points)


def _planar_pose(x, y, qz, qw):
    return Pose(position=Point(x=x, y=y, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=qz,
                                                                        w=qw))


def _planar_twist(vx, vy, wz):
    return Twist(linear=Vector3(x=vx, y=vy, z=0.0), angular=Vector3(x=0.0, y=0.0, z=wz))


def _pose_stamped(ns, frame_id, pose):
    return PoseStamped(header=_header(ns, frame_id), pose=pose)


def _twist_stamped(ns, frame_id, twist):
    return TwistStamped(header=_header(ns, frame_id), twist=twist)


def _pose_array(ns, frame_id, poses):
    return PoseArray(header=_header(ns, frame_id), poses=poses)


PUBLIC_BUILDERS = {'clock': _clock, 'joint_state': _joint_state, 'trajectory': _trajectory,
                   'planar_pose': _planar_pose, 'planar_twist': _planar_twist,
                   'pose_stamped': _pose_stamped, 'twist_stamped': _twist_stamped,
                   'pose_array': _pose_array}
"""The per-period messages' builders with the generated constructors, by name."""

_build = _fast_msgs.choose(PUBLIC_BUILDERS)  # the ones in use (see _fast_msgs)


# --- the loop messages -------------------------------------------------------------

def clock_msg(ns: int) -> Clock:
    """
    ``rosgraph_msgs/Clock`` at ``ns``.

    Parameters
    ----------
    ns : int
        Sim time [ns].

    Returns
    -------
    rosgraph_msgs.msg.Clock

    """
    return _build.clock(ns)


def planar_pose(x: float, y: float, qz: float, qw: float) -> Pose:
    """
    ``geometry_msgs/Pose`` at (x, y, 0) rotated about z by the quaternion (0, 0, qz, qw).

    Parameters
    ----------
    x, y : float
        Position [m].
    qz, qw : float
        sin(yaw / 2), cos(yaw / 2) of the rotation about z.

    Returns
    -------
    geometry_msgs.msg.Pose

    """
    return _build.planar_pose(x, y, qz, qw)


def planar_twist(vx: float, vy: float, wz: float) -> Twist:
    """
    ``geometry_msgs/Twist``: linear (vx, vy, 0) [m/s], angular (0, 0, wz) [rad/s].

    Parameters
    ----------
    vx, vy : float
        Linear velocity [m/s].
    wz : float
        Angular velocity about z [rad/s].

    Returns
    -------
    geometry_msgs.msg.Twist

    """
    return _build.planar_twist(vx, vy, wz)


def model_state_msg(ns: int, x, model: str, n_links: int, frame_id: str = 'world'
                    ) -> JointState:
    """
    Return the full plant state ``x`` as a ``sensor_msgs/JointState`` (``model_state``).

    Parameters
    ----------
    ns : int
        Stamp [ns].
    x : array_like, shape (2N + 4,)
        The plant state; see :func:`model_state_fields`.
    model : {'complex', 'simplified'}
        The plant model (the names, :func:`state_names`).
    n_links : int
        N.
    frame_id : str
        The header's frame.

    Returns
    -------
    sensor_msgs.msg.JointState
        position = x[:N + 2], velocity = x[N + 2:], effort empty.

    """
    return _build.joint_state(ns, frame_id, *model_state_fields(x, model, n_links))


def model_state_from_msg(msg: JointState) -> Tuple[int, np.ndarray]:
    """
    (stamp, plant state) of a ``model_state`` message.

    Parameters
    ----------
    msg : sensor_msgs.msg.JointState
        A ``model_state`` message.

    Returns
    -------
    tuple of (int, numpy.ndarray)
        Stamp [ns] and x = [position, velocity], shape (2 len(position),).

    Raises
    ------
    ConversionError
        If positions and velocities differ in length, have fewer than 3 entries or
        are not finite.

    """
    return model_state_from_arrays(stamp_to_ns(msg.header.stamp), msg.position, msg.velocity)


def model_state_from_arrays(ns: int, pos: Sequence[float], vel: Sequence[float]
                            ) -> Tuple[int, np.ndarray]:
    """
    (ns, x = [pos, vel]) with the checks of :func:`model_state_from_msg`.

    Parameters
    ----------
    ns : int
        Stamp [ns].
    pos, vel : sequence of float
        The message's position and velocity (same length n >= 3).

    Returns
    -------
    tuple of (int, numpy.ndarray)
        ``ns`` and x, shape (2n,).

    Raises
    ------
    ConversionError
        As :func:`model_state_from_msg`.

    """
    n = len(pos)
    if len(vel) != n or n < 3:
        raise ConversionError(f'model_state needs equal position/velocity sizes >= 3, got '
                              f'{n} and {len(vel)}')
    x = np.empty(2 * n)
    x[:n] = pos
    x[n:] = vel
    if not all_finite(x):
        raise ConversionError('model_state is not finite')
    return ns, x


def joint_state_msg(ns: int, phi, phidot, effort, n_joints: int = None) -> JointState:
    """
    ``joint_states``: position phi [rad], velocity phidot [rad/s], effort u [N m].

    Parameters
    ----------
    ns : int
        Stamp [ns].
    phi, phidot, effort : array_like, shape (N - 1,)
        See :func:`joint_state_fields`.
    n_joints : int, optional
        N - 1 for the names; default ``len(phi)``.

    Returns
    -------
    sensor_msgs.msg.JointState
        Frame ``''``, names ``joint_1`` .. ``joint_{N-1}``.

    """
    return _build.joint_state(ns, '', *joint_state_fields(phi, phidot, effort, n_joints))


def command_msg(ns: int, u) -> JointState:
    """
    ``joint_commands``: a JointState with effort = u, stamped with the answered state's stamp.

    Parameters
    ----------
    ns : int
        Stamp of the state the command answers [ns].
    u : array_like, shape (N - 1,)
        Joint torques [N m] (or forces [N]).

    Returns
    -------
    sensor_msgs.msg.JointState
        Frame ``''``, names ``joint_1`` .. ``joint_{N-1}``, empty position and velocity.

    """
    return _build.joint_state(ns, '', *command_fields(u))


def command_from_msg(msg: JointState, n_joints: int) -> Tuple[int, np.ndarray]:
    """
    (stamp, u) of a ``joint_commands`` message.

    Parameters
    ----------
    msg : sensor_msgs.msg.JointState
        A ``joint_commands`` message.
    n_joints : int
        N - 1, the expected number of efforts.

    Returns
    -------
    tuple of (int, numpy.ndarray)
        Stamp [ns] and u [N m], shape (N - 1,).

    Raises
    ------
    ConversionError
        If effort does not have ``n_joints`` entries or is not finite.

    """
    return command_from_effort(stamp_to_ns(msg.header.stamp), msg.effort, n_joints)


def command_from_effort(ns: int, effort: Sequence[float], n_joints: int
                        ) -> Tuple[int, np.ndarray]:
    """
    (ns, u = a copy of ``effort``) with the checks of :func:`command_from_msg`.

    Parameters
    ----------
    ns : int
        Stamp [ns].
    effort : sequence of float
        The message's effort [N m].
    n_joints : int
        N - 1.

    Returns
    -------
    tuple of (int, numpy.ndarray)
        ``ns`` and u, shape (N - 1,).

    Raises
    ------
    ConversionError
        As :func:`command_from_msg`.

    """
    u = np.array(effort, float)
    if u.shape != (n_joints,):
        raise ConversionError(f'command has {u.size} efforts, expected {n_joints}')
    if not all_finite(u):
        raise ConversionError('command is not finite (NaN or inf)')
    return ns, u


def references_msg(ns: int, refs, step_ns: int = 0) -> JointTrajectory:
    """
    (9)-(11) as ``trajectory_msgs/JointTrajectory``: one point, or one per tick ahead.

    Parameters
    ----------
    ns : int
        Sim time of the first point [ns], the header stamp.
    refs : tuple of 3 array_like
        phi_ref [rad], phidot_ref [rad/s], phiddot_ref [rad/s^2], each of shape
        (N-1,) for one point, or (H, N-1) for H points.
    step_ns : int
        Point j has time_from_start j * ``step_ns`` [ns] (0 for one point): it holds
        the references of sim time ``ns + j * step_ns``.

    Returns
    -------
    trajectory_msgs.msg.JointTrajectory
        Frame ``''``, names ``joint_1`` .. ``joint_{N-1}``, empty efforts.

    """
    return _build.trajectory(ns, *references_fields(refs), int(step_ns))


def references_from_msg(msg: JointTrajectory) -> Tuple[tuple, tuple]:
    """
    (stamps, (phi_ref, phidot_ref, phiddot_ref)) of a ``joint_references`` message.

    Parameters
    ----------
    msg : trajectory_msgs.msg.JointTrajectory
        A ``joint_references`` message.

    Returns
    -------
    tuple
        ``stamps``: the sim time of every point [ns], header stamp plus its
        time_from_start; the three references [rad, rad/s, rad/s^2] with one row per
        point, shape (H, N - 1).

    Raises
    ------
    ConversionError
        See :func:`references_from_points`.

    """
    return references_from_points(stamp_to_ns(msg.header.stamp), [
        (pt.positions, pt.velocities, pt.accelerations,
         pt.time_from_start.sec * NS + pt.time_from_start.nanosec) for pt in msg.points])


def references_from_points(ns: int, points: Sequence[tuple]) -> Tuple[tuple, tuple]:
    """
    Return (stamps, (phi, phidot, phiddot)) of reference points.

    The checks of a ``joint_references`` message, in this order: at least one
    point; in every point equal, non-empty positions, velocities and
    accelerations, the same size in all points; time_from_start not negative
    and rising from point to point; every value finite.

    Parameters
    ----------
    ns : int
        The header stamp [ns].
    points : sequence of tuple
        (positions, velocities, accelerations, time_from_start [ns]) per point.

    Returns
    -------
    tuple
        As :func:`references_from_msg`.

    Raises
    ------
    ConversionError
        For the first check that fails.

    """
    if not points:
        raise ConversionError('references need at least one point')
    n = len(points[0][0])
    last = -1
    for positions, velocities, accelerations, offset in points:
        if not (len(positions) == len(velocities) == len(accelerations) > 0):
            raise ConversionError('references need equal, non-empty positions, velocities and '
                                  'accelerations')
        if len(positions) != n:
            raise ConversionError('references points differ in size')
        if offset <= last:
            raise ConversionError('references time_from_start must not be negative and must '
                                  'rise from point to point')
        last = offset
    refs = np.empty((3, len(points), n))
    for j, (positions, velocities, accelerations, _) in enumerate(points):
        refs[0, j], refs[1, j], refs[2, j] = positions, velocities, accelerations
    if not all_finite(refs):
        raise ConversionError('references are not finite')
    return tuple(ns + p[3] for p in points), (refs[0], refs[1], refs[2])


def pose_msg(ns: int, frame_id: str, x: float, y: float, yaw: float) -> PoseStamped:
    """
    ``geometry_msgs/PoseStamped`` at (x, y) with yaw (``cm_pose``).

    Parameters
    ----------
    ns : int
        Stamp [ns].
    frame_id : str
        The header's frame.
    x, y : float
        Position [m].
    yaw : float
        Rotation about z [rad].

    Returns
    -------
    geometry_msgs.msg.PoseStamped
        The pose of :func:`pose_values`.

    """
    px, py, _, _, _, qz, qw = pose_values(x, y, yaw)
    return _build.pose_stamped(ns, frame_id, _build.planar_pose(px, py, qz, qw))


def pose_from_msg(msg: PoseStamped) -> tuple:
    """
    (stamp, x, y, orientation) of a ``geometry_msgs/PoseStamped``.

    Parameters
    ----------
    msg : geometry_msgs.msg.PoseStamped
        Any pose.

    Returns
    -------
    tuple
        Stamp [ns], x [m], y [m], orientation (x, y, z, w).

    """
    p, q = msg.pose.position, msg.pose.orientation
    return stamp_to_ns(msg.header.stamp), p.x, p.y, (q.x, q.y, q.z, q.w)


def twist_msg(ns: int, frame_id: str, vx: float, vy: float, wz: float) -> TwistStamped:
    """
    ``geometry_msgs/TwistStamped``: linear (vx, vy) in ``frame_id``, angular z (``cm_velocity``).

    Parameters
    ----------
    ns : int
        Stamp [ns].
    frame_id : str
        The header's frame (the frame of the linear velocity).
    vx, vy : float
        Linear velocity [m/s].
    wz : float
        Angular velocity about z [rad/s].

    Returns
    -------
    geometry_msgs.msg.TwistStamped
        The twist of :func:`twist_values`.

    """
    vx, vy, _, _, _, wz = twist_values(vx, vy, wz)
    return _build.twist_stamped(ns, frame_id, _build.planar_twist(vx, vy, wz))


def pose_array_msg(ns: int, frame_id: str, positions, yaws) -> PoseArray:
    """
    ``geometry_msgs/PoseArray`` of the link CMs and link angles (``link_poses``).

    Parameters
    ----------
    ns : int
        Stamp [ns].
    frame_id : str
        The header's frame.
    positions : array_like, shape (N, 2)
        The links' centres of mass [m].
    yaws : array_like, shape (N,)
        The link angles theta_i [rad].

    Returns
    -------
    geometry_msgs.msg.PoseArray
        One pose per link (:func:`link_pose_values`).

    """
    pose = _build.planar_pose
    return _build.pose_array(ns, frame_id, [
        pose(px, py, qz, qw) for px, py, qz, qw in link_pose_values(positions, yaws)])


# --- the other messages ------------------------------------------------------------

def path_msg(ns: int, frame_id: str, points) -> NavPath:
    """
    ``nav_msgs/Path`` through the waypoints ``points`` (``guidance/path``).

    Parameters
    ----------
    ns : int
        Stamp [ns] of the path and of every pose.
    frame_id : str
        The frame of the path and of every pose.
    points : array_like, shape (k, 2)
        Waypoints (x, y) [m]; k = 0 gives an empty path (no path).

    Returns
    -------
    nav_msgs.msg.Path
        One pose per waypoint at (x, y, 0), yawed along the segment that starts
        there (the last one along the last segment, a single one at yaw 0).

    """
    pts = [(float(x), float(y)) for x, y in points]
    yaws = [math.atan2(b[1] - a[1], b[0] - a[0]) for a, b in zip(pts[:-1], pts[1:])]
    yaws.append(yaws[-1] if yaws else 0.0)
    return NavPath(header=_header(ns, frame_id),
                   poses=[pose_msg(ns, frame_id, x, y, yaw) for (x, y), yaw in zip(pts, yaws)])


def float_array_msg(values: Sequence[float]) -> Float64MultiArray:
    """
    ``std_msgs/Float64MultiArray`` holding ``values`` (no layout).

    Parameters
    ----------
    values : sequence of float
        The data.

    Returns
    -------
    std_msgs.msg.Float64MultiArray

    """
    return Float64MultiArray(data=[float(v) for v in values])


def json_msg(data: Mapping) -> String:
    """
    ``std_msgs/String`` with ``data`` as compact, key-sorted JSON.

    Parameters
    ----------
    data : mapping
        JSON-serialisable values.

    Returns
    -------
    std_msgs.msg.String

    """
    return String(data=json.dumps(data, sort_keys=True, separators=(',', ':')))


def json_from_msg(msg: String) -> dict:
    """
    Return the mapping of a JSON ``std_msgs/String``.

    Parameters
    ----------
    msg : std_msgs.msg.String
        A JSON object.

    Returns
    -------
    dict

    Raises
    ------
    ConversionError
        If the text is not JSON, or not a JSON object.

    """
    try:
        data = json.loads(msg.data)
    except ValueError:
        raise ConversionError('not JSON') from None
    if not isinstance(data, dict):
        raise ConversionError('JSON is not an object')
    return data


def diagnostic_status(name: str, hardware_id: str, level: int, message: str,
                      values: Mapping) -> DiagnosticStatus:
    """
    ``diagnostic_msgs/DiagnosticStatus`` with ``values`` as key/values.

    Parameters
    ----------
    name, hardware_id, message : str
        The status's fields.
    level : int
        ``DiagnosticStatus.OK`` (0), ``WARN`` (1), ``ERROR`` (2) or ``STALE`` (3).
    values : mapping
        Keys and values, each written with ``str``.

    Returns
    -------
    diagnostic_msgs.msg.DiagnosticStatus

    """
    return DiagnosticStatus(level=bytes([int(level)]), name=name, message=message,
                            hardware_id=hardware_id,
                            values=[KeyValue(key=str(k), value=str(v))
                                    for k, v in values.items()])
