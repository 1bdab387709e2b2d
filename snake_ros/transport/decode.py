"""
Checked arrays from the loop messages' CDR bytes: what a node takes raw.

A node on the middleware takes the loop messages with ``raw=True`` subscriptions;
the decoders here read the fields out of the bytes and hand them to the checks of
:mod:`snake_ros.transport.parse`, so a message is rejected for the same reason
(the same :class:`~snake_ros.transport.convert.ConversionError`) as on the object
path. Each decoder's ``fallback`` is its object-path twin (``msg_type`` the message
class), which :class:`~snake_ros.transport.wire.Codec` uses instead where a node
takes message objects.

The bytes read directly are plain CDR (XCDR1) little endian, as rmw_fastrtps writes
it (see :mod:`snake_ros.transport.cdr`). A payload in another encoding (big endian,
or XCDR2 from another middleware) is handed to ``deserialize_message`` and then to
the object path, so it is read, only slower. Malformed bytes (truncated, a length
beyond the payload) raise ConversionError, never anything else.
"""

import struct
from typing import Tuple

from geometry_msgs.msg import PoseStamped
import numpy as np
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from . import cdr, parse
from .convert import ConversionError, NS, stamp_to_ns
from .twins import decoder_doc

_stamp = struct.Struct('<iI')
_u32 = struct.Struct('<I')
_pose = struct.Struct('<7d')
_BODY = 4  # the encapsulation header before the CDR body; alignment is relative to its end


def _plain(data):
    """Return True for a little-endian plain CDR payload (else: deserialize_message)."""
    return data[:4] == cdr.ENCAPSULATION


def _ns(data):
    """Stamp [ns] of a header (or Clock) at the start of the body."""
    sec, nsec = _stamp.unpack_from(data, _BODY)
    return sec * NS + nsec


def _skip_string(data, offset):
    offset += -offset % 4
    (n,) = _u32.unpack_from(data, _BODY + offset)
    end = offset + 4 + n
    if _BODY + end > len(data):
        raise ConversionError('string beyond the end of the payload')
    return end


# body offset after the header and a string sequence, by the bytes between them
_AFTER_NAMES = {}


def _after_names(data):
    """Body offset after header.frame_id and the string sequence that follows it."""
    for prefix, end in _AFTER_NAMES.get(len(data), ()):
        if data.startswith(prefix, _BODY + 8):
            return end
    offset = _skip_string(data, 8)
    offset += -offset % 4
    (count,) = _u32.unpack_from(data, _BODY + offset)
    if count > len(data):
        raise ConversionError('string sequence longer than the payload')
    offset += 4
    for _ in range(count):
        offset = _skip_string(data, offset)
    known = _AFTER_NAMES.setdefault(len(data), [])
    if len(known) < 4 and len(_AFTER_NAMES) < 256:
        known.append((bytes(data[_BODY + 8:_BODY + offset]), offset))
    return offset


def _read_doubles(data, offset):
    """(array, new body offset) of the sequence<double> at body ``offset``."""
    offset += -offset % 4
    (n,) = _u32.unpack_from(data, _BODY + offset)
    offset += 4
    if not n:
        return np.empty(0), offset
    offset += -offset % 8
    end = offset + 8 * n
    if _BODY + end > len(data):
        raise ConversionError('sequence beyond the end of the payload')
    return np.frombuffer(data, '<f8', n, _BODY + offset), end


def _decoder(read, cls, fallback):
    """
    Wrap ``read(data, *args)``: other encodings via deserialize_message, errors as ConversionError.

    The decoder has ``read``'s signature, the docstring of ``fallback`` for bytes
    (:func:`~snake_ros.transport.twins.decoder_doc`), and the attributes ``msg_type``
    (``cls``) and ``fallback`` (its object-path twin, taking a ``cls``).
    """
    def decode(data, *args):
        if _plain(data):
            try:
                return read(data, *args)
            except ConversionError:
                raise
            except (struct.error, ValueError) as exc:  # cut short
                raise ConversionError(f'malformed {cls.__name__} payload ({exc})') from None
        try:
            msg = deserialize_message(bytes(data), cls)
        except Exception as exc:  # noqa: B902 - rmw's error for bytes it cannot read
            raise ConversionError(f'malformed {cls.__name__} payload ({exc})') from None
        return fallback(msg, *args)
    decode.__doc__ = decoder_doc(read, cls, fallback)
    decode.__wrapped__ = read  # inspect.signature: read's
    decode.msg_type = cls
    decode.fallback = fallback
    return decode


def _stamp_ns(data: bytes) -> int:
    """
    Stamp at the start of a serialised message: its header's, or a Clock's time.

    Parameters
    ----------
    data : bytes
        A serialised message that starts with a ``std_msgs/Header`` (``stamp_ns``)
        or a ``rosgraph_msgs/Clock`` (``clock_ns``).

    Returns
    -------
    int
        The stamp [ns].

    Raises
    ------
    ConversionError
        If the payload is shorter than a stamp, or not readable.

    """
    if len(data) < _BODY + 8:
        raise ConversionError('payload shorter than a stamp')
    return _ns(data)


def _joint_state_fields(data):
    offset = _after_names(data)
    pos, offset = _read_doubles(data, offset)
    vel, offset = _read_doubles(data, offset)
    eff, _ = _read_doubles(data, offset)
    return pos, vel, eff


def _model_state_from(data: bytes) -> Tuple[int, np.ndarray]:
    """:func:`~.parse.model_state_from_msg` of the serialised message."""
    pos, vel, _ = _joint_state_fields(data)
    return parse.model_state_from_arrays(_ns(data), pos, vel)


def _command_from(data: bytes, n_joints: int) -> Tuple[int, np.ndarray]:
    """:func:`~.parse.command_from_msg` of the serialised message."""
    _, _, eff = _joint_state_fields(data)
    return parse.command_from_effort(_ns(data), eff, n_joints)


def _references_from(data: bytes) -> Tuple[tuple, tuple]:
    """:func:`~.parse.references_from_msg` of the serialised message."""
    offset = _after_names(data)
    offset += -offset % 4
    (count,) = _u32.unpack_from(data, _BODY + offset)
    offset += 4
    points = []
    for _ in range(count):
        fields = []
        for _ in range(4):  # positions, velocities, accelerations, effort
            values, offset = _read_doubles(data, offset)
            fields.append(values)
        offset += -offset % 4
        if _BODY + offset + 8 > len(data):
            raise ConversionError('time_from_start beyond the end of the payload')
        sec, nanosec = _stamp.unpack_from(data, _BODY + offset)  # a Duration: int32, uint32
        offset += 8
        points.append((*fields[:3], sec * NS + nanosec))
    return parse.references_from_points(_ns(data), points)


def _pose_from(data: bytes) -> tuple:
    """:func:`~.parse.pose_from_msg` of the serialised message."""
    offset = _skip_string(data, 8)
    offset += -offset % 8
    px, py, _, qx, qy, qz, qw = _pose.unpack_from(data, _BODY + offset)
    return _ns(data), px, py, (qx, qy, qz, qw)


stamp_ns = _decoder(_stamp_ns, JointState, lambda msg: stamp_to_ns(msg.header.stamp))
clock_ns = _decoder(_stamp_ns, Clock, lambda msg: stamp_to_ns(msg.clock))
model_state_from = _decoder(_model_state_from, JointState, parse.model_state_from_msg)
command_from = _decoder(_command_from, JointState, parse.command_from_msg)
references_from = _decoder(_references_from, JointTrajectory, parse.references_from_msg)
pose_from = _decoder(_pose_from, PoseStamped, parse.pose_from_msg)
