"""Times and angles (transport.convert), message objects (messages) and back (parse)."""

import math

import numpy as np
import pytest
from snake_ros.transport import _fast_msgs, convert, messages, parse


def test_stamps_roundtrip():
    for ns in (0, 1, 999_999_999, 1_000_000_000, 12_345_678_901):
        assert convert.stamp_to_ns(convert.ns_to_stamp(ns)) == ns
    assert convert.sec_to_ns(0.37) == 370_000_000


def test_yaw_and_wrap():
    for yaw in (-3.0, -0.5, 0.0, 1.0, 3.1):
        q = convert.yaw_to_quaternion(yaw)

        class Q:
            x, y, z, w = q
        assert abs(convert.quaternion_to_yaw(Q) - yaw) < 1e-12
    assert abs(convert.wrap_angle(3 * math.pi) + math.pi) < 1e-12
    assert abs(convert.wrap_angle(0.25)) - 0.25 < 1e-15


def test_model_state_and_command_roundtrip():
    x = np.arange(24, dtype=float) * 0.1
    msg = messages.model_state_msg(5, x, 'complex', 10)
    assert msg.name[0] == 'theta_1' and msg.name[-1] == 'p_y'
    ns, y = parse.model_state_from_msg(msg)
    assert ns == 5 and np.array_equal(x, y)
    ns, u = parse.command_from_msg(messages.command_msg(7, [1.0, 2.0]), 2)
    assert ns == 7 and list(u) == [1.0, 2.0]
    for bad in ([1.0], [math.nan, 0.0], [0.0, math.inf]):
        with pytest.raises(convert.ConversionError):
            parse.command_from_msg(messages.command_msg(0, bad), 2)


def _same_wire_bytes(msg, want):
    """serialize_message of both agree on every byte of the message.

    Not ``==`` on the two buffers: Fast CDR leaves alignment padding uninitialised
    (see snake_ros.transport.cdr), so equal messages can serialise to buffers that
    differ there; each must decode to ``want`` and match the zero-padded encoding.
    """
    from rclpy.serialization import deserialize_message, serialize_message
    from snake_ros.transport import cdr
    a, b = serialize_message(msg), serialize_message(want)
    return (deserialize_message(a, type(want)) == want
            and cdr.same_cdr(cdr.serialize(msg), a, want)
            and cdr.same_cdr(cdr.serialize(want), b, want))


def test_link_poses_equal_the_generated_constructors():
    """The constructor-free Pose path gives the message (and bytes) the generated code does."""
    from geometry_msgs.msg import Point, Pose, PoseArray, Quaternion
    rng = np.random.default_rng(3)
    positions, yaws = rng.normal(size=(7, 2)), rng.uniform(-4.0, 4.0, 7)
    msg = messages.pose_array_msg(1_500_000_000, 'world', positions, yaws)
    ref = PoseArray()
    ref.header.stamp.sec, ref.header.stamp.nanosec = 1, 500_000_000
    ref.header.frame_id = 'world'
    ref.poses = [Pose(position=Point(x=float(x), y=float(y)),
                      orientation=Quaternion(z=math.sin(0.5 * a), w=math.cos(0.5 * a)))
                 for (x, y), a in zip(positions, yaws)]
    assert msg == ref
    assert _same_wire_bytes(msg, ref)
    assert [convert.quaternion_to_yaw(p.orientation) for p in msg.poses] == pytest.approx(
        [convert.wrap_angle(a) for a in yaws], abs=1e-12)


def test_path_msg_holds_the_waypoints_yawed_along_their_segments():
    """guidance/path: one pose per waypoint, in the path's frame and stamp, along its segment."""
    from nav_msgs.msg import Path
    msg = messages.path_msg(2_250_000_000, 'world', [(0.0, 0.5), (3.0, 0.5), (3.0, -1.0)])
    assert isinstance(msg, Path)
    assert msg.header.frame_id == 'world'
    assert convert.stamp_to_ns(msg.header.stamp) == 2_250_000_000
    assert [(p.pose.position.x, p.pose.position.y, p.pose.position.z) for p in msg.poses] == [
        (0.0, 0.5, 0.0), (3.0, 0.5, 0.0), (3.0, -1.0, 0.0)]
    assert all(p.header == msg.header for p in msg.poses)
    assert [convert.quaternion_to_yaw(p.pose.orientation) for p in msg.poses] == pytest.approx(
        [0.0, -math.pi / 2, -math.pi / 2], abs=1e-12)
    empty = messages.path_msg(0, 'map', [])
    assert empty.poses == [] and empty.header.frame_id == 'map'
    single = messages.path_msg(0, 'world', np.array([[1.0, 2.0]]))
    assert convert.quaternion_to_yaw(single.poses[0].pose.orientation) == 0.0


def test_constructor_free_messages_equal_the_generated_constructors():
    """Each per-period message equals (value, field types and bytes) one built field by field."""
    import array

    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    rng = np.random.default_rng(5)
    ns = 2_750_000_123
    stamp = Time(sec=2, nanosec=750_000_123)
    x, u = rng.normal(size=24), rng.normal(size=9)
    refs = tuple(rng.normal(size=9) for _ in range(3))
    built = {}
    ref = JointState(name=[f'theta_{i}' for i in range(1, 11)] + ['p_x', 'p_y'],
                     position=x[:12].tolist(), velocity=x[12:].tolist())
    ref.header.stamp, ref.header.frame_id = stamp, 'world'
    built['model_state'] = (messages.model_state_msg(ns, x, 'complex', 10), ref)
    ref = JointState(name=[f'joint_{i}' for i in range(1, 10)], effort=u.tolist())
    ref.header.stamp = stamp
    built['command'] = (messages.command_msg(ns, u), ref)
    ref = JointState(name=[f'joint_{i}' for i in range(1, 10)], position=refs[0].tolist(),
                     velocity=refs[1].tolist(), effort=u.tolist())
    ref.header.stamp = stamp
    built['joint_states'] = (messages.joint_state_msg(ns, refs[0], refs[1], u), ref)
    ref = JointTrajectory(joint_names=[f'joint_{i}' for i in range(1, 10)], points=[
        JointTrajectoryPoint(positions=refs[0].tolist(), velocities=refs[1].tolist(),
                             accelerations=refs[2].tolist())])
    ref.header.stamp = stamp
    built['references'] = (messages.references_msg(ns, refs), ref)
    ref = PoseStamped()
    ref.header.stamp, ref.header.frame_id = stamp, 'odom'
    ref.pose.position.x, ref.pose.position.y = 1.25, -0.5
    ref.pose.orientation.z, ref.pose.orientation.w = math.sin(0.35), math.cos(0.35)
    built['pose'] = (messages.pose_msg(ns, 'odom', 1.25, -0.5, 0.7), ref)
    ref = TwistStamped()
    ref.header.stamp, ref.header.frame_id = stamp, 'world'
    ref.twist.linear.x, ref.twist.linear.y, ref.twist.angular.z = 0.5, -0.125, 2.0
    built['twist'] = (messages.twist_msg(ns, 'world', 0.5, -0.125, 2.0), ref)
    built['clock'] = (messages.clock_msg(ns), Clock(clock=stamp))
    for name, (msg, want) in built.items():
        assert msg == want, name
        assert _fast_msgs.same_build(msg, want), name
        assert _same_wire_bytes(msg, want), name
    assert isinstance(built['model_state'][0].position, array.array)
    assert not _fast_msgs.same_build(JointState(position=[1.0]), JointState(position=[2.0]))
    from geometry_msgs.msg import Point
    assert Point(x=1.0) == Point(x=1) and not _fast_msgs.same_build(Point(x=1.0), Point(x=1))
    # on this install every constructor-free builder passed its import-time check
    for name, build in vars(messages._build).items():
        assert build is _fast_msgs.FAST[name], name


def test_choose_falls_back_when_the_fast_builder_differs():
    """A fast builder that builds something else, or raises, is not used."""
    from builtin_interfaces.msg import Time

    def public(ns):
        return Time(sec=ns)

    def wrong(ns):
        return Time(sec=ns + 1)

    def broken(ns):
        raise AttributeError('no such slot')

    assert not _fast_msgs.agrees(wrong, public, (Time,), [(1,)])
    assert not _fast_msgs.agrees(broken, public, (Time,), [(1,)])
    assert _fast_msgs.agrees(public, public, (Time,), [(1,)])
    chosen = _fast_msgs.choose({'clock': messages.PUBLIC_BUILDERS['clock']},
                               {'clock': lambda ns: wrong(ns)})
    assert chosen.clock is messages.PUBLIC_BUILDERS['clock']


def _every_loop_message():
    """Each per-period message of the loop, from fixed arrays (a list of messages)."""
    rng = np.random.default_rng(11)
    x, u = rng.normal(size=24), rng.normal(size=9)
    refs = tuple(rng.normal(size=(4, 9)) for _ in range(3))
    ns = 3_250_000_017
    return [messages.clock_msg(ns), messages.model_state_msg(ns, x, 'complex', 10),
            messages.model_state_msg(ns, x[:22], 'simplified', 9, 'odom'),
            messages.joint_state_msg(ns, x[:9], x[9:18], u), messages.command_msg(ns, u),
            messages.references_msg(ns, refs, 10_000_000),
            messages.references_msg(ns, tuple(r[0] for r in refs)),
            messages.pose_msg(ns, 'world', 1.5, -0.25, 2.0),
            messages.twist_msg(ns, 'world', 0.5, 0.25, -1.0),
            messages.pose_array_msg(ns, 'world', rng.normal(size=(10, 2)), rng.normal(size=10)),
            messages.pose_array_msg(ns, '', np.empty((0, 2)), ()),
            messages.planar_pose(1.0, 2.0, 0.5, 0.75), messages.planar_twist(1.0, 2.0, 3.0)]


def test_public_constructors_when_the_slots_differ(monkeypatch):
    """A message class whose slots are not its fields: every builder falls back, same messages.

    As a rosidl with another slot layout would: Time gets one more slot name, so every
    builder (all of them fill a Time, a Pose or a Twist) is replaced by its twin with
    the generated constructors, and each loop message is the same, field types and
    bytes included.
    """
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import Pose, Twist

    fast = _every_loop_message()
    for cls in (Time, Pose, Twist):
        monkeypatch.setattr(cls, '__slots__', list(cls.__slots__) + ['_renamed'])
    chosen = _fast_msgs.choose(messages.PUBLIC_BUILDERS)
    for name, build in vars(chosen).items():
        assert build is messages.PUBLIC_BUILDERS[name], name
    monkeypatch.setattr(messages, '_build', chosen)
    public = _every_loop_message()
    for a, b in zip(fast, public):
        assert _fast_msgs.same_build(a, b), type(a).__name__
        assert _same_wire_bytes(a, b), type(a).__name__


def test_references_roundtrip():
    refs = (np.array([0.1, 0.2]), np.array([1.0, 2.0]), np.array([-1.0, -2.0]))
    stamps, back = parse.references_from_msg(messages.references_msg(3, refs))
    assert stamps == (3,) and all(np.array_equal([a], b) for a, b in zip(refs, back))
    # several points: point j holds the references of stamp + j * step
    chunk = tuple(np.outer([1.0, 2.0, 3.0], r) for r in refs)
    msg = messages.references_msg(1_999_999_999, chunk, 700_000_000)
    assert [(p.time_from_start.sec, p.time_from_start.nanosec) for p in msg.points] == [
        (0, 0), (0, 700_000_000), (1, 400_000_000)]
    stamps, back = parse.references_from_msg(msg)
    assert stamps == (1_999_999_999, 2_699_999_999, 3_399_999_999)
    assert all(np.array_equal(a, b) for a, b in zip(chunk, back))


@pytest.mark.parametrize('offsets, reason', [
    ([(0, 0), (0, 0)], 'rise'), ([(0, 5), (0, 4)], 'rise'), ([(-1, 0)], 'negative')])
def test_references_times_must_rise(offsets, reason):
    refs = tuple(np.ones((len(offsets), 2)) for _ in range(3))
    msg = messages.references_msg(0, refs)
    for pt, (sec, nanosec) in zip(msg.points, offsets):
        pt.time_from_start.sec, pt.time_from_start.nanosec = sec, nanosec
    with pytest.raises(convert.ConversionError, match=reason):
        parse.references_from_msg(msg)
