"""
CDR layouts of the node set's frequent messages, in Python: from field values and from objects.

``rclpy.serialization.serialize_message`` converts the Python message into its
C struct field by field before Fast CDR writes it: 9 us for a Clock, 15 us for
a JointState, 54 us for the 10-pose PoseArray here. In the in-process bringup
a recorder's subscriptions get the published message objects (the
intra-process bus) and must serialise every one of them; :func:`serialize`
writes the same bytes directly for the types published every control period
(Clock, JointState, PoseStamped, TwistStamped, PoseArray, JointTrajectory) and
calls ``serialize_message`` for every other type. The same layouts from field
values (``encode_clock``, ``encode_joint_state``, ``encode_trajectory``,
``encode_pose_stamped``, ``encode_twist_stamped``, ``encode_pose_array``) are what
the nodes publish on the middleware (:mod:`snake_ros.transport.encode`). Padding
bytes are zero here; Fast CDR leaves them uninitialised (they differ from call to call), and
``serialize_message`` returns a buffer of rmw's estimated size, which can end in
a few bytes that are no part of the message: the two agree on every byte of the
message (what the middleware sends, and what rosbag2 records).

The encoding is plain CDR (XCDR1), little endian, with the ``00 01 00 00``
encapsulation header, primitives aligned to their size relative to the end of
that header, strings as uint32 length (with the NUL) + bytes + NUL, sequences
as uint32 count + elements. At import each encoder is checked against
``serialize_message`` on sample messages (empty and non-empty sequences, odd
string lengths, see :func:`same_cdr`); an encoder that differs is not used.
"""

import array
import struct
from typing import List, Optional, Sequence, Tuple

from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point, Pose, PoseArray, PoseStamped, Quaternion, Twist
from geometry_msgs.msg import TwistStamped, Vector3
import numpy as np
from numpy.typing import ArrayLike
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

ENCAPSULATION = b'\x00\x01\x00\x00'
_ZEROS = b'\x00' * 8
_pack_stamp = struct.Struct('<iI').pack
_pack_u32 = struct.Struct('<I').pack
_pack_7d = struct.Struct('<7d').pack
_pack_6d = struct.Struct('<6d').pack


_CACHE_SIZE = 256
_STRINGS = {}
_STRING = {}


def _string_block(text):
    """CDR bytes of one string: uint32 length with the NUL, the UTF-8 bytes, the NUL."""
    block = _STRING.get(text)
    if block is None:
        data = text.encode('utf-8')
        block = _pack_u32(len(data) + 1) + data + b'\x00'
        if len(_STRING) >= _CACHE_SIZE:
            _STRING.clear()
        _STRING[text] = block
    return block


class _Buffer:
    """Parts of a piece of CDR body and the body offset of its end (for alignment)."""

    __slots__ = ('parts', 'offset')

    def __init__(self):
        self.parts = []
        self.offset = 0

    def align(self, n):
        pad = -self.offset % n
        if pad:
            self.parts.append(_ZEROS[:pad])
            self.offset += pad

    def raw(self, data):
        self.parts.append(data)
        self.offset += len(data)

    def string(self, text):
        self.align(4)
        self.raw(_string_block(text))

    def strings(self, texts):
        # a sequence<string> starts 4-aligned, so its bytes depend on the texts only
        self.align(4)
        key = tuple(texts)
        block = _STRINGS.get(key)
        if block is None:
            inner = _Buffer()
            inner.raw(_pack_u32(len(key)))
            for text in key:
                inner.string(text)
            block = b''.join(inner.parts)
            if len(_STRINGS) >= _CACHE_SIZE:
                _STRINGS.clear()
            _STRINGS[key] = block
        self.raw(block)


def _clock(msg):
    return encode_clock(msg.clock.sec, msg.clock.nanosec)


_PREFIXES = {}


def _prefix(frame_id, names):
    """
    CDR of a header's frame_id and a string sequence after the stamp, and the end offset.

    Everything between the stamp and the first double sequence of a JointState or
    JointTrajectory depends on the two only, so it is built once per (frame_id, names).
    """
    key = (frame_id, names)
    hit = _PREFIXES.get(key)
    if hit is None:
        buf = _Buffer()
        buf.offset = 8  # the stamp before it
        buf.string(frame_id)
        buf.strings(names)
        hit = (b''.join(buf.parts), buf.offset)
        if len(_PREFIXES) >= _CACHE_SIZE:
            _PREFIXES.clear()
        _PREFIXES[key] = hit
    return hit


def _add_doubles(parts, offset, values, count=None):
    """
    Append a sequence<double> at ``offset`` to ``parts``; return the new offset.

    ``values``: array.array('d') (a message field) or anything numpy reads as
    float64 (the nodes' arrays). ``count`` overrides the sequence length written
    (a PoseArray counts poses of 7 doubles each).
    """
    pad = -offset % 4
    if pad:
        parts.append(_ZEROS[:pad])
        offset += pad
    n = len(values)
    parts.append(_pack_u32(n if count is None else count))
    offset += 4
    if n:
        pad = -offset % 8
        if pad:
            parts.append(_ZEROS[:pad])
            offset += pad
        if isinstance(values, array.array) and values.typecode == 'd':
            data = values.tobytes()
        else:
            data = np.ascontiguousarray(values, dtype='<f8').tobytes()
        parts.append(data)
        offset += len(data)
    return offset


def _header(sec, nanosec, frame_id):
    """Parts of the encapsulation and a std_msgs/Header, and the body offset after them."""
    block = _string_block(frame_id)
    return [ENCAPSULATION, _pack_stamp(sec, nanosec), block], 8 + len(block)


# --- encoders from field values (used by snake_ros.transport.encode) -------------------

def encode_clock(sec: int, nanosec: int) -> bytes:
    """
    CDR of a ``rosgraph_msgs/Clock``.

    Parameters
    ----------
    sec : int
        The clock's seconds (int32).
    nanosec : int
        Its nanoseconds (uint32).

    Returns
    -------
    bytes
        Encapsulation header and body.

    """
    return ENCAPSULATION + _pack_stamp(sec, nanosec)


def encode_joint_state(sec: int, nanosec: int, frame_id: str, names: Tuple[str, ...],
                       position: ArrayLike, velocity: ArrayLike, effort: ArrayLike) -> bytes:
    """
    CDR of a ``sensor_msgs/JointState``.

    Parameters
    ----------
    sec : int
        The header's stamp, seconds (int32).
    nanosec : int
        Its nanoseconds (uint32).
    frame_id : str
        The header's frame.
    names : tuple of str
        The joint names (a tuple: the bytes up to the first double are cached by it).
    position, velocity, effort : array_like of float
        ``array.array('d')`` or anything numpy reads as float64; any lengths
        ([rad], [rad/s], [N m] in a joint state).

    Returns
    -------
    bytes

    """
    block, offset = _prefix(frame_id, names)
    parts = [ENCAPSULATION, _pack_stamp(sec, nanosec), block]
    offset = _add_doubles(parts, offset, position)
    offset = _add_doubles(parts, offset, velocity)
    _add_doubles(parts, offset, effort)
    return b''.join(parts)


def encode_trajectory(sec: int, nanosec: int, frame_id: str, names: Tuple[str, ...],
                      points: Sequence[tuple]) -> bytes:
    """
    CDR of a ``trajectory_msgs/JointTrajectory``.

    Parameters
    ----------
    sec : int
        The header's stamp, seconds (int32).
    nanosec : int
        Its nanoseconds (uint32).
    frame_id : str
        The header's frame.
    names : tuple of str
        The joint names.
    points : sequence of tuple
        (positions, velocities, accelerations, effort, time_from_start sec,
        nanosec) per point; the four sequences as in :func:`encode_joint_state`.

    Returns
    -------
    bytes

    """
    block, offset = _prefix(frame_id, names)
    parts = [ENCAPSULATION, _pack_stamp(sec, nanosec), block]
    pad = -offset % 4
    if pad:
        parts.append(_ZEROS[:pad])
        offset += pad
    parts.append(_pack_u32(len(points)))
    offset += 4
    for positions, velocities, accelerations, effort, d_sec, d_nanosec in points:
        offset = _add_doubles(parts, offset, positions)
        offset = _add_doubles(parts, offset, velocities)
        offset = _add_doubles(parts, offset, accelerations)
        offset = _add_doubles(parts, offset, effort)
        pad = -offset % 4
        if pad:
            parts.append(_ZEROS[:pad])
            offset += pad
        parts.append(_pack_stamp(d_sec, d_nanosec))
        offset += 8
    return b''.join(parts)


def encode_pose_stamped(sec: int, nanosec: int, frame_id: str,
                        values: Sequence[float]) -> bytes:
    """
    CDR of a ``geometry_msgs/PoseStamped``.

    Parameters
    ----------
    sec : int
        The header's stamp, seconds (int32).
    nanosec : int
        Its nanoseconds (uint32).
    frame_id : str
        The header's frame.
    values : sequence of 7 float
        (px, py, pz) [m], then the quaternion (qx, qy, qz, qw).

    Returns
    -------
    bytes

    """
    parts, offset = _header(sec, nanosec, frame_id)
    parts += [_ZEROS[:-offset % 8], _pack_7d(*values)]
    return b''.join(parts)


def encode_twist_stamped(sec: int, nanosec: int, frame_id: str,
                         values: Sequence[float]) -> bytes:
    """
    CDR of a ``geometry_msgs/TwistStamped``.

    Parameters
    ----------
    sec : int
        The header's stamp, seconds (int32).
    nanosec : int
        Its nanoseconds (uint32).
    frame_id : str
        The header's frame.
    values : sequence of 6 float
        Linear (x, y, z) [m/s], then angular (x, y, z) [rad/s].

    Returns
    -------
    bytes

    """
    parts, offset = _header(sec, nanosec, frame_id)
    parts += [_ZEROS[:-offset % 8], _pack_6d(*values)]
    return b''.join(parts)


def encode_pose_array(sec: int, nanosec: int, frame_id: str, values: ArrayLike) -> bytes:
    """
    CDR of a ``geometry_msgs/PoseArray``.

    Parameters
    ----------
    sec : int
        The header's stamp, seconds (int32).
    nanosec : int
        Its nanoseconds (uint32).
    frame_id : str
        The header's frame.
    values : array_like of float, shape (7 P,)
        The P poses, flat: 7 doubles each as in :func:`encode_pose_stamped`.

    Returns
    -------
    bytes

    """
    parts, offset = _header(sec, nanosec, frame_id)
    _add_doubles(parts, offset, values, len(values) // 7)
    return b''.join(parts)


_pack_3i = struct.Struct('<3i').pack
_COVARIANCE = b'\x00' * (36 * 8)  # float64[36], zero
_ZERO_COUNT = _pack_u32(0)  # an empty sequence


def encode_marker_array(sec: int, nanosec: int, frame_id: str,
                        markers: Sequence[tuple]) -> bytes:
    """
    CDR of a ``visualization_msgs/MarkerArray``: every marker with one header.

    Parameters
    ----------
    sec : int
        The markers' header stamp, seconds (int32).
    nanosec : int
        Its nanoseconds (uint32).
    frame_id : str
        The markers' frame.
    markers : sequence of tuple
        Per marker (ns, id, type, action, pose, scale, color, points): ``pose`` 7
        floats (position [m], quaternion x, y, z, w), ``scale`` 3 floats [m],
        ``color`` 4 floats (r, g, b, a; written as float32), ``points`` None or an
        array of shape (K, 3) [m] read as float64. The other fields are the
        message's defaults: lifetime 0, not frame-locked, no colours, an empty
        texture (its header's stamp 0), no UV coordinates, text or mesh.

    Returns
    -------
    bytes

    """
    parts = [ENCAPSULATION, _pack_u32(len(markers))]
    offset = 4
    stamp = _pack_stamp(sec, nanosec)
    for ns, mid, kind, action, pose, scale, color, points in markers:
        pad = -offset % 4
        if pad:
            parts.append(_ZEROS[:pad])
            offset += pad
        key = (offset % 8, frame_id, ns, mid, kind, action)
        head = _MARKER_HEADS.get(key) or _marker_head(*key)
        parts += (stamp, head[0], _pack_marker_values(*pose, *scale, *color, 0, 0, 0))
        offset += 8 + head[1] + 105  # ends after frame_locked
        flat = () if points is None else np.ascontiguousarray(points, dtype='<f8').reshape(-1)
        offset = _add_doubles(parts, offset, flat, len(flat) // 3)  # points: 3 doubles each
        tail = _MARKER_TAILS.get(offset % 8) or _marker_tail(offset % 8)
        parts.append(tail[0])
        offset += tail[1]
    return b''.join(parts)


_MARKER_HEADS = {}
_MARKER_TAILS = {}
# pose (7 d), scale (3 d), color (4 f), lifetime (i, I), frame_locked: 105 bytes
_pack_marker_values = struct.Struct('<10d4fiIB').pack


def _marker_head(start, frame_id, ns, mid, kind, action):
    """Bytes of a marker between its stamp and its pose, from a 4-aligned start (mod 8)."""
    buf = _Buffer()
    buf.offset = start + 8  # after the stamp
    buf.raw(_string_block(frame_id))
    buf.string(ns)
    buf.align(4)
    buf.raw(_pack_3i(mid, kind, action))
    buf.align(8)
    if len(_MARKER_HEADS) >= _CACHE_SIZE:
        _MARKER_HEADS.clear()
    head = _MARKER_HEADS[(start, frame_id, ns, mid, kind, action)] = (
        b''.join(buf.parts), buf.offset - start - 8)
    return head


def _marker_tail(start):
    """Bytes of a marker after its points (defaults: no colours, texture, text or mesh)."""
    buf = _Buffer()
    buf.offset = start
    buf.align(4)
    buf.raw(_ZERO_COUNT)  # colors
    buf.string('')  # texture_resource
    buf.align(4)
    buf.raw(_pack_stamp(0, 0))  # texture: header (stamp, frame_id), format, data
    buf.string('')
    buf.string('')
    buf.align(4)
    buf.raw(_ZERO_COUNT)
    buf.raw(_ZERO_COUNT)  # uv_coordinates (4-aligned after a count)
    buf.string('')  # text
    buf.string('')  # mesh_resource
    buf.string('')  # mesh_file: filename, data
    buf.align(4)
    buf.raw(_ZERO_COUNT)
    buf.raw(b'\x00')  # mesh_use_embedded_materials
    tail = _MARKER_TAILS[start] = (b''.join(buf.parts), buf.offset - start)
    return tail


def encode_odometry(sec: int, nanosec: int, frame_id: str, child_frame_id: str,
                    pose: Sequence[float], twist: Sequence[float]) -> bytes:
    """
    CDR of a ``nav_msgs/Odometry`` with zero covariances.

    Parameters
    ----------
    sec : int
        The header's stamp, seconds (int32).
    nanosec : int
        Its nanoseconds (uint32).
    frame_id : str
        The header's frame (of the pose).
    child_frame_id : str
        The frame of the twist.
    pose : sequence of 7 float
        Position [m], then the quaternion (x, y, z, w).
    twist : sequence of 6 float
        Linear [m/s], then angular [rad/s] velocity.

    Returns
    -------
    bytes

    """
    parts, offset = _header(sec, nanosec, frame_id)
    pad = -offset % 4
    block = _string_block(child_frame_id)
    offset += pad + len(block)
    parts += [_ZEROS[:pad], block, _ZEROS[:-offset % 8], _pack_7d(*pose), _COVARIANCE,
              _pack_6d(*twist), _COVARIANCE]
    return b''.join(parts)


def stamped_layout(frame_id: str, runs: Sequence[tuple], names: Optional[Tuple[str, ...]] = None
                   ) -> Tuple[bytes, List[bytes]]:
    """
    Return the fixed bytes of a stamped message whose other bytes are runs of doubles.

    Parameters
    ----------
    frame_id : str
        The header's frame_id.
    runs : sequence of (int, int or None)
        Per run of doubles in the message: its length, and the count the message
        writes before it (a sequence<double>: the length; a PoseArray's poses: the
        number of poses), or None for a fixed-size field (a Pose, a Twist).
    names : tuple of str, optional
        A string sequence right after the header (a JointState's names).

    Returns
    -------
    (bytes, list of bytes)
        ``head`` and ``glues``: the message is the encapsulation header, the stamp
        (8 bytes), ``head``, then ``glues[i]`` and run ``i`` as little-endian
        doubles for each run; the same bytes as the ``encode_*`` functions write.

    """
    if names is None:
        head = _string_block(frame_id)
        offset = 8 + len(head)
    else:
        head, offset = _prefix(frame_id, names)
    glues = []
    for length, count in runs:
        if count is None:
            glue = _ZEROS[:-offset % 8]
            offset += len(glue) + 8 * length
        else:
            parts = []
            offset = _add_doubles(parts, offset, np.zeros(length), count)
            glue = b''.join(parts[:-1] if length else parts)
        glues.append(glue)
    return head, glues


# --- encoders of message objects -----------------------------------------------------

def _joint_state(msg):
    header = msg.header
    stamp = header.stamp
    return encode_joint_state(stamp.sec, stamp.nanosec, header.frame_id, tuple(msg.name),
                              msg.position, msg.velocity, msg.effort)


def _pose_values(pose):
    p, q = pose.position, pose.orientation
    return p.x, p.y, p.z, q.x, q.y, q.z, q.w


def _pose_stamped(msg):
    header = msg.header
    return encode_pose_stamped(header.stamp.sec, header.stamp.nanosec, header.frame_id,
                               _pose_values(msg.pose))


def _twist_stamped(msg):
    header = msg.header
    lin, ang = msg.twist.linear, msg.twist.angular
    return encode_twist_stamped(header.stamp.sec, header.stamp.nanosec, header.frame_id,
                                (lin.x, lin.y, lin.z, ang.x, ang.y, ang.z))


def _pose_array(msg):
    header = msg.header
    values = []
    for pose in msg.poses:
        values.extend(_pose_values(pose))
    return encode_pose_array(header.stamp.sec, header.stamp.nanosec, header.frame_id,
                             array.array('d', values))


def _joint_trajectory(msg):
    header = msg.header
    stamp = header.stamp
    return encode_trajectory(
        stamp.sec, stamp.nanosec, header.frame_id, tuple(msg.joint_names),
        [(p.positions, p.velocities, p.accelerations, p.effort, p.time_from_start.sec,
          p.time_from_start.nanosec) for p in msg.points])


def _samples():
    """Sample messages per type for the import-time check (empty and odd-sized parts)."""
    def header(k):
        return Header(stamp=Time(sec=1234 + k, nanosec=5678 * k), frame_id='w' * k)

    out = {Clock: [Clock(clock=Time(sec=s, nanosec=n)) for s, n in ((0, 0), (7, 999999999))]}
    out[JointState] = [
        JointState(header=header(k), name=[f'j{i}' * (1 + i % 3) for i in range(k)],
                   position=[0.5 * i for i in range(k)],
                   velocity=[-1.5 * i for i in range(k if k % 2 else 0)],
                   effort=[2.0 ** -i for i in range(3 if k % 3 else 0)]) for k in range(6)]
    out[PoseStamped] = [PoseStamped(header=header(k), pose=Pose(
        position=Point(x=1.0 * k, y=-2.0, z=0.25),
        orientation=Quaternion(x=0.1, y=0.2, z=0.3, w=0.9))) for k in range(4)]
    out[TwistStamped] = [TwistStamped(header=header(k), twist=Twist(
        linear=Vector3(x=1.0 * k, y=2.0, z=3.0),
        angular=Vector3(x=-1.0, y=-2.0, z=-3.0 * k))) for k in range(4)]
    out[PoseArray] = [PoseArray(header=header(k), poses=[Pose(
        position=Point(x=0.1 * i, y=0.2 * i),
        orientation=Quaternion(z=0.3, w=0.95)) for i in range(k)]) for k in range(5)]
    out[JointTrajectory] = [JointTrajectory(
        header=header(k), joint_names=[f'joint_{i}' for i in range(k)],
        points=[JointTrajectoryPoint(positions=[0.1 * j] * k,
                                     velocities=[0.2] * (k if j % 2 else 0),
                                     accelerations=[0.3] * k, effort=[0.4] * (j % 2),
                                     time_from_start=Duration(sec=j, nanosec=17 * j))
                for j in range(k % 3)]) for k in range(5)]
    return out


def same_cdr(ours: bytes, reference: bytes, msg: object) -> bool:
    """
    Return True if ``ours`` is the CDR of ``msg`` that ``reference`` (serialize_message) is.

    ``ours`` must decode to ``msg`` and agree with ``reference`` byte for byte
    except where it has zeros: Fast CDR leaves alignment padding uninitialised, and
    rmw's serialize returns a buffer of the estimated size, which can end with a
    few bytes that are not part of the message (``reference`` may be longer).

    Parameters
    ----------
    ours : bytes
        Our serialisation of ``msg``.
    reference : bytes
        ``rclpy.serialization.serialize_message(msg)``.
    msg : ROS 2 message
        The message both claim to be.

    Returns
    -------
    bool

    """
    if len(ours) > len(reference) or deserialize_message(ours, type(msg)) != msg:
        return False
    return all(a == b or a == 0 for a, b in zip(ours, reference))


def _checked():
    encoders = {Clock: _clock, JointState: _joint_state, PoseStamped: _pose_stamped,
                TwistStamped: _twist_stamped, PoseArray: _pose_array,
                JointTrajectory: _joint_trajectory}
    good = {}
    try:
        samples = _samples()
    except Exception:  # noqa: B902 - unexpected generated code: no fast path at all
        return good
    for cls, encoder in encoders.items():
        try:
            if all(same_cdr(encoder(m), serialize_message(m), m) for m in samples[cls]):
                good[cls] = encoder
        except Exception:  # noqa: B902 - any surprise: serialize_message for this type
            pass
    return good


ENCODERS = _checked()


def serialize(msg: object) -> bytes:
    """
    Return the CDR bytes of ``msg``, as ``rclpy.serialization.serialize_message`` does.

    Parameters
    ----------
    msg : ROS 2 message
        Any message; the types in :data:`ENCODERS` are written here, the others
        by ``serialize_message``.

    Returns
    -------
    bytes

    """
    encoder = ENCODERS.get(type(msg))
    if encoder is not None:
        try:
            return encoder(msg)
        except (ValueError, TypeError, OverflowError, struct.error):
            pass  # e.g. a string that is not UTF-8: rclpy's serialiser says what is wrong
    return serialize_message(msg)
