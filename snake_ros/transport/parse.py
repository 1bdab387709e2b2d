"""
Checked arrays from inbound loop messages: states, commands, references and poses.

Every check of an inbound loop message is here, once: the message-object parsers
(``*_from_msg``) hand the fields to the checks (``model_state_from_arrays``,
``command_from_effort``, ``references_from_points``), and the CDR decoders of
:mod:`snake_ros.transport.decode` hand them the fields read from bytes, so a bad
message is rejected for the same reason on either path. A failed check raises
:class:`~snake_ros.transport.convert.ConversionError`, never anything else; stamps
come back as integer nanoseconds.
"""

from typing import Sequence, Tuple

from geometry_msgs.msg import PoseStamped
import numpy as np
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from .convert import ConversionError, NS, stamp_to_ns
from ..core.kernels import all_finite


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
        Stamp [ns] and x = [position, velocity], shape (2 len(position),): the plant
        state of (4) or (7) (SI units, radians), as :func:`~.fields.state_names`
        names it.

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
        Stamp [ns] and u, shape (N - 1,): joint torques of (4) [N m] (forces of (7)
        [N]); u_i > 0 drives phi_i up.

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
        time_from_start; the three references of (9)-(11) [rad, rad/s, rad/s^2]
        with one row per point, shape (H, N - 1).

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
