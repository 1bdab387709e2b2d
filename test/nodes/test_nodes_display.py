"""display_node: markers form the robot, odom is the CM in REP 105 frames, rate, path, trail."""

import math

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from ros_helpers import destroy, Probe, spin_until, wait_matched
from sensor_msgs.msg import JointState
from snake_ros.nodes.display_node import DisplayNode
from snake_ros.nodes.intra_process import IntraProcessBus
from snake_ros.transport import convert, messages, qos
from visualization_msgs.msg import Marker, MarkerArray

N = 6
L = 0.2


def _state(rng):
    """A complex-model state (2N + 4): angles, CM, rates, CM velocity."""
    theta = rng.uniform(-1.0, 1.0, N)
    return np.concatenate([theta, rng.uniform(-2, 2, 2), rng.uniform(-1, 1, N),
                           rng.uniform(-1, 1, 2)])


def _setup(ctx, intra_process=None, **params):
    params = dict(dict(n_links=N, link_length=L, max_display_wall_rate=0.0), **params)
    node = DisplayNode(context=ctx, intra_process=intra_process,
                       parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
    probe = Probe(ctx)
    markers = probe.listen(MarkerArray, 'markers', qos.STATE)
    odom = probe.listen(Odometry, 'odom', qos.STATE)
    pub = probe.publisher(JointState, 'model_state', qos.STATE)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(probe)
    assert wait_matched(ex, pub)
    assert spin_until(ex, lambda: probe.count_publishers('markers') >= 1)
    return node, probe, markers, odom, pub, ex


def _send(ex, node, pub, t, x):
    ns = convert.sec_to_ns(t)
    pub.publish(messages.model_state_msg(ns, x, 'complex', N))
    assert spin_until(ex, lambda: node.last_stamp == ns)


def _by_ns(msg, ns):
    return [m for m in msg.markers if m.ns == ns]


def _yaw(q):
    return 2.0 * math.atan2(q.z, q.w)


def test_markers_are_a_chain_of_links_and_odom_is_the_cm(ros_context):
    """Link boxes of length L joined end to end, head at link N's front, odom = mean of links."""
    node, probe, markers, odom, pub, ex = _setup(ros_context)
    try:
        x = _state(np.random.default_rng(3))
        _send(ex, node, pub, 0.0, x)
        assert spin_until(ex, lambda: markers and odom)
        msg = markers[-1]
        links = _by_ns(msg, 'links')
        assert len(links) == N
        ends = []
        for i, m in enumerate(links):
            assert m.type == Marker.CUBE and m.header.frame_id == 'world'
            assert math.isclose(m.scale.x, L)
            yaw = _yaw(m.pose.orientation)
            assert math.isclose(math.remainder(yaw - x[i], 2 * math.pi), 0.0, abs_tol=1e-12)
            c = np.array([m.pose.position.x, m.pose.position.y])
            d = 0.5 * L * np.array([math.cos(yaw), math.sin(yaw)])
            ends.append((c - d, c + d))
        for (_, front), (back, _) in zip(ends[:-1], ends[1:]):
            np.testing.assert_allclose(front, back, atol=1e-12)  # joints: the links touch
        centres = np.array([[m.pose.position.x, m.pose.position.y] for m in links])
        head = _by_ns(msg, 'head')[0]
        np.testing.assert_allclose([head.pose.position.x, head.pose.position.y], ends[-1][1],
                                   atol=1e-12)
        o = odom[-1]
        assert (o.header.frame_id, o.child_frame_id) == ('odom', 'base_link')
        # equal link masses: the CM is the mean of the link CMs, and the state's p
        np.testing.assert_allclose([o.pose.pose.position.x, o.pose.pose.position.y],
                                   centres.mean(axis=0), atol=1e-12)
        np.testing.assert_allclose(centres.mean(axis=0), x[N:N + 2], atol=1e-12)
        heading = _yaw(o.pose.pose.orientation)
        assert math.isclose(math.remainder(heading - x[:N].mean(), 2 * math.pi), 0.0,
                            abs_tol=1e-12)
        # twist in base_link: rotated back by the heading it is the state's pdot
        v = o.twist.twist.linear
        c, s = math.cos(heading), math.sin(heading)
        np.testing.assert_allclose([c * v.x - s * v.y, s * v.x + c * v.y], x[-2:], atol=1e-12)
        assert math.isclose(o.twist.twist.angular.z, x[N + 2:2 * N + 2].mean(), abs_tol=1e-12)
        assert node.rejected == 0
    finally:
        destroy(ex, [node, probe])


def test_display_rate_in_sim_time_and_bounded_trail(ros_context):
    """At 100 Hz of states and display_rate 10 Hz: one display per 0.1 s of stamps."""
    node, probe, markers, odom, pub, ex = _setup(ros_context, display_rate=10.0,
                                                 trail_length=3)
    try:
        rng = np.random.default_rng(5)
        for k in range(101):
            _send(ex, node, pub, k * 0.01, _state(rng))
        assert spin_until(ex, lambda: len(odom) == 11)
        stamps = [convert.stamp_to_ns(o.header.stamp) for o in odom]
        assert stamps == [convert.sec_to_ns(k * 0.01) for k in range(0, 101, 10)]
        trail = _by_ns(markers[-1], 'trail')[0]
        assert len(trail.points) == 3
        assert [(p.x, p.y) for p in trail.points] == [
            (o.pose.pose.position.x, o.pose.pose.position.y) for o in odom[-3:]]
        _send(ex, node, pub, 0.0, _state(rng))  # time went back: a new run, trail cleared
        assert spin_until(ex, lambda: len(odom) == 12)
        assert _by_ns(markers[-1], 'trail')[0].action == Marker.DELETE
    finally:
        destroy(ex, [node, probe])


def _path(points, frame='world'):
    msg = Path()
    msg.header.frame_id = frame
    for x, y in points:
        p = PoseStamped()
        p.pose.position.x, p.pose.position.y = float(x), float(y)
        msg.poses.append(p)
    return msg


def _drawn(msg):
    """The points of the path marker, or None (DELETE: no path drawn)."""
    line = _by_ns(msg, 'path')[0]
    if line.action == Marker.DELETE:
        return None
    assert line.type == Marker.LINE_STRIP
    return [(p.x, p.y) for p in line.points]


def test_path_drawn_and_bad_paths_rejected(ros_context):
    """guidance/path is drawn through its waypoints; one pose, NaN, another frame: the old kept."""
    node, probe, markers, odom, pub, ex = _setup(ros_context)
    path_pub = probe.publisher(Path, 'guidance/path', qos.LATCHED)
    try:
        assert wait_matched(ex, path_pub)
        _send(ex, node, pub, 0.0, _state(np.random.default_rng(1)))
        assert spin_until(ex, lambda: markers)
        assert _drawn(markers[-1]) is None  # none yet
        good = [(0.0, 0.5), (30.0, 0.5), (30.0, 10.0)]
        path_pub.publish(_path(good))
        assert spin_until(ex, lambda: _drawn(markers[-1]) is not None)
        assert _drawn(markers[-1]) == good
        for bad in (_path([(1.0, 1.0)]), _path([(0.0, 0.0), (math.nan, 1.0)]),
                    _path(good[:2], frame='map')):
            before = node.rejected
            path_pub.publish(bad)
            assert spin_until(ex, lambda: node.rejected == before + 1)
        n = len(markers)
        _send(ex, node, pub, 1.0, _state(np.random.default_rng(2)))
        assert spin_until(ex, lambda: len(markers) > n)
        assert _drawn(markers[-1]) == good
        path_pub.publish(_path([]))  # guidance has no path (any more): none drawn
        assert spin_until(ex, lambda: _drawn(markers[-1]) is None)
        assert node.rejected == 3
    finally:
        destroy(ex, [node, probe])


def test_the_path_drawn_is_the_one_guidance_follows(ros_context):
    """A path guidance accepts is drawn; one it rejects (a zero-length segment) never is."""
    from snake_ros.nodes.guidance_node import GuidanceNode
    guidance = GuidanceNode(context=ros_context, parameter_overrides=[
        Parameter('waypoints', value='0,0.5 30,0.5')])
    node, probe, markers, odom, pub, ex = _setup(ros_context)
    ex.add_node(guidance)
    path_pub = probe.publisher(Path, 'path', qos.COMMAND)
    try:
        assert wait_matched(ex, path_pub)
        _send(ex, node, pub, 0.0, _state(np.random.default_rng(7)))
        assert spin_until(ex, lambda: markers and _drawn(markers[-1]) is not None)
        assert _drawn(markers[-1]) == [(0.0, 0.5), (30.0, 0.5)]  # the waypoints at start
        first = [(0.0, 0.0), (2.0, 0.0), (2.0, 3.0)]
        path_pub.publish(_path(first))
        assert spin_until(ex, lambda: _drawn(markers[-1]) == first)
        bad = [(0.0, 0.0), (1.0, 1.0), (1.0, 1.0)]  # finite, two or more poses: drawable
        path_pub.publish(_path(bad))
        assert spin_until(ex, lambda: guidance.rejected == 1)
        last = [(5.0, 5.0), (6.0, 5.0)]
        path_pub.publish(_path(last))  # after the bad one on the same topic
        assert spin_until(ex, lambda: _drawn(markers[-1]) == last)
        drawn = [_drawn(m) for m in markers]
        assert bad not in drawn and first in drawn
        assert node.rejected == 0
    finally:
        ex.remove_node(guidance)
        guidance.destroy_node()
        destroy(ex, [node, probe])


def test_bad_states_rejected(ros_context):
    """A state of the wrong size or with NaN is counted, nothing is published, the node runs."""
    node, probe, markers, odom, pub, ex = _setup(ros_context)
    try:
        x = _state(np.random.default_rng(4))
        pub.publish(messages.model_state_msg(5, x[:-2], 'complex', N - 1))
        assert spin_until(ex, lambda: node.rejected == 1)
        x_nan = x.copy()
        x_nan[0] = math.nan
        pub.publish(messages.model_state_msg(6, x_nan, 'complex', N))
        assert spin_until(ex, lambda: node.rejected == 2)
        _send(ex, node, pub, 1.0, x)
        assert spin_until(ex, lambda: odom)
        assert len(odom) == 1
    finally:
        destroy(ex, [node, probe])


def test_wall_rate_limit_when_every_state_is_taken(ros_context):
    """On the bus (every state taken), states faster than max_display_wall_rate: not all drawn."""
    node, probe, markers, odom, pub, ex = _setup(ros_context, IntraProcessBus(),
                                                 display_rate=1000.0, max_display_wall_rate=0.5)
    try:
        rng = np.random.default_rng(6)
        for k in range(5):  # 1 ms of sim time apart: each one due by display_rate
            _send(ex, node, pub, k * 0.001, _state(rng))
        assert spin_until(ex, lambda: odom)
        assert node.published == 1  # all within 2 s of wall time: only the first one
    finally:
        destroy(ex, [node, probe])


def _until_taken(ex, node, pub, t, x, timeout=15.0):
    """Publish the state of ``t`` until the node took it (a subscription made meanwhile)."""
    ns = convert.sec_to_ns(t)
    msg = messages.model_state_msg(ns, x, 'complex', N)

    def taken():
        if node.last_stamp == ns:
            return True
        pub.publish(msg)
        return False
    assert spin_until(ex, taken, timeout, step=0.1)


def test_polled_states_wake_the_node_once_a_poll(ros_context):
    """On the middleware with a wall-rate limit the newest state is polled, the rest never taken.

    Set at run time (from every state taken to polled and back). A burst of states
    published without spinning: what is displayed in the end is the last one, and far
    fewer states were taken than sent (each poll takes one, the newest).
    """
    node, probe, markers, odom, pub, ex = _setup(ros_context, display_rate=1000.0)
    try:
        rng = np.random.default_rng(8)
        _send(ex, node, pub, 0.0, _state(rng))  # every state taken
        assert spin_until(ex, lambda: node.published == 1)
        assert node.set_parameters([Parameter('max_display_wall_rate', value=2.0)])[0].successful
        _until_taken(ex, node, pub, 0.005, _state(rng))  # the new subscription matched
        taken = node.taken
        burst = [convert.sec_to_ns(0.01 + 0.001 * k) for k in range(50)]
        for ns in burst:
            pub.publish(messages.model_state_msg(ns, _state(rng), 'complex', N))
        assert spin_until(ex, lambda: odom and convert.stamp_to_ns(odom[-1].header.stamp)
                          == burst[-1], 15.0)
        assert node.taken - taken < len(burst) // 2
        assert node.rejected == 0
        assert node.set_parameters([Parameter('max_display_wall_rate', value=0.0)])[0].successful
        _until_taken(ex, node, pub, 1.0, _state(rng))
        taken = node.taken
        for k in range(1, 6):
            _send(ex, node, pub, 1.0 + 0.001 * k, _state(rng))  # each one taken again
        assert node.taken == taken + 5
    finally:
        destroy(ex, [node, probe])
