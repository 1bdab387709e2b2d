"""The serialised loop messages (transport.encode, decode, wire) against rclpy and objects."""

import struct

from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point, Pose, PoseArray, PoseStamped, Quaternion, TwistStamped
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from snake_ros.nodes.intra_process import IntraProcessBus
from snake_ros.transport import convert, decode, display, encode, messages, parse, wire
from snake_ros.transport.cdr import same_cdr
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

EXAMPLES = settings(max_examples=150, deadline=None)
anyfloat = st.floats(width=64)  # NaN and inf too: the checks must see them
finite = st.floats(allow_nan=False, allow_infinity=False, width=64, min_value=-1e6,
                   max_value=1e6)
texts = st.text(st.characters(blacklist_characters='\x00', blacklist_categories=('Cs',)),
                max_size=9)
doubles = st.lists(anyfloat, max_size=14)
stamps = st.builds(Time, sec=st.integers(0, 2**31 - 1), nanosec=st.integers(0, 999_999_999))
headers = st.builds(Header, stamp=stamps, frame_id=texts)
durations = st.builds(Duration, sec=st.integers(-2, 3),  # rising, repeated and negative
                      nanosec=st.sampled_from([0, 1, 10_000_000, 999_999_999]))
points = st.builds(JointTrajectoryPoint, positions=doubles, velocities=doubles,
                   accelerations=doubles, effort=doubles, time_from_start=durations)
states = st.builds(JointState, header=headers, name=st.lists(texts, max_size=12),
                   position=doubles, velocity=doubles, effort=doubles)
trajectories = st.builds(JointTrajectory, header=headers, joint_names=st.lists(texts, max_size=6),
                         points=st.lists(points, max_size=3))
poses = st.builds(PoseStamped, header=headers, pose=st.builds(
    Pose, position=st.builds(Point, x=anyfloat, y=anyfloat, z=anyfloat),
    orientation=st.builds(Quaternion, x=anyfloat, y=anyfloat, z=anyfloat, w=anyfloat)))

# (decoder, the object path it must agree with, extra arguments, message strategy)
DECODERS = [
    (decode.stamp_ns, lambda m: convert.stamp_to_ns(m.header.stamp), (), states),
    (decode.clock_ns, lambda m: convert.stamp_to_ns(m.clock), (),
     st.builds(Clock, clock=stamps)),
    (decode.model_state_from, parse.model_state_from_msg, (), states),
    (decode.command_from, parse.command_from_msg, (3,), states),
    (decode.references_from, parse.references_from_msg, (), trajectories),
    (decode.pose_from, parse.pose_from_msg, (), poses),
]


def outcome(fn, *args):
    """fn's result, or ('rejected', reason) for a ConversionError (any other error escapes)."""
    try:
        return fn(*args)
    except convert.ConversionError as exc:
        return ('rejected', str(exc))


def same(a, b):
    if isinstance(a, tuple):
        return isinstance(b, tuple) and len(a) == len(b) and all(map(same, a, b))
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.shape == b.shape and \
            np.array_equal(a, b, equal_nan=True)
    return type(a) is type(b) and (a == b or (a != a and b != b))


def test_available():
    assert wire.AVAILABLE, 'the encoders or decoders disagree with rclpy on this install'


@pytest.mark.parametrize('case', range(len(DECODERS)), ids=lambda i: DECODERS[i][0].__name__)
def test_decoder_equals_object_path(case):
    """Every message: the same values, or the same rejection, as rclpy's object + convert."""
    decoder, reference, args, strategy = DECODERS[case]
    if decoder is decode.command_from:
        strategy = st.tuples(strategy, st.integers(0, 4))

    @EXAMPLES
    @given(strategy)
    def check(item):
        msg, n = item if decoder is decode.command_from else (item, None)
        extra = (n,) if n is not None else args
        data = serialize_message(msg)
        got = outcome(decoder, data, *extra)
        assert same(got, outcome(reference, msg, *extra)), (msg, got)
    check()


def test_decoders_on_valid_loop_messages():
    """The messages the nodes send: parsed to the values they were built from."""
    x = np.linspace(-1.0, 1.0, 24)
    ns = 12_345_678_901
    assert same(decode.model_state_from(encode.model_state(ns, x, 'complex', 10)), (ns, x))
    u = np.array([0.5, -1.5, 2.0])
    assert same(decode.command_from(encode.command(ns, u), 3), (ns, u))
    refs = (x[:9], x[9:18], -x[:9])
    got = decode.references_from(encode.references(ns, refs))
    assert got[0] == (ns,) and all(np.array_equal(a, [b]) for a, b in zip(got[1], refs))
    chunk = tuple(np.outer(np.arange(1.0, 6.0), r) for r in refs)  # 5 points, 10 ms apart
    stamps, back = decode.references_from(encode.references(ns, chunk, 10_000_000))
    assert stamps == tuple(ns + j * 10_000_000 for j in range(5))
    assert all(np.array_equal(a, b) for a, b in zip(back, chunk))
    t, px, py, q = decode.pose_from(encode.pose(ns, 'world', 1.25, -0.5, 0.75))
    assert (t, px, py) == (ns, 1.25, -0.5)
    assert convert.yaw_of(*q) == pytest.approx(0.75, abs=1e-15)
    assert decode.clock_ns(encode.clock(ns)) == ns


@EXAMPLES
@given(ns=st.integers(0, 2**40), frame=texts, n=st.integers(0, 12),
       values=st.lists(finite, min_size=48, max_size=48))
def test_encoders_equal_rclpy(ns, frame, n, values):
    """Each encoder: the bytes serialize_message writes for the message convert builds."""
    v = np.array(values)
    pairs = [
        (encode.clock(ns), messages.clock_msg(ns)),
        (encode.joint_state(ns, v[:n], v[12:12 + n], v[24:24 + n]),
         messages.joint_state_msg(ns, v[:n], v[12:12 + n], v[24:24 + n])),
        (encode.command(ns, v[:n]), messages.command_msg(ns, v[:n])),
        (encode.pose(ns, frame, v[0], v[1], v[2]), messages.pose_msg(ns, frame, v[0], v[1], v[2])),
        (encode.twist(ns, frame, v[0], v[1], v[2]),
         messages.twist_msg(ns, frame, v[0], v[1], v[2])),
        (encode.pose_array(ns, frame, v[:2 * n].reshape(n, 2), v[24:24 + n]),
         messages.pose_array_msg(ns, frame, v[:2 * n].reshape(n, 2), v[24:24 + n])),
    ]
    if n >= 3:
        half = n // 2 + 1  # a complex-model state of N = half - 2 links
        pairs.append((encode.model_state(ns, v[:2 * half], 'complex', half - 2, frame),
                      messages.model_state_msg(ns, v[:2 * half], 'complex', half - 2, frame)))
    if n >= 1:
        refs = (v[:n], v[12:12 + n], v[24:24 + n])
        pairs.append((encode.references(ns, refs), messages.references_msg(ns, refs)))
    for data, msg in pairs:
        assert isinstance(data, bytes)
        assert same_cdr(data, serialize_message(msg), msg), type(msg).__name__


@pytest.mark.parametrize('case', range(len(DECODERS)), ids=lambda i: DECODERS[i][0].__name__)
def test_truncated_payloads_rejected(case):
    """
    Every prefix of a valid payload: rejected, or read as rclpy reads it; never a crash.

    Fast CDR reads a sequence cut short as empty (with a message on stderr); the
    decoders reject it instead. stamp_ns reads the stamp only (the full parse that
    follows it rejects the rest).
    """
    decoder, reference, args, _ = DECODERS[case]
    x = np.linspace(-1.0, 1.0, 8)
    msgs = {decode.stamp_ns: messages.model_state_msg(7, x, 'complex', 2, 'frame'),
            decode.clock_ns: messages.clock_msg(3 * convert.NS + 5),
            decode.model_state_from: messages.model_state_msg(7, x, 'complex', 2, 'frame'),
            decode.command_from: messages.command_msg(9, x[:3]),
            decode.references_from: messages.references_msg(11, (x[:3], x[3:6], x[5:])),
            decode.pose_from: messages.pose_msg(13, 'odom', 1.0, 2.0, 0.5)}
    msg = msgs[decoder]
    data = serialize_message(msg)
    accepted = 0
    for end in range(len(data) + 1):
        cut = data[:end]
        got = outcome(decoder, cut, *args)
        if isinstance(got, tuple) and got[0] == 'rejected':
            continue
        accepted += 1
        if decoder is decode.stamp_ns:
            assert end >= 12 and got == reference(msg)
            continue
        readable = deserialize_message(cut, decoder.msg_type)  # rclpy reads it too
        assert same(got, reference(readable, *args)) and same(got, reference(msg, *args)), end
    assert accepted >= 1  # the whole payload at least


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=200), st.booleans())
def test_random_bytes_never_crash(data, plain):
    """Arbitrary payloads: a value or a ConversionError from every decoder."""
    if plain:
        data = b'\x00\x01\x00\x00' + data  # past the encapsulation check, into our parser
    for decoder, _, args, _ in DECODERS:
        outcome(decoder, data, *args)


def test_other_encodings_read_through_rclpy():
    """A big-endian payload is not ours to parse: deserialize_message reads it."""
    be = b'\x00\x00\x00\x00' + struct.pack('>iI', 12, 345)
    assert decode.clock_ns(be) == 12 * convert.NS + 345
    assert decode.stamp_ns(b'\x00\x00\x00\x00' + struct.pack('>iI', 1, 2) + b'\x00' * 24) \
        == convert.NS + 2


def test_check_rejects_a_wrong_encoder(monkeypatch):
    """AVAILABLE is False when one encoder differs from rclpy (the nodes keep objects)."""
    assert wire._check()
    wrong = (lambda ns, f, vx, vy, wz: encode.pose(ns, f, vx, vy, wz), messages.twist_msg)
    monkeypatch.setitem(wire.BUILDERS, 'twist', wrong)
    assert not wire._check()


def test_check_rejects_a_wrong_decoder(monkeypatch):
    good = decode.pose_from

    def swapped(data):
        ns, x, y, q = good(data)
        return ns, y, x, q
    swapped.msg_type, swapped.fallback = good.msg_type, good.fallback
    monkeypatch.setitem(wire.DECODERS, 'pose_from', swapped)
    assert not wire._check()


def test_codec_raw_only_without_a_bus():
    class Plain:
        intra_process_bus = None

    class OnBus:
        intra_process_bus = IntraProcessBus()
    assert wire.codec(Plain()).raw is wire.AVAILABLE
    objects = wire.codec(OnBus())
    assert not objects.raw
    msg = objects.model_state(5, np.arange(8.0), 'complex', 2)
    assert isinstance(msg, JointState)
    assert same(objects.model_state_from(msg), decode.model_state_from(serialize_message(msg)))
    assert isinstance(objects.twist(5, 'w', 1.0, 2.0, 3.0), TwistStamped)
    assert isinstance(objects.pose_array(5, 'w', np.zeros((2, 2)), np.zeros(2)), PoseArray)


@EXAMPLES
@given(n=st.integers(2, 12), frame=texts, ns=st.integers(0, 2**31 * 10**9 - 1),
       seed=st.integers(0, 2**32 - 1))
def test_complex_outputs_equal_rclpy_of_the_measurement(n, frame, ns, seed):
    """ComplexOutputs: the bytes rclpy writes for the messages of Plant.measure's values."""
    from snake_ros.core.params import SnakeParams
    from snake_ros.core.plant import Plant
    snake = SnakeParams(n_links=n)
    plant = Plant(snake)
    rng = np.random.default_rng(seed)
    x = rng.normal(size=plant.state_size) * 3.0
    u = rng.normal(size=n - 1)
    m = plant.measure(x)
    expected = (
        messages.joint_state_msg(ns, m['phi'], m['phidot'], u),
        messages.pose_msg(ns, frame, m['cm'][0], m['cm'][1], m['heading']),
        messages.twist_msg(ns, frame, m['cm_velocity'][0], m['cm_velocity'][1], m['turn_rate']),
        messages.pose_array_msg(ns, frame, m['link_positions'], m['theta']))
    got = encode.ComplexOutputs(n, snake.half_length, frame).encode(ns, x, u)
    for data, msg in zip(got, expected):
        assert same_cdr(data, serialize_message(msg), msg), type(msg).__name__


@EXAMPLES
@given(header=headers, n=st.integers(1, 12), values=st.lists(finite, min_size=40, max_size=40),
       trail=st.lists(st.tuples(finite, finite), max_size=7), keep=st.integers(1, 5),
       path=st.none() | st.lists(st.tuples(finite, finite), min_size=2, max_size=5),
       child=texts)
def test_display_encoders_equal_rclpy(header, n, values, trail, keep, path, child):
    """display_node's MarkerArray and Odometry bytes: what rclpy writes of the objects."""
    v = np.array(values)
    ring = display.Trail(keep, trail)  # the node's trail, wrapped when len(trail) > keep
    for line in (trail, [Point(x=x, y=y, z=0.0) for x, y in trail], ring):
        args = (header, v[:2 * n].reshape(n, 2), v[24:24 + n], abs(v[39]) + 0.01, line, path)
        msg = display.robot_markers(*args)
        assert len(msg.markers) == n + 3
        assert same_cdr(encode.robot_markers(*args), serialize_message(msg), msg)
    args = (header, child, v[:2], v[2], v[3:5], v[5])
    msg = display.odometry(*args)
    assert same_cdr(encode.odometry(*args), serialize_message(msg), msg)
