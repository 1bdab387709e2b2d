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

import collections
import math
from typing import List, Optional, Sequence, Tuple

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from nav_msgs.msg import Odometry
import numpy as np
from numpy.typing import ArrayLike
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray


def _rgba(*values):
    """Colour (r, g, b, a) as the float32 values the message carries."""
    return tuple(float(v) for v in np.array(values, dtype=np.float32))


LINK_RGBA = _rgba(0.2, 0.6, 0.25, 1.0)
HEAD_RGBA = _rgba(0.9, 0.2, 0.1, 1.0)
TRAIL_RGBA = _rgba(0.2, 0.4, 0.9, 0.8)
PATH_RGBA = _rgba(0.95, 0.7, 0.1, 0.9)
_COLORS = {rgba: ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
           for rgba in (LINK_RGBA, HEAD_RGBA, TRAIL_RGBA, PATH_RGBA)}
LINK_COLOR, HEAD_COLOR, TRAIL_COLOR, PATH_COLOR = _COLORS.values()
_IDENTITY = (0.0, 0.0, 0.0, 1.0)  # quaternion (x, y, z, w)
_ORIGIN = (0.0, 0.0, 0.0) + _IDENTITY  # pose (x, y, z, qx, qy, qz, qw)

MarkerValues = Tuple[str, int, int, int, Tuple[float, ...], Tuple[float, float, float],
                     Tuple[float, float, float, float], Optional[Sequence]]
"""One marker's fields: (ns, id, type, action, pose (x, y, z, qx, qy, qz, qw) [m],
scale [m], color (r, g, b, a), points or None); every other field is the message's
default (lifetime 0, not frame-locked, no colours, texture, text or mesh)."""


class Trail:
    """
    The CM trail: the newest ``maxlen`` points (x, y, 0) [m], oldest first.

    Held in one float64 array, so that the serialised MarkerArray takes the points
    as bytes whatever their number (:func:`points_xyz`; gathering 2000 points from
    Python tuples takes 0.46 ms here). The ``geometry_msgs/Point`` objects of the
    object path are made once :meth:`points` is first asked, then one per
    :meth:`append`.

    Parameters
    ----------
    maxlen : int
        Points kept (at least 1); an append beyond it drops the oldest.
    points : array_like, shape (K, 2) or (K, 3), optional
        Initial points [m], oldest first; only the newest ``maxlen`` are kept.

    """

    __slots__ = ('maxlen', '_buf', '_start', '_n', '_points')

    def __init__(self, maxlen: int, points: ArrayLike = ()):
        self.maxlen = max(1, int(maxlen))
        self._buf = np.zeros((min(2 * self.maxlen, 64), 3))
        self._start = self._n = 0
        self._points = None  # a deque of Point once asked for
        initial = np.asarray(points, dtype=float)
        for p in initial.reshape(len(initial), -1)[-self.maxlen:] if initial.size else ():
            self.append(p)

    def __len__(self):
        return self._n

    def append(self, xy: Sequence[float]) -> None:
        """
        Add the newest point, dropping the oldest if there are ``maxlen``.

        Parameters
        ----------
        xy : sequence of float
            (x, y) [m]; a third entry is ignored (z = 0).

        Returns
        -------
        None

        """
        x, y = float(xy[0]), float(xy[1])
        end = self._start + self._n
        if end == len(self._buf):  # no room at the end: grow, or move the points to the front
            keep = self._buf[self._start:end].copy()
            if len(self._buf) < 2 * self.maxlen:
                self._buf = np.zeros((min(2 * len(self._buf), 2 * self.maxlen), 3))
            self._buf[:self._n] = keep
            self._start, end = 0, self._n
        self._buf[end, 0] = x
        self._buf[end, 1] = y
        if self._n < self.maxlen:
            self._n += 1
        else:
            self._start += 1
        if self._points is not None:
            self._points.append(Point(x=x, y=y, z=0.0))

    def clear(self) -> None:
        """
        Remove every point.

        Returns
        -------
        None

        """
        self._start = self._n = 0
        if self._points is not None:
            self._points.clear()

    def xyz(self) -> np.ndarray:
        """
        Return the points, oldest first.

        Returns
        -------
        numpy.ndarray, shape (len(self), 3)
            (x, y, 0) [m], a view that is valid until the next :meth:`append`.

        """
        return self._buf[self._start:self._start + self._n]

    def points(self) -> Sequence[Point]:
        """
        Return the points as ``geometry_msgs/Point`` objects, oldest first.

        Returns
        -------
        collections.deque of geometry_msgs.msg.Point
            Kept up to date by every later :meth:`append` (one object each).

        """
        if self._points is None:
            self._points = collections.deque(
                (Point(x=float(x), y=float(y), z=0.0) for x, y, _ in self.xyz()),
                maxlen=self.maxlen)
        return self._points


def _yaw_pose(x, y, yaw):
    return (x, y, 0.0, 0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


def _line_values(ns, points, rgba, width):
    if points is None or len(points) < 2:
        return (ns, 0, Marker.LINE_STRIP, Marker.DELETE, _ORIGIN, (0.0, 0.0, 0.0), rgba, None)
    return (ns, 0, Marker.LINE_STRIP, Marker.ADD, _ORIGIN, (float(width), 0.0, 0.0), rgba,
            points)


def marker_values(link_positions: ArrayLike, thetas: ArrayLike, link_length: float,
                  trail: Sequence = (), path: Optional[Sequence] = None
                  ) -> List[MarkerValues]:
    """
    Return the field values of the robot's markers: the one source of both encodings.

    Parameters
    ----------
    link_positions : array_like, shape (N, 2)
        Link CMs [m], tail (link 1) first.
    thetas : array_like, shape (N,)
        Link angles theta_i [rad] (counter-clockwise from x).
    link_length : float
        Full link length L = 2 l [m].
    trail : Trail or sequence of (x, y) or of geometry_msgs/Point
        CM positions [m], oldest first; fewer than two draw nothing (the marker is deleted).
    path : sequence of (x, y), optional
        Waypoints [m]; None: no path marker (an existing one is deleted).

    Returns
    -------
    list of MarkerValues
        Links (one per link), head, trail, path, in this order; a line's points are
        ``trail`` or ``path`` as given, None for a deleted line.

    """
    length = float(link_length)
    width = 0.25 * length
    out = []
    for i in range(len(thetas)):
        out.append(('links', i, Marker.CUBE, Marker.ADD,
                    _yaw_pose(float(link_positions[i][0]), float(link_positions[i][1]),
                              float(thetas[i])),
                    (length, width, width), LINK_RGBA, None))
    th = float(thetas[-1])
    head = 1.6 * width
    out.append(('head', 0, Marker.SPHERE, Marker.ADD,
                (float(link_positions[-1][0]) + 0.5 * length * math.cos(th),
                 float(link_positions[-1][1]) + 0.5 * length * math.sin(th), 0.0) + _IDENTITY,
                (head, head, head), HEAD_RGBA, None))
    out.append(_line_values('trail', trail, TRAIL_RGBA, 0.2 * width))
    out.append(_line_values('path', path, PATH_RGBA, 0.3 * width))
    return out


def points_xyz(points: Sequence) -> np.ndarray:
    """
    Return a line's points as one array.

    Parameters
    ----------
    points : Trail or sequence of (x, y) or of geometry_msgs/Point
        The points [m].

    Returns
    -------
    numpy.ndarray, shape (K, 3)
        (x, y, z) [m], float64; z = 0 for (x, y) pairs.

    """
    if isinstance(points, Trail):
        return points.xyz()
    return np.array([(p.x, p.y, p.z) if isinstance(p, Point) else (p[0], p[1], 0.0)
                     for p in points], dtype=float).reshape(-1, 3)


def _marker(header, values):
    ns, mid, kind, action, pose, scale, rgba, points = values
    m = Marker()
    m.header = header
    m.ns = ns
    m.id = mid
    m.type = kind
    m.action = action
    p, q = m.pose.position, m.pose.orientation
    p.x, p.y, p.z, q.x, q.y, q.z, q.w = pose
    m.scale.x, m.scale.y, m.scale.z = scale
    m.color = _COLORS[rgba]
    m.lifetime = Duration()  # 0: until replaced
    if points is not None:
        if isinstance(points, Trail):
            points = points.points()
        m.points = [p if isinstance(p, Point) else point(p) for p in points]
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
    trail : Trail or sequence of (x, y) or of geometry_msgs/Point
        CM positions [m], oldest first; fewer than two draw nothing (the marker is deleted).
    path : sequence of (x, y), optional
        Waypoints [m]; None: no path marker (an existing one is deleted).

    Returns
    -------
    visualization_msgs.msg.MarkerArray

    """
    out = MarkerArray()
    out.markers = [_marker(header, v)
                   for v in marker_values(link_positions, thetas, link_length, trail, path)]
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


def odometry_values(cm: ArrayLike, heading: float, cm_velocity: ArrayLike, turn_rate: float
                    ) -> Tuple[Tuple[float, ...], Tuple[float, ...]]:
    """
    Return the pose and twist of :func:`odometry`: the one source of both encodings.

    Parameters
    ----------
    cm : array_like, shape (2,)
        CM position p [m] in the odom frame.
    heading : float
        theta_bar [rad], counter-clockwise from the odom x axis.
    cm_velocity : array_like, shape (2,)
        CM velocity [m/s] in the odom frame.
    turn_rate : float
        theta_bar dot [rad/s], counter-clockwise positive.

    Returns
    -------
    pose : tuple of 7 float
        (x, y, z, qx, qy, qz, qw) in the odom frame [m].
    twist : tuple of 6 float
        (vx, vy, vz, wx, wy, wz) in the CM frame [m/s, rad/s].

    """
    heading = float(heading)
    c, s = math.cos(heading), math.sin(heading)
    vx, vy = float(cm_velocity[0]), float(cm_velocity[1])
    return (_yaw_pose(float(cm[0]), float(cm[1]), heading),
            (c * vx + s * vy, -s * vx + c * vy, 0.0, 0.0, 0.0, float(turn_rate)))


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
    pose, twist = odometry_values(cm, heading, cm_velocity, turn_rate)
    msg = Odometry()
    msg.header = header
    msg.child_frame_id = child_frame
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z, q.x, q.y, q.z, q.w = pose
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    v.x, v.y, v.z, w.x, w.y, w.z = twist
    return msg
