"""
What each loop message holds: the names and the field values, from the nodes' arrays.

Written once here and shared by both paths of a loop message: the message objects
of :mod:`snake_ros.transport.messages` and the CDR bytes of
:mod:`snake_ros.transport.encode` are made from these same values, so the two cannot
disagree on a name, a split of the state or a quaternion. Link 1 is the tail, link N
the head; joint i joins links i and i + 1 and ``joint_i`` is phi_i = theta_{i+1} -
theta_i [rad] (docs/physics.md). Planar poses lie in the z = 0 plane,
rotated about z by the yaw, counter-clockwise positive.
"""

import functools
import math
from typing import List, Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike

from .convert import yaw_to_quaternion


# --- names -------------------------------------------------------------------------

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


# --- field values ------------------------------------------------------------------

def model_state_fields(x: ArrayLike, model: str, n_links: int) -> tuple:
    """
    Return the ``model_state`` JointState fields of a plant state.

    Parameters
    ----------
    x : array_like, shape (2N + 4,)
        The plant state: positions (N + 2), then velocities (N + 2); see
        :func:`state_names`. complex (4): theta [rad], p [m], thetadot [rad/s],
        pdot [m/s]; simplified (7): phi [m], theta [rad], p [m], v_phi [m/s],
        v_theta [rad/s], v_t, v_n [m/s].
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


def joint_state_fields(phi: ArrayLike, phidot: ArrayLike, effort: ArrayLike,
                       n_joints: Optional[int] = None) -> tuple:
    """
    Return the ``joint_states`` JointState fields: (names, position, velocity, effort).

    Parameters
    ----------
    phi : array_like, shape (N - 1,)
        Joint angles phi_i = theta_{i+1} - theta_i [rad], counter-clockwise positive.
    phidot : array_like, shape (N - 1,)
        Joint rates [rad/s].
    effort : array_like, shape (N - 1,)
        Applied joint torques u of (4) [N m] (or empty); u_i > 0 drives phi_i up.
    n_joints : int, optional
        N - 1 for the names; default ``len(phi)``.

    Returns
    -------
    tuple
        ``joint_names(n_joints)``, ``phi``, ``phidot``, ``effort``.

    """
    return joint_names(len(phi) if n_joints is None else n_joints), phi, phidot, effort


def command_fields(u: ArrayLike) -> tuple:
    """
    Return the ``joint_commands`` JointState fields: (names, position, velocity, effort).

    Parameters
    ----------
    u : array_like, shape (N - 1,)
        Joint torques u of (4) [N m] (or the joint forces of (7) [N]); u_i acts +u_i on
        link i + 1 and -u_i on link i, so u_i > 0 drives phi_i up.

    Returns
    -------
    tuple
        ``joint_names(len(u))``, empty position and velocity, ``u``.

    """
    return joint_names(len(u)), (), (), u


def references_fields(refs: Tuple[ArrayLike, ArrayLike, ArrayLike]) -> tuple:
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
        Rotation about z [rad], counter-clockwise from x seen from +z.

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
        Angular velocity about z [rad/s], counter-clockwise positive.

    Returns
    -------
    tuple of 6 float
        (vx, vy, 0, 0, 0, wz): linear, then angular.

    """
    return float(vx), float(vy), 0.0, 0.0, 0.0, float(wz)


def link_pose_values(positions: ArrayLike, yaws: ArrayLike
                     ) -> List[Tuple[float, float, float, float]]:
    """
    Return the link poses of ``link_poses``: (x, y, qz, qw) per link.

    Parameters
    ----------
    positions : array_like, shape (N, 2)
        The links' centres of mass [m], tail (link 1) first.
    yaws : array_like, shape (N,)
        The link angles theta_i [rad] to the x axis, counter-clockwise positive.

    Returns
    -------
    list of tuple of 4 float
        Position and the z, w of the quaternion of theta_i (``math.sin``, ``math.cos``
        of theta_i / 2; x = y = z = 0 and qx = qy = 0 in the messages).

    """
    sin, cos = math.sin, math.cos
    return [(px, py, sin(0.5 * yaw), cos(0.5 * yaw)) for (px, py), yaw in zip(
        np.asarray(positions, float).tolist(), np.asarray(yaws, float).tolist())]
