"""Property-based fuzzing (hypothesis) of every node input topic, in process.

Each test builds one node in its own Context, publishes fuzzed messages from a
probe node (NaN, inf, huge values, negative frequencies, arrays of the wrong
size, empty messages, undecodable bytes) and checks after each one that the
node is up, that a bad message was counted as rejected, and that the node's
state is exactly what an oracle of the valid inputs says (a bad message leaves
it unchanged). FUZZED counts the messages sent (reported in docs/testing.md).
"""

import json
import math
import os

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from ros_helpers import destroy, Probe, spin_until, wait_matched
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from snake_ros.core.control import compute_input
from snake_ros.core.gait import references
from snake_ros.core.params import ControllerGains, GaitParams, SnakeParams
from snake_ros.core.plant import Plant
from snake_ros.nodes.controller_node import ControllerNode
from snake_ros.nodes.gait_node import GaitNode
from snake_ros.nodes.parameters import SPECS
from snake_ros.nodes.sim_node import SimNode
from snake_ros.transport import convert, messages, qos
from std_msgs.msg import Float64, String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

EXAMPLES = int(os.environ.get('SNAKE_ROS_FUZZ_EXAMPLES', '200'))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
                suppress_health_check=list(HealthCheck))
FUZZED = {}

BAD_FLOATS = [math.nan, math.inf, -math.inf, 1e308, -1e308, 1e300, -1.0, 0.0, -0.0, 5e-324,
              1e9 + 1.0, -1e9 - 1.0, 2.0 * math.pi + 1e-9]
floats = st.one_of(st.sampled_from(BAD_FLOATS),
                   st.floats(allow_nan=True, allow_infinity=True),
                   st.floats(-10.0, 10.0))
GARBAGE = [b'', b'\x00\x01\x00\x00', b'\x00\x01\x00\x00' + b'\xff' * 40,
           b'\x00\x01\x00\x00\xff\xff\xff\x7f', bytes(range(256))]


def _count(topic, n=1):
    FUZZED[topic] = FUZZED.get(topic, 0) + n


def _garbage(ex, probe, msg_type, topic, qos_profile):
    """
    Undecodable payloads; return how many were sent.

    A subscription to message objects never sees them (rmw drops what it cannot
    deserialise); a raw one (a node without an intra-process bus, see
    snake_ros.transport.wire) gets each and must reject it.
    """
    pub = probe.publisher(msg_type, topic, qos_profile)
    assert wait_matched(ex, pub)
    sent = 0
    for data in GARBAGE:
        try:
            pub.publish(data)
            sent += 1
        except Exception:  # noqa: BLE001 - rmw refuses some payloads at the sender
            pass
        _count(topic)
    for _ in range(10):
        ex.spin_once(timeout_sec=0.01)
    return sent


# -- gait_node ------------------------------------------------------------------------
GAIT_TOPICS = {'gait/amplitude': 'amplitude', 'gait/frequency': 'frequency',
               'gait/phase_shift': 'phase_shift', 'gait/offset': 'offset',
               'gait/heading': 'heading_ref'}


def gait_accepts(name, value, params):
    """The oracle: would ``name`` = ``value`` be accepted given the other ``params``?"""
    if not math.isfinite(value):
        return False
    spec = SPECS[name]
    # rclpy accepts values at the edges of a range within a relative 1e-6
    edge = any(math.isclose(value, b, rel_tol=1e-6) for b in (spec.low, spec.high))
    if not (spec.low <= value <= spec.high or edge):
        return False
    if name == 'amplitude' and value > params['max_amplitude']:
        return False
    if name == 'offset' and abs(value) > params['max_offset']:
        return False
    return True


def test_gait_inputs_fuzzed(ros_context):
    """Every gait input topic: bad values rejected and counted, the gait unchanged."""
    names = ('amplitude', 'frequency', 'phase_shift', 'offset', 'heading_ref')
    gait = GaitNode(context=ros_context, parameter_overrides=[
        Parameter('n_links', value=6), Parameter('transition_time', value=0.0),
        Parameter('heading_mode', value='heading')])
    probe = Probe(ros_context)
    params_msgs = probe.listen(String, 'gait/parameters', qos.LATCHED)
    refs = probe.listen(JointTrajectory, 'joint_references', qos.STATE)
    clock = probe.publisher(Clock, '/clock', qos.CLOCK_PUBLISHER)
    pubs = {t: probe.publisher(Float64, t, qos.COMMAND) for t in GAIT_TOPICS}
    pose = probe.publisher(PoseStamped, 'cm_pose', qos.STATE)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(gait)
    ex.add_node(probe)
    model = {n: gait.get_parameter(n).value for n in names + ('max_amplitude', 'max_offset')}
    try:
        for p in list(pubs.values()) + [pose, clock]:
            assert wait_matched(ex, p)

        @FUZZ
        @given(topic=st.sampled_from(sorted(GAIT_TOPICS)), value=floats)
        def one(topic, value):
            name = GAIT_TOPICS[topic]
            r0 = gait.rejected
            ok = gait_accepts(name, value, model)
            pubs[topic].publish(Float64(data=value))
            _count(topic)
            if ok:
                assert spin_until(ex, lambda: gait.get_parameter(name).value == value, 5.0)
                model[name] = value
            else:
                assert spin_until(ex, lambda: gait.rejected == r0 + 1, 5.0), (topic, value)
            assert gait.rejected == r0 + (0 if ok else 1)
            for n in names:
                assert gait.get_parameter(n).value == model[n], (n, topic, value)

        one()

        @FUZZ
        @given(q=st.lists(floats, min_size=4, max_size=4))
        def one_pose(q):
            # heading mode: cm_pose sets the measured heading; non-finite is rejected
            msg = PoseStamped()
            msg.pose.orientation.x, msg.pose.orientation.y = q[0], q[1]
            msg.pose.orientation.z, msg.pose.orientation.w = q[2], q[3]
            finite = all(math.isfinite(v) for v in q) and \
                math.isfinite(convert.quaternion_to_yaw(msg.pose.orientation)) and \
                sum(v * v for v in q) > 1e-12
            r0, h0 = gait.rejected, gait._heading
            pose.publish(msg)
            _count('cm_pose')
            if finite:
                want = convert.quaternion_to_yaw(msg.pose.orientation)
                assert spin_until(ex, lambda: gait._heading == want, 5.0)
            else:
                assert spin_until(ex, lambda: gait.rejected == r0 + 1, 5.0)
                assert gait._heading == h0 or (h0 != h0 and gait._heading != gait._heading)

        one_pose()
        for t in GAIT_TOPICS:
            _garbage(ex, probe, Float64, t, qos.COMMAND)
        # /clock and cm_pose garbage: rejected by the raw subscriptions (best-effort /clock,
        # depth 1: some of a burst may be dropped before the node), nothing else changes
        for msg_type, topic, profile in ((Clock, '/clock', qos.CLOCK_PUBLISHER),
                                         (PoseStamped, 'cm_pose', qos.STATE)):
            r0, h0 = gait.rejected, gait._heading
            sent = _garbage(ex, probe, msg_type, topic, profile)
            if gait._wire.raw:
                assert spin_until(ex, lambda: gait.rejected > r0, 5.0), topic
            spin_until(ex, lambda: False, 0.05)
            assert r0 <= gait.rejected <= r0 + sent and gait._heading == h0, topic
        # still up: references for a tick, finite, right size; the count is on the topic
        clock.publish(messages.clock_msg(convert.sec_to_ns(1.0)))
        assert spin_until(ex, lambda: refs and convert.stamp_to_ns(refs[-1].header.stamp)
                          == convert.sec_to_ns(1.0), 5.0)
        pts = refs[-1].points[0]
        assert len(pts.positions) == 5 and np.all(np.isfinite(pts.positions))
        assert spin_until(ex, lambda: params_msgs and json.loads(params_msgs[-1].data)[
            'rejected'] == gait.rejected, 5.0)
        assert gait.rejected > 0
    finally:
        destroy(ex, [gait, probe])


# -- sim_node -------------------------------------------------------------------------
N = 5


def command_strategy():
    efforts = st.one_of(
        st.lists(floats, min_size=0, max_size=12),
        st.lists(st.floats(-1.0, 1.0), min_size=N - 1, max_size=N - 1),
        st.lists(st.sampled_from([0.0, 0.5, math.nan, math.inf, 1e7, -1e300]),
                 min_size=N - 1, max_size=N - 1))
    return st.tuples(efforts, st.booleans(), st.integers(0, 3))


def test_sim_commands_fuzzed(ros_context):
    """joint_commands: invalid ones counted, the step uses the last good command."""
    sim = SimNode(context=ros_context, parameter_overrides=[
        Parameter('n_links', value=N), Parameter('control_rate', value=200.0)])
    probe = Probe(ros_context)
    states = probe.listen(JointState, 'model_state', qos.STATE)
    diags = probe.listen(DiagnosticArray, 'diagnostics', qos.STATE)
    cmd = probe.publisher(JointState, 'joint_commands', qos.STATE)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(sim)
    ex.add_node(probe)
    plant = Plant(SnakeParams(n_links=N))
    dt = 1.0 / 200.0
    model = dict(x=plant.initial_state(), good=np.zeros(N - 1), rejected=0, stale=0)
    try:
        assert wait_matched(ex, cmd)
        assert spin_until(ex, lambda: sim._started, 5.0)

        @FUZZ
        @given(case=command_strategy())
        def one(case):
            efforts, right_stamp, names = case
            k = sim.counters['steps']
            ns = convert.sec_to_ns(k * dt) if right_stamp else convert.sec_to_ns(k * dt) + 7
            msg = JointState(effort=[float(e) for e in efforts],
                             name=[f'joint_{i}' for i in range(names)])
            msg.header.stamp = convert.ns_to_stamp(ns)
            cmd.publish(msg)
            _count('joint_commands')
            if not right_stamp:
                model['stale'] += 1
                assert spin_until(ex, lambda: sim.counters['stale_commands'] == model['stale'])
                assert sim.counters['steps'] == k
                return
            u = np.array(efforts, float)
            valid = u.size == N - 1 and np.all(np.isfinite(u)) and np.all(np.abs(u) <= 1e6)
            assert spin_until(ex, lambda: sim.counters['steps'] == k + 1, 5.0)
            if valid:
                model['good'] = u
            else:
                model['rejected'] += 1
            model['x'] = plant.step(model['x'], model['good'], dt, k * dt)
            assert sim.counters['rejected_commands'] == model['rejected']
            np.testing.assert_allclose(sim.state, model['x'], rtol=0, atol=1e-12)

        one()
        k = sim.counters['steps']
        before = sim.counters['rejected_commands'] + sim.counters['stale_commands']
        sent = _garbage(ex, probe, JointState, 'joint_commands', qos.STATE)
        # raw: each payload rejected, or stale (a stamp that parses but is not t_k); no step
        seen = sent if sim._wire.raw else 0
        assert spin_until(ex, lambda: sim.counters['rejected_commands']
                          + sim.counters['stale_commands'] == before + seen, 5.0)
        spin_until(ex, lambda: False, 0.05)
        assert sim.counters['rejected_commands'] + sim.counters['stale_commands'] == before + seen
        assert sim.counters['steps'] == k
        model['rejected'] = sim.counters['rejected_commands']
        assert model['rejected'] > 0
        # the counters are on the diagnostics topic (1 Hz)
        n0 = len(diags)
        assert spin_until(ex, lambda: len(diags) > n0, 5.0)
        values = {kv.key: kv.value for kv in diags[-1].status[0].values}
        assert int(values['rejected_commands']) == model['rejected']
        assert not sim.finished and not sim.diverged
        assert states
    finally:
        destroy(ex, [sim, probe])


# -- controller_node ------------------------------------------------------------------
def test_controller_inputs_fuzzed(ros_context):
    """model_state and joint_references: invalid ones counted; commands still right."""
    n = 6
    snake = SnakeParams(n_links=n)
    ctrl = ControllerNode(context=ros_context, parameter_overrides=[
        Parameter('n_links', value=n)])
    probe = Probe(ros_context)
    cmds = probe.listen(JointState, 'joint_commands', qos.STATE)
    diags = probe.listen(DiagnosticArray, 'diagnostics', qos.STATE)
    state_pub = probe.publisher(JointState, 'model_state', qos.STATE)
    refs_pub = probe.publisher(JointTrajectory, 'joint_references', qos.STATE)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(ctrl)
    ex.add_node(probe)
    counts = dict(rejected_states=0, rejected_references=0)
    try:
        assert wait_matched(ex, state_pub) and wait_matched(ex, refs_pub)

        @FUZZ
        @given(which=st.booleans(), pos=st.lists(floats, max_size=2 * n + 6),
               vel=st.lists(floats, max_size=2 * n + 6), points=st.integers(0, 3),
               same=st.booleans())
        def one(which, pos, vel, points, same):
            if same:
                vel = list(pos)
            if which:  # a state
                msg = JointState(position=[float(v) for v in pos],
                                 velocity=[float(v) for v in vel])
                msg.header.stamp = convert.ns_to_stamp(123)
                x = np.array(pos + vel, float)
                valid = len(pos) == len(vel) == n + 2 and np.all(np.isfinite(x))
                key, topic = 'rejected_states', 'model_state'
                state_pub.publish(msg)
            else:
                msg = JointTrajectory()
                msg.header.stamp = convert.ns_to_stamp(456)
                msg.points = [JointTrajectoryPoint(positions=[float(v) for v in pos],
                                                   velocities=[float(v) for v in vel],
                                                   accelerations=[float(v) for v in vel])
                              for _ in range(points)]
                valid = points == 1 and len(pos) == len(vel) == n - 1 and \
                    np.all(np.isfinite(pos + vel))
                key, topic = 'rejected_references', 'joint_references'
                refs_pub.publish(msg)
            _count(topic)
            if not valid:
                counts[key] += 1
                assert spin_until(ex, lambda: ctrl.counters[key] == counts[key], 5.0), \
                    (topic, pos, vel, points)
            else:
                spin_until(ex, lambda: False, 0.02)
            assert ctrl.counters[key] == counts[key]

        one()
        for msg_type, topic, key in ((JointState, 'model_state', 'rejected_states'),
                                     (JointTrajectory, 'joint_references',
                                      'rejected_references')):
            sent = _garbage(ex, probe, msg_type, topic, qos.STATE)
            if ctrl._wire.raw:  # each rejected (as the object path rejects what rmw drops)
                counts[key] += sent
                assert spin_until(ex, lambda: ctrl.counters[key] == counts[key], 5.0), topic
            spin_until(ex, lambda: False, 0.05)
            assert ctrl.counters[key] == counts[key]
        assert counts['rejected_states'] > 0 and counts['rejected_references'] > 0
        # after all that: a valid pair gives the command of compute_input
        gait = GaitParams()
        ns = convert.sec_to_ns(2.0)
        x = np.concatenate([np.linspace(-0.1, 0.1, n), [0.3, -0.2],
                            np.full(n, 0.05), [0.01, 0.02]])
        r = references(gait.omega * 2.0, n, gait)
        state_pub.publish(messages.model_state_msg(ns, x, 'complex', n))
        refs_pub.publish(messages.references_msg(ns, r))
        assert spin_until(ex, lambda: any(convert.stamp_to_ns(m.header.stamp) == ns
                                          for m in cmds), 5.0)
        msg = [m for m in cmds if convert.stamp_to_ns(m.header.stamp) == ns][-1]
        want = compute_input('linearizing', x, r, snake, gains=ControllerGains())
        np.testing.assert_allclose(msg.effort, want, rtol=0, atol=1e-12)
        # the counters are on the diagnostics topic
        n0 = len(diags)
        assert spin_until(ex, lambda: len(diags) > n0, 5.0)
        values = {kv.key: kv.value for kv in diags[-1].status[0].values}
        for key, value in counts.items():
            assert int(values[key]) == value
    finally:
        destroy(ex, [ctrl, probe])


def test_report_fuzzed_counts():
    """Print the messages fuzzed per topic (run after the fuzz tests of this file)."""
    print(f'FUZZED {sum(FUZZED.values())} messages: {FUZZED}')
