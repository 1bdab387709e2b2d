"""
Display messages from the plant's measurements: RViz/Foxglove markers and odometry.

Frames (REP 105): odometry is ``odom`` -> ``base_link``. The simulator's world frame
is an inertial frame in which the CM pose is exact (no drift), so the odom pose is the
world pose; ``base_link`` is the snake's CM frame: origin at the CM p, x axis along
the mean link angle theta_bar (the heading of ``cm_pose``), z up. The markers are in
the frame of ``cm_pose`` and ``link_poses`` (``world``), so that a viewer without a
TF tree shows them over those topics.

Markers (namespaces of one ``visualization_msgs/MarkerArray``):

* ``links``: one CUBE per link, centred at the link's CM, yawed by theta_i, of
  length L = 2 l (``link_length``), width L / 4;
* ``head``: a SPHERE at the head end of link N (link 1 is the tail);
* ``trail``: a LINE_STRIP of the CM positions shown so far (bounded);
* ``path``: a LINE_STRIP through the waypoints of a ``nav_msgs/Path``.
"""

import math
from typing import Optional, Sequence

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from nav_msgs.msg import Odometry
from numpy.typing import ArrayLike
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

LINK_COLOR = ColorRGBA(r=0.2, g=0.6, b=0.25, a=1.0)
HEAD_COLOR = ColorRGBA(r=0.9, g=0.2, b=0.1, a=1.0)
TRAIL_COLOR = ColorRGBA(r=0.2, g=0.4, b=0.9, a=0.8)
PATH_COLOR = ColorRGBA(r=0.95, g=0.7, b=0.1, a=0.9)


def _yaw_quaternion(q, yaw):
    q.x = q.y = 0.0
    q.z = math.sin(0.5 * yaw)
    q.w = math.cos(0.5 * yaw)


def _marker(header, ns, mid, kind, color):
    m = Marker()
    m.header = header
    m.ns = ns
    m.id = mid
    m.type = kind
    m.action = Marker.ADD
    m.color = color
    m.pose.orientation.w = 1.0
    m.lifetime = Duration()  # 0: until replaced
    return m


def robot_markers(header: Header, link_positions: ArrayLike, thetas: ArrayLike,
                  link_length: float, trail: Sequence = (), path: Optional[Sequence] = None
                  ) -> MarkerArray:
    """
    Return the MarkerArray of the robot (see the module docstring).

    Parameters
    ----------
    header : std_msgs.msg.Header
        Stamp (sim time) and frame of every marker.
    link_positions : array_like, shape (N, 2)
        Link CMs [m], tail (link 1) first.
    thetas : array_like, shape (N,)
        Link angles theta_i [rad] (counter-clockwise from x).
    link_length : float
        Full link length L = 2 l [m].
    trail : sequence of (x, y) or of geometry_msgs/Point
        CM positions [m], oldest first; fewer than two draw nothing (the marker is deleted).
    path : sequence of (x, y), optional
        Waypoints [m]; None: no path marker (an existing one is deleted).

    Returns
    -------
    visualization_msgs.msg.MarkerArray

    """
    out = MarkerArray()
    width = 0.25 * link_length
    n = len(thetas)
    for i in range(n):
        m = _marker(header, 'links', i, Marker.CUBE, LINK_COLOR)
        m.pose.position.x = float(link_positions[i][0])
        m.pose.position.y = float(link_positions[i][1])
        _yaw_quaternion(m.pose.orientation, float(thetas[i]))
        m.scale.x, m.scale.y, m.scale.z = float(link_length), width, width
        out.markers.append(m)
    head = _marker(header, 'head', 0, Marker.SPHERE, HEAD_COLOR)
    th = float(thetas[-1])
    head.pose.position.x = float(link_positions[-1][0]) + 0.5 * link_length * math.cos(th)
    head.pose.position.y = float(link_positions[-1][1]) + 0.5 * link_length * math.sin(th)
    head.scale.x = head.scale.y = head.scale.z = 1.6 * width
    out.markers.append(head)
    out.markers.append(_line(header, 'trail', trail, TRAIL_COLOR, 0.2 * width))
    if path is None:
        gone = _marker(header, 'path', 0, Marker.LINE_STRIP, PATH_COLOR)
        gone.action = Marker.DELETE
        out.markers.append(gone)
    else:
        out.markers.append(_line(header, 'path', path, PATH_COLOR, 0.3 * width))
    return out


def point(xy: Sequence[float]) -> Point:
    """
    Return a ``geometry_msgs/Point`` at (x, y, 0).

    Parameters
    ----------
    xy : sequence of 2 float
        (x, y) [m].

    Returns
    -------
    geometry_msgs.msg.Point

    """
    return Point(x=float(xy[0]), y=float(xy[1]), z=0.0)


def _line(header, ns, points, color, width):
    m = _marker(header, ns, 0, Marker.LINE_STRIP, color)
    if len(points) < 2:
        m.action = Marker.DELETE
        return m
    m.scale.x = float(width)
    m.points = [p if isinstance(p, Point) else point(p) for p in points]
    return m


def odometry(header: Header, child_frame: str, cm: ArrayLike, heading: float,
             cm_velocity: ArrayLike, turn_rate: float) -> Odometry:
    """
    Return the nav_msgs/Odometry of the CM.

    Parameters
    ----------
    header : std_msgs.msg.Header
        Stamp and the odom frame.
    child_frame : str
        The CM frame (``base_link``).
    cm : array_like, shape (2,)
        CM position p [m] in the odom frame.
    heading : float
        theta_bar [rad], the mean link angle: the yaw of the CM frame,
        counter-clockwise from the odom x axis.
    cm_velocity : array_like, shape (2,)
        CM velocity [m/s] in the odom frame; rotated into the child frame
        (``twist`` is in ``child_frame_id``, as nav_msgs/Odometry defines it).
    turn_rate : float
        theta_bar dot [rad/s], counter-clockwise positive.

    Returns
    -------
    nav_msgs.msg.Odometry
        Covariances zero (a simulator's exact state).

    """
    msg = Odometry()
    msg.header = header
    msg.child_frame_id = child_frame
    msg.pose.pose.position.x = float(cm[0])
    msg.pose.pose.position.y = float(cm[1])
    _yaw_quaternion(msg.pose.pose.orientation, float(heading))
    c, s = math.cos(heading), math.sin(heading)
    vx, vy = float(cm_velocity[0]), float(cm_velocity[1])
    msg.twist.twist.linear.x = c * vx + s * vy
    msg.twist.twist.linear.y = -s * vx + c * vy
    msg.twist.twist.angular.z = float(turn_rate)
    return msg
