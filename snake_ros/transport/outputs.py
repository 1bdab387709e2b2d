"""
The simulator's outputs in ROS field order: one compiled pass over a measurement.

:func:`output_values` writes every double of the simulator's four output messages
(``joint_states``, ``cm_pose``, ``cm_velocity``, ``link_poses``) in the order the
messages hold them, from the sensor measurement of a complex-model state
(:func:`snake_ros.core.kernels.measure_complex`);
:class:`snake_ros.transport.encode.ComplexOutputs` puts the fixed bytes (header, names,
counts, padding) between the runs.

The measurement is an argument, not computed here: numba's cache of a kernel is
invalidated only by a change of the file that defines it, so a kernel here that
called ``measure_complex`` (in another file) would keep a stale compiled copy of it
after ``measure_complex`` changes. Calling the two kernels one after the other instead
of one fused kernel changed :class:`~snake_ros.transport.encode.ComplexOutputs`'s encode
by less than the noise (interleaved in one process, N = 4, 10, 20, on a loaded 2-core
machine: best times 15.0, 12.7, 10.1 us fused against 14.0, 12.4, 9.8 us split, and
+0.2 to +0.8 us in a second session).
"""

import math

import numba as nb
import numpy as np


def output_size(n_links: int) -> int:
    """
    Length of :func:`output_values`'s ``out``: 3 (N - 1) + 13 + 7 N.

    Parameters
    ----------
    n_links : int
        N, the number of links.

    Returns
    -------
    int

    """
    return 3 * (n_links - 1) + 13 + 7 * n_links


@nb.njit(cache=True)
def output_values(measurement: np.ndarray, n: int, u: np.ndarray, out: np.ndarray) -> None:
    """
    Fill ``out`` with the simulator's output doubles in the order of the messages' fields.

    Parameters
    ----------
    measurement : numpy.ndarray, shape (5N + 4,)
        What :func:`snake_ros.core.kernels.measure_complex` writes: phi (N - 1)
        [rad], phidot (N - 1) [rad/s], theta (N) [rad], link CM x (N) and y (N) [m],
        heading [rad], turn rate [rad/s], CM p (2) [m], CM velocity pdot (2) [m/s].
    n : int
        N, the number of links.
    u : numpy.ndarray, shape (N - 1,)
        The applied joint torques [N m].
    out : numpy.ndarray, shape (3 (N - 1) + 13 + 7 N,)
        Receives, in this order: a JointState's position phi, velocity phidot and
        effort u (N - 1 each); the CM pose (p_x, p_y, 0, then the quaternion
        (0, 0, sin(h / 2), cos(h / 2)) of the heading h); the CM twist
        (pdot_x, pdot_y, 0, 0, 0, turn rate); each link's pose (X_i, Y_i, 0,
        quaternion of theta_i). SI units and radians (REP 103).

    """
    m = measurement
    nj = n - 1
    for i in range(2 * nj):
        out[i] = m[i]
    for i in range(nj):
        out[2 * nj + i] = u[i]
    bx = 2 * nj + n
    by = bx + n
    o = 3 * nj
    heading = m[by + n]
    pose = (m[by + n + 2], m[by + n + 3], 0.0, 0.0, 0.0,
            math.sin(0.5 * heading), math.cos(0.5 * heading))
    twist = (m[by + n + 4], m[by + n + 5], 0.0, 0.0, 0.0, m[by + n + 1])
    for i in range(7):
        out[o + i] = pose[i]
    for i in range(6):
        out[o + 7 + i] = twist[i]
    o += 13
    for i in range(n):
        theta = m[2 * nj + i]
        link = (m[bx + i], m[by + i], 0.0, 0.0, 0.0,
                math.sin(0.5 * theta), math.cos(0.5 * theta))
        for j in range(7):
            out[o + 7 * i + j] = link[j]
