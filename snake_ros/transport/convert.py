"""
Conversions of times and angles, the conversion error, and the messages outside the loop.

Pure functions: no node, no context needed. Times on the wire are
``builtin_interfaces/Time``; internally they are integer nanoseconds (exact,
hashable) so that stamps can be matched in lockstep. Units are SI and radians
(REP 103); planar poses lie in the z = 0 plane and rotate about z, counter-clockwise
positive seen from +z.

The loop messages live beside this module: what each holds in
:mod:`snake_ros.transport.fields`, the message objects in
:mod:`snake_ros.transport.messages`, their checked arrays in
:mod:`snake_ros.transport.parse`, and their CDR bytes in
:mod:`snake_ros.transport.encode` and :mod:`snake_ros.transport.decode`. Here: the
messages the nodes publish outside the control loop (diagnostics, JSON strings,
float arrays), and :class:`ConversionError`, what every inbound check raises.
"""

import json
import math
from typing import Mapping, Sequence, Tuple

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import Quaternion
from std_msgs.msg import Float64MultiArray, String

# one wrap for core and transport; monitor_node and the tests take it from here
from ..core.guidance import wrap_angle  # noqa: F401

NS = 1_000_000_000
"""Nanoseconds in a second."""


class ConversionError(ValueError):
    """A message that cannot be turned into a valid command, state or reference."""


# --- times and angles --------------------------------------------------------------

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


# --- the messages outside the loop ------------------------------------------------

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
