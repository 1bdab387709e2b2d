"""
Serialised or message objects: what a node publishes and takes on the loop's topics.

rclpy turns a message object into its C struct field by field before Fast CDR
writes it, and builds a new Python object field by field from every message it
takes. Between two processes that conversion is a third of a JointState round
trip here (0.31-0.34 ms with message objects, 0.20-0.21 ms with the same bytes
published and taken raw). A node that talks through the middleware (no
intra-process bus) therefore publishes the loop's messages as bytes
(:mod:`snake_ros.transport.encode`) and takes them with ``raw=True`` subscriptions
(:mod:`snake_ros.transport.decode`), with the same checks as the object path
(:mod:`snake_ros.transport.messages`, :mod:`snake_ros.transport.parse`). Nothing
changes on the wire: any ROS 2 node, ``ros2 topic echo``, a recorder or Foxglove sees
the same messages. :func:`codec` picks the one or the other for a node.

At import every encoder is compared with ``serialize_message`` of the message the
object path builds from the same values, and every decoder with the object path on
``serialize_message`` bytes; :data:`AVAILABLE` is False if one differs, and the
nodes then keep message objects.
"""

import numpy as np
from rclpy.serialization import serialize_message
from std_msgs.msg import Header

from . import cdr, decode, display, encode, messages
from .convert import ConversionError, NS, ns_to_stamp


# --- what a node uses ------------------------------------------------------------

BUILDERS = {
    'clock': (encode.clock, messages.clock_msg),
    'model_state': (encode.model_state, messages.model_state_msg),
    'joint_state': (encode.joint_state, messages.joint_state_msg),
    'command': (encode.command, messages.command_msg),
    'references': (encode.references, messages.references_msg),
    'pose': (encode.pose, messages.pose_msg),
    'twist': (encode.twist, messages.twist_msg),
    'pose_array': (encode.pose_array, messages.pose_array_msg),
    'robot_markers': (encode.robot_markers, display.robot_markers),
    'odometry': (encode.odometry, display.odometry),
}
"""The loop messages' builders by :class:`Codec` attribute: (serialised, message object)."""

DECODERS = {'stamp_ns': decode.stamp_ns, 'clock_ns': decode.clock_ns,
            'model_state_from': decode.model_state_from, 'command_from': decode.command_from,
            'references_from': decode.references_from, 'pose_from': decode.pose_from}
"""The loop messages' decoders by :class:`Codec` attribute (``.fallback``: the object path)."""


class Codec:
    """
    The loop messages' builders and parsers of a node: serialised or message objects.

    Builders: ``clock(ns)``, ``model_state(ns, x, model, n_links, frame_id)``,
    ``joint_state(ns, phi, phidot, effort)``, ``command(ns, u)``,
    ``references(ns, refs)``, ``pose(ns, frame_id, x, y, yaw)``,
    ``twist(ns, frame_id, vx, vy, wz)``, ``pose_array(ns, frame_id, positions, yaws)``;
    display_node's ``robot_markers(header, link_positions, thetas, link_length, trail,
    path)`` and ``odometry(header, child_frame, cm, heading, cm_velocity, turn_rate)``
    (:mod:`snake_ros.transport.display`).
    Parsers (ConversionError on bad input): ``stamp_ns(msg)``, ``clock_ns(msg)``,
    ``model_state_from(msg)``, ``command_from(msg, n_joints)``,
    ``references_from(msg)``, ``pose_from(msg)``. Their parameters and results
    are those of :mod:`snake_ros.transport.messages` and :mod:`snake_ros.transport.parse`
    (stamps [ns], SI units, radians), with bytes in place of message objects when
    ``raw``.

    Parameters
    ----------
    raw : bool
        True: the serialised twins (:data:`BUILDERS`, :data:`DECODERS`); False: the
        message objects. Also the ``raw`` argument of the node's subscriptions to
        these topics.

    """

    __slots__ = ('raw', 'clock', 'model_state', 'joint_state', 'command', 'references', 'pose',
                 'twist', 'pose_array', 'robot_markers', 'odometry', 'stamp_ns', 'clock_ns',
                 'model_state_from',
                 'command_from', 'references_from', 'pose_from')

    def __init__(self, raw: bool):
        self.raw = raw
        for name, (serialised, objects) in BUILDERS.items():
            setattr(self, name, serialised if raw else objects)
        for name, decoder in DECODERS.items():
            setattr(self, name, decoder if raw else decoder.fallback)


def codec(node: object) -> Codec:
    """
    Return the :class:`Codec` of a node: serialised on the middleware, objects on a bus.

    A node with an intra-process bus (see :mod:`snake_ros.nodes.intra_process`)
    hands message objects to its local subscribers without serialising them, so
    it keeps objects; every other node (one per process, or the in-process
    bringup on the middleware) uses serialised messages if :data:`AVAILABLE`.

    Parameters
    ----------
    node : rclpy.node.Node
        The node; its ``intra_process_bus`` attribute (None or absent: no bus) decides.

    Returns
    -------
    Codec

    """
    bus = getattr(node, 'intra_process_bus', None)
    return Codec(raw=AVAILABLE and bus is None)


def codec_for(publisher: object, default: Codec) -> Codec:
    """
    Return the :class:`Codec` for ``publisher``: serialised unless local subscribers want objects.

    On an intra-process bus (an :class:`~snake_ros.nodes.intra_process.IntraProcessPublisher`)
    a topic whose local subscriptions all take bytes (a recorder's) gets serialised messages
    (the bus delivers them as they are, the middleware sends them as they are); otherwise
    ``default``, the node's codec.

    Parameters
    ----------
    publisher : rclpy.publisher.Publisher or IntraProcessPublisher
        The topic's publisher.
    default : Codec
        The node's codec (:func:`codec`).

    Returns
    -------
    Codec

    """
    wanted = getattr(publisher, 'objects_wanted', None)
    if AVAILABLE and wanted is not None and not wanted():
        return SERIALISED
    return default


# --- the import-time check -------------------------------------------------------

def _same(a, b):
    if isinstance(a, tuple):
        return isinstance(b, tuple) and len(a) == len(b) and all(map(_same, a, b))
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.shape == b.shape and np.array_equal(a, b)
    return type(a) is type(b) and (a == b or (a != a and b != b))


def _check():
    """Return True if every encoder and decoder agrees with rclpy on sample messages."""
    x = np.array([0.1, -0.2, 0.3, 1.5, -2.5, 0.01, 0.02, -0.03, 0.5, 0.25])
    u = np.array([1.0, -2.0, 0.5])
    refs = (np.array([0.1, 0.2, 0.3]), np.array([-1.0, 0.0, 1.0]), np.array([2.0, 3.0, 4.0]))
    chunk = tuple(np.outer(np.arange(1.0, 5.0), r) for r in refs)  # 4 points
    samples = []
    stamps = (0, 1_500_000_001, 7 * NS + 999_999_999)
    for ns in stamps:
        samples += [
            ('clock', (ns,)), ('model_state', (ns, x, 'complex', 3)),
            ('model_state', (ns, x[:8], 'simplified', 2, 'w')),
            ('joint_state', (ns, u, u[::-1], u * 2)), ('command', (ns, u)),
            ('references', (ns, refs)), ('references', (ns, chunk, 10_000_000)),
            ('pose', (ns, 'world', 1.5, -2.0, 0.75)), ('pose', (ns, 'ab', 1.5, -2.0, -3.0)),
            ('twist', (ns, 'odom', 0.1, 0.2, 0.3)),
            ('pose_array', (ns, 'xyz', x[:6].reshape(3, 2), x[6:9])),
            ('pose_array', (ns, '', np.empty((0, 2)), ())),
        ]
    # display_node's messages: every string alignment once (at import, 28 checks, not 84)
    for k, frame in enumerate(('', 'w', 'world', 'odom_x')):
        header = Header(stamp=ns_to_stamp(stamps[k % 3]), frame_id=frame)
        trail = display.Trail(4, np.outer(np.arange(k * 2.0), (0.5, -0.25)))
        for path in (None, [(0.0, 1.0), (2.0, -3.0)], [(0.5, 0.5), (1.0, 2.0), (3.0, 4.0)]):
            samples += [
                ('robot_markers', (header, x[:6].reshape(3, 2), x[6:9], 0.14, trail, path)),
                ('robot_markers', (header, x[:4].reshape(2, 2), x[4:6], 0.2,
                                   [(0.0, 0.1), (0.2, 0.3)][:k], path)),
            ]
        samples.append(('odometry', (header, frame[:k], x[:2], 0.7, x[2:4], -0.3)))
    msgs = []
    for name, args in samples:
        serialised, objects = BUILDERS[name]
        msg = objects(*args)
        if not cdr.same_cdr(serialised(*args), serialize_message(msg), msg):
            return False
        msgs.append(msg)
    for msg in msgs:
        ref = serialize_message(msg)
        for decoder in DECODERS.values():
            if decoder.msg_type is not type(msg) or decoder is decode.stamp_ns:
                continue
            args = (3,) if decoder is decode.command_from else ()
            try:
                expected = decoder.fallback(msg, *args)
            except ConversionError as exc:
                expected = str(exc)
            try:
                got = decoder(ref, *args)
            except ConversionError as exc:
                got = str(exc)
            if not _same(got, expected):
                return False
    return True


try:
    AVAILABLE = _check()
except Exception:  # noqa: B902 - unexpected generated code or rmw: keep message objects
    AVAILABLE = False

SERIALISED = Codec(raw=True)
