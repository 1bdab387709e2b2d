"""
The loop messages as message objects, from the nodes' arrays.

For a node on an intra-process bus (its local subscribers take objects, not bytes)
and as the reference of the serialised path (:mod:`snake_ros.transport.encode` is
checked against ``serialize_message`` of these). What each message holds comes from
:mod:`snake_ros.transport.fields`. The per-period messages are built by the
constructor-free builders of :mod:`snake_ros.transport._fast_msgs` where those agree
with the generated constructors (:data:`PUBLIC_BUILDERS`), else by the constructors.
Stamps are integer nanoseconds; units SI and radians (REP 103).
"""

import array
import math
from typing import Optional, Tuple

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import (Point, Pose, PoseArray, PoseStamped, Quaternion, Twist,
                               TwistStamped, Vector3)
from nav_msgs.msg import Path as NavPath
import numpy as np
from numpy.typing import ArrayLike
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from . import _fast_msgs
from .convert import NS, ns_to_stamp
from .fields import (command_fields, joint_state_fields, link_pose_values, model_state_fields,
                     pose_values, references_fields, twist_values)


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
        sin(yaw / 2), cos(yaw / 2) of the rotation about z by yaw [rad],
        counter-clockwise positive.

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
    vx, vy, wz : float
        Velocity along x and y [m/s], and the yaw rate [rad/s] (counter-clockwise
        positive).

    Returns
    -------
    geometry_msgs.msg.Twist

    """
    return _build.planar_twist(vx, vy, wz)


def model_state_msg(ns: int, x: ArrayLike, model: str, n_links: int, frame_id: str = 'world'
                    ) -> JointState:
    """
    Return the full plant state ``x`` as a ``sensor_msgs/JointState`` (``model_state``).

    Parameters
    ----------
    ns : int
        Stamp [ns].
    x : array_like, shape (2N + 4,)
        The plant state of (4) or (7), positions then velocities [SI, rad]; see
        :func:`~.fields.model_state_fields`.
    model : {'complex', 'simplified'}
        The plant model (the names, :func:`~.fields.state_names`).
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


def joint_state_msg(ns: int, phi: ArrayLike, phidot: ArrayLike, effort: ArrayLike,
                    n_joints: Optional[int] = None) -> JointState:
    """
    ``joint_states``: position phi [rad], velocity phidot [rad/s], effort u [N m].

    Parameters
    ----------
    ns : int
        Stamp [ns].
    phi, phidot, effort : array_like, shape (N - 1,)
        Joint angles [rad], rates [rad/s] and applied torques u of (4) [N m] (effort
        may be empty); see :func:`~.fields.joint_state_fields` for the signs.
    n_joints : int, optional
        N - 1 for the names; default ``len(phi)``.

    Returns
    -------
    sensor_msgs.msg.JointState
        Frame ``''``, names ``joint_1`` .. ``joint_{N-1}``.

    """
    return _build.joint_state(ns, '', *joint_state_fields(phi, phidot, effort, n_joints))


def command_msg(ns: int, u: ArrayLike) -> JointState:
    """
    ``joint_commands``: a JointState with effort = u, stamped with the answered state's stamp.

    Parameters
    ----------
    ns : int
        Stamp of the state the command answers [ns].
    u : array_like, shape (N - 1,)
        Joint torques u of (4) [N m] (or forces of (7) [N]); u_i > 0 drives phi_i up.

    Returns
    -------
    sensor_msgs.msg.JointState
        Frame ``''``, names ``joint_1`` .. ``joint_{N-1}``, empty position and velocity.

    """
    return _build.joint_state(ns, '', *command_fields(u))


def references_msg(ns: int, refs: Tuple[ArrayLike, ArrayLike, ArrayLike], step_ns: int = 0
                   ) -> JointTrajectory:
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
        Position [m] (``cm_pose``: the CM p).
    yaw : float
        Rotation about z [rad], counter-clockwise from x (``cm_pose``: the heading
        theta_bar, the mean link angle).

    Returns
    -------
    geometry_msgs.msg.PoseStamped
        The pose of :func:`~.fields.pose_values`.

    """
    px, py, _, _, _, qz, qw = pose_values(x, y, yaw)
    return _build.pose_stamped(ns, frame_id, _build.planar_pose(px, py, qz, qw))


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
        Linear velocity [m/s] in ``frame_id`` (``cm_velocity``: pdot in the world frame).
    wz : float
        Angular velocity about z [rad/s], counter-clockwise positive (``cm_velocity``:
        the turn rate, d theta_bar / dt).

    Returns
    -------
    geometry_msgs.msg.TwistStamped
        The twist of :func:`~.fields.twist_values`.

    """
    vx, vy, _, _, _, wz = twist_values(vx, vy, wz)
    return _build.twist_stamped(ns, frame_id, _build.planar_twist(vx, vy, wz))


def pose_array_msg(ns: int, frame_id: str, positions: ArrayLike, yaws: ArrayLike
                   ) -> PoseArray:
    """
    ``geometry_msgs/PoseArray`` of the link CMs and link angles (``link_poses``).

    Parameters
    ----------
    ns : int
        Stamp [ns].
    frame_id : str
        The header's frame.
    positions : array_like, shape (N, 2)
        The links' centres of mass (X_i, Y_i) [m], tail (link 1) first.
    yaws : array_like, shape (N,)
        The link angles theta_i [rad], counter-clockwise from x.

    Returns
    -------
    geometry_msgs.msg.PoseArray
        One pose per link (:func:`~.fields.link_pose_values`).

    """
    pose = _build.planar_pose
    return _build.pose_array(ns, frame_id, [
        pose(px, py, qz, qw) for px, py, qz, qw in link_pose_values(positions, yaws)])


def path_msg(ns: int, frame_id: str, points: ArrayLike) -> NavPath:
    """
    Return the ``nav_msgs/Path`` through the waypoints ``points`` (``guidance/path``).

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
