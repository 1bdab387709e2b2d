"""
The loop messages as CDR bytes, from the nodes' arrays: what a node publishes raw.

Each encoder here is the serialised twin of a builder of
:mod:`snake_ros.transport.messages` (``clock`` of ``clock_msg``, ``pose`` of
``pose_msg`` ...): the same parameters, the same field values
(:mod:`snake_ros.transport.fields`) in :mod:`snake_ros.transport.cdr`'s layouts, and
the bytes ``serialize_message`` writes of the builder's message (checked at import
by :mod:`snake_ros.transport.wire`). A node swaps the one for the other
(:class:`~snake_ros.transport.wire.Codec`), so each encoder takes its parameters and
their documentation from its builder (:func:`~snake_ros.transport.twins.encoder_of`,
which refuses an encoder whose parameters differ). :class:`ComplexOutputs` writes the
simulator's four outputs in one go.
"""

import array
import struct
from typing import Optional, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike
from std_msgs.msg import Header

from . import cdr, display, messages
from .convert import NS
from .fields import (command_fields, joint_names, joint_state_fields, link_pose_values,
                     model_state_fields, pose_values, references_fields, twist_values)
from .outputs import output_size, output_values
from .twins import encoder_of
from ..core import complex_model, kernels

_stamp = struct.Struct('<iI')


def _sec_nsec(ns):
    return divmod(int(ns), NS)


# --- the loop messages ---------------------------------------------------------------

@encoder_of(messages.clock_msg)
def clock(ns: int) -> bytes:
    """``rosgraph_msgs/Clock`` at ``ns``, serialised."""
    return cdr.encode_clock(*_sec_nsec(ns))


@encoder_of(messages.model_state_msg)
def model_state(ns: int, x: ArrayLike, model: str, n_links: int, frame_id: str = 'world'
                ) -> bytes:
    """Return the full plant state ``x`` as a serialised ``sensor_msgs/JointState``."""
    return cdr.encode_joint_state(*_sec_nsec(ns), frame_id,
                                  *model_state_fields(x, model, n_links))


@encoder_of(messages.joint_state_msg)
def joint_state(ns: int, phi: ArrayLike, phidot: ArrayLike, effort: ArrayLike,
                n_joints: Optional[int] = None) -> bytes:
    """``joint_states`` (phi [rad], phidot [rad/s], u [N m]), serialised."""
    return cdr.encode_joint_state(*_sec_nsec(ns), '',
                                  *joint_state_fields(phi, phidot, effort, n_joints))


@encoder_of(messages.command_msg)
def command(ns: int, u: ArrayLike) -> bytes:
    """``joint_commands`` (effort = u), serialised."""
    return cdr.encode_joint_state(*_sec_nsec(ns), '', *command_fields(u))


@encoder_of(messages.references_msg)
def references(ns: int, refs: Tuple[ArrayLike, ArrayLike, ArrayLike], step_ns: int = 0
               ) -> bytes:
    """(9)-(11) as a serialised ``trajectory_msgs/JointTrajectory``."""
    names, phi, phid, phidd = references_fields(refs)
    points = [(phi[j], phid[j], phidd[j], (), *divmod(j * int(step_ns), NS))
              for j in range(len(phi))]
    return cdr.encode_trajectory(*_sec_nsec(ns), '', names, points)


@encoder_of(messages.pose_msg)
def pose(ns: int, frame_id: str, x: float, y: float, yaw: float) -> bytes:
    """``geometry_msgs/PoseStamped`` at (x, y) with yaw, serialised."""
    return cdr.encode_pose_stamped(*_sec_nsec(ns), frame_id, pose_values(x, y, yaw))


@encoder_of(messages.twist_msg)
def twist(ns: int, frame_id: str, vx: float, vy: float, wz: float) -> bytes:
    """``geometry_msgs/TwistStamped`` (vx, vy, wz), serialised."""
    return cdr.encode_twist_stamped(*_sec_nsec(ns), frame_id, twist_values(vx, vy, wz))


@encoder_of(messages.pose_array_msg)
def pose_array(ns: int, frame_id: str, positions: ArrayLike, yaws: ArrayLike) -> bytes:
    """``geometry_msgs/PoseArray`` of the link CMs and link angles, serialised."""
    values = []
    for px, py, qz, qw in link_pose_values(positions, yaws):
        values += (px, py, 0.0, 0.0, 0.0, qz, qw)
    return cdr.encode_pose_array(*_sec_nsec(ns), frame_id, array.array('d', values))


# --- display_node's messages ------------------------------------------------------------

@encoder_of(display.robot_markers)
def robot_markers(header: Header, link_positions: ArrayLike, thetas: ArrayLike,
                  link_length: float, trail: Sequence = (), path: Optional[Sequence] = None
                  ) -> bytes:
    """Serialise the robot's ``visualization_msgs/MarkerArray`` (the points as one array)."""
    values = [v[:7] + (None if v[7] is None else display.points_xyz(v[7]),)
              for v in display.marker_values(link_positions, thetas, link_length, trail, path)]
    stamp = header.stamp
    return cdr.encode_marker_array(stamp.sec, stamp.nanosec, header.frame_id, values)


@encoder_of(display.odometry)
def odometry(header: Header, child_frame: str, cm: ArrayLike, heading: float,
             cm_velocity: ArrayLike, turn_rate: float) -> bytes:
    """``nav_msgs/Odometry`` of the CM, serialised."""
    pose, twist = display.odometry_values(cm, heading, cm_velocity, turn_rate)
    stamp = header.stamp
    return cdr.encode_odometry(stamp.sec, stamp.nanosec, header.frame_id, child_frame, pose,
                               twist)


# --- the simulator's four outputs in one go ----------------------------------------------

class ComplexOutputs:
    """
    joint_states, cm_pose, cm_velocity and link_poses of a complex-model state, serialised.

    Two compiled passes (:func:`snake_ros.core.kernels.measure_complex`, then
    :func:`snake_ros.transport.outputs.output_values`) write every double; the bytes
    between them (header, names, counts, padding) are made once for the robot's size
    and ``frame_id`` (:func:`~snake_ros.transport.cdr.stamped_layout`). The result is
    what :func:`joint_state`, :func:`pose`, :func:`twist` and :func:`pose_array` write
    from :meth:`Plant.measure`, byte for byte (the tests compare it with rclpy's
    serialisation of those messages), in a sixth of the time of ``Plant.measure`` and
    those four (``benchmarks/bench_transport.py``: 6.2-7.1x, N = 10).

    Parameters
    ----------
    n_links : int
        N.
    half_length : float
        l = L / 2 [m].
    frame_id : str
        Frame of cm_pose, cm_velocity and link_poses (joint_states has none).

    """

    def __init__(self, n_links: int, half_length: float, frame_id: str):
        n, nj = n_links, n_links - 1
        self.n_links = n
        self.frame_id = frame_id
        self._kt = complex_model.scaled_kt(n, half_length)
        self._scratch = np.empty(5 * n + 4)
        self._out = np.empty(output_size(n))
        # per message: the bytes after the stamp, then (glue, first, end byte of its run)
        b = 8 * nj
        head, glues = cdr.stamped_layout('', [(nj, nj)] * 3, joint_names(nj))
        self._layouts = [(head, tuple(zip(glues, (0, b, 2 * b), (b, 2 * b, 3 * b))))]
        start = 3 * b
        for length, count in ((7, None), (6, None), (7 * n, n)):  # pose, twist, poses
            head, (glue,) = cdr.stamped_layout(frame_id, [(length, count)])
            self._layouts.append((head, ((glue, start, start + 8 * length),)))
            start += 8 * length

    def encode(self, ns: int, x: np.ndarray, u: np.ndarray) -> tuple:
        """
        Return (joint_states, cm_pose, cm_velocity, link_poses) bytes at stamp ``ns``.

        Parameters
        ----------
        ns : int
            Stamp [ns].
        x : numpy.ndarray, shape (2N + 4,)
            The state of the complex model (4): theta [rad], p [m], thetadot [rad/s],
            pdot [m/s].
        u : numpy.ndarray, shape (N - 1,)
            The applied joint torques u of (4) [N m] (the joint_states effort).

        Returns
        -------
        tuple of 4 bytes
            The serialised messages, as :func:`joint_state`, :func:`pose`,
            :func:`twist` and :func:`pose_array` write them.

        """
        kernels.measure_complex(x, self.n_links, self._kt, self._scratch)
        output_values(self._scratch, self.n_links, u, self._out)
        values = self._out.tobytes()
        start = cdr.ENCAPSULATION + _stamp.pack(*_sec_nsec(ns))
        out = []
        for head, runs in self._layouts:
            parts = [start, head]
            for glue, lo, hi in runs:
                parts += (glue, values[lo:hi])
            out.append(b''.join(parts))
        return tuple(out)
