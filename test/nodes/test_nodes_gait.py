"""gait_node: references (9)-(11), rejected inputs, phase continuity."""

import math

import numpy as np
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from ros_helpers import destroy, Probe, spin_until, wait_matched
from rosgraph_msgs.msg import Clock
from snake_ros.nodes.gait_node import GaitNode
from snake_ros.transport import convert, messages, qos
from std_msgs.msg import Float64, String
from trajectory_msgs.msg import JointTrajectory

ALPHA, OMEGA, DELTA, PHI0, N = 0.4, 1.5, 0.3, 0.05, 6


def expected(psi, i, alpha=ALPHA, omega=OMEGA, delta=DELTA, phi0=PHI0):
    """(9)-(11) for joint i (0-based), written out independently of the core."""
    arg = psi + i * delta
    return (alpha * math.sin(arg) + phi0, alpha * omega * math.cos(arg),
            -alpha * omega ** 2 * math.sin(arg))


def setup(ctx, **overrides):
    # transition_time 0: a change applies at once (the blend is tested in test_robustness_gait)
    params = dict(n_links=N, amplitude=ALPHA, frequency=OMEGA, phase_shift=DELTA, offset=PHI0,
                  transition_time=0.0)
    params.update(overrides)
    gait = GaitNode(context=ctx, parameter_overrides=[Parameter(k, value=v)
                                                      for k, v in params.items()])
    probe = Probe(ctx)
    refs = probe.listen(JointTrajectory, 'joint_references', qos.STATE)
    gparams = probe.listen(String, 'gait/parameters', qos.LATCHED)
    clock = probe.publisher(Clock, '/clock', qos.CLOCK_PUBLISHER)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(gait)
    ex.add_node(probe)
    assert wait_matched(ex, clock)
    assert spin_until(ex, lambda: probe.count_publishers('joint_references') >= 1)
    return gait, probe, refs, gparams, clock, ex


def tick(ex, clock, refs, t):
    """Publish /clock t and return the references stamped t."""
    ns = convert.sec_to_ns(t)
    n0 = len(refs)
    clock.publish(messages.clock_msg(ns))
    assert spin_until(ex, lambda: any(convert.stamp_to_ns(m.header.stamp) == ns
                                      for m in refs[n0:]), 5.0)
    return [m for m in refs[n0:] if convert.stamp_to_ns(m.header.stamp) == ns][-1]


def check(msg, psi, **gait):
    assert msg.joint_names == [f'joint_{i + 1}' for i in range(N - 1)]
    check_point(msg.points[0], psi, **gait)


def check_point(pt, psi, **gait):
    for i in range(N - 1):
        e = expected(psi, i, **gait)
        assert abs(pt.positions[i] - e[0]) < 1e-12
        assert abs(pt.velocities[i] - e[1]) < 1e-12
        assert abs(pt.accelerations[i] - e[2]) < 1e-12


def test_references_equal_9_to_11(ros_context):
    gait, probe, refs, gparams, clock, ex = setup(ros_context)
    try:
        for t in (0.0, 0.01, 0.37, 1.0, 4.2):
            check(tick(ex, clock, refs, t), OMEGA * t)
        assert spin_until(ex, lambda: len(gparams) > 0)
        data = convert.json_from_msg(gparams[-1])
        assert data['amplitude'] == ALPHA and data['frequency'] == OMEGA
    finally:
        destroy(ex, [gait, probe])


def test_lookahead_publishes_the_next_tick_once(ros_context):
    """lookahead: after two equal intervals, tick t_k also brings t_k+1; a resend is answered."""
    gait, probe, refs, gparams, clock, ex = setup(ros_context, lookahead=True)
    try:
        def stamps_after(t, n0):
            clock.publish(messages.clock_msg(convert.sec_to_ns(t)))
            spin_until(ex, lambda: False, 0.3)  # let every answer arrive
            return [convert.stamp_to_ns(m.header.stamp) for m in refs[n0:]]

        ms = 10_000_000
        got = []
        for t in (0.0, 0.01, 0.02, 0.03, 0.04):
            got.append(stamps_after(t, len(refs)))
        # 0 and 0.01: no regular interval yet; from 0.02 on each tick brings the next one
        assert got == [[0], [ms], [2 * ms, 3 * ms], [4 * ms], [5 * ms]]
        assert stamps_after(0.04, len(refs)) == [4 * ms]  # a resent tick: answered again
        assert stamps_after(0.05, len(refs)) == [6 * ms]  # published ahead at 0.04 already
        for msg in refs:
            check(msg, OMEGA * convert.stamp_to_ns(msg.header.stamp) * 1e-9)
    finally:
        destroy(ex, [gait, probe])


def points_of(msg):
    """(sim time [ns], point) of every point of a references message."""
    t0 = convert.stamp_to_ns(msg.header.stamp)
    return [(t0 + p.time_from_start.sec * convert.NS + p.time_from_start.nanosec, p)
            for p in msg.points]


def test_horizon_publishes_ticks_ahead_in_one_message(ros_context):
    """
    horizon 5: once ticks are regular, 5 ticks a message, the next when < 2.5 are left.

    A resent tick is answered again; a gait change publishes the ticks already
    sent ahead again, with the new gait.
    """
    gait, probe, refs, gparams, clock, ex = setup(ros_context, lookahead=True, horizon=5)
    try:
        def ticks_after(k):
            n0 = len(refs)
            clock.publish(messages.clock_msg(k * ms))
            spin_until(ex, lambda: False, 0.3)  # let every answer arrive
            return [[t // ms for t, _ in points_of(m)] for m in refs[n0:]]

        ms = 10_000_000
        assert ticks_after(0) == [[0]]
        assert ticks_after(0) == [[0]]  # resent before any interval is known: one point
        got = [ticks_after(k) for k in range(1, 10)]
        assert got == [[[1]], [[2, 3, 4, 5, 6]], [], [[7, 8, 9, 10, 11]], [], [], [], [],
                       [[12, 13, 14, 15, 16]]]
        assert ticks_after(9) == [[9, 10, 11, 12, 13, 14, 15, 16]]  # a resent tick: all again
        for msg in refs:
            for t, pt in points_of(msg):
                check_point(pt, OMEGA * t * 1e-9)
        n0 = len(refs)
        assert gait.set_parameters([Parameter('amplitude', value=0.25)])[0].successful
        assert spin_until(ex, lambda: len(refs) > n0, 5.0)
        assert [t // ms for t, _ in points_of(refs[n0])] == list(range(10, 17))
        for t, pt in points_of(refs[n0]):
            check_point(pt, OMEGA * t * 1e-9, alpha=0.25)
    finally:
        destroy(ex, [gait, probe])


def test_bad_inputs_rejected_and_keeps_publishing(ros_context):
    gait, probe, refs, gparams, clock, ex = setup(ros_context, max_amplitude=1.0)
    try:
        pubs = {name: probe.publisher(Float64, f'gait/{name}', qos.COMMAND)
                for name in ('amplitude', 'frequency', 'offset')}
        for p in pubs.values():
            assert wait_matched(ex, p)
        bad = [('frequency', -1.0), ('frequency', math.nan), ('amplitude', math.inf),
               ('amplitude', 2.0), ('offset', math.nan), ('frequency', 0.0)]
        for name, value in bad:
            pubs[name].publish(Float64(data=value))
        assert spin_until(ex, lambda: gait.rejected == len(bad), 5.0)
        assert gait.get_parameter('frequency').value == OMEGA
        assert gait.get_parameter('amplitude').value == ALPHA
        check(tick(ex, clock, refs, 0.5), OMEGA * 0.5)
        # a good value is accepted
        pubs['amplitude'].publish(Float64(data=0.6))
        assert spin_until(ex, lambda: gait.get_parameter('amplitude').value == 0.6, 5.0)
        check(tick(ex, clock, refs, 0.6), OMEGA * 0.6, alpha=0.6)
        # parameter interface validates the same way
        res = gait.set_parameters([Parameter('amplitude', value=5.0)])[0]
        assert not res.successful and 'max_amplitude' in res.reason
    finally:
        destroy(ex, [gait, probe])


def test_phase_continuous_on_frequency_change(ros_context):
    gait, probe, refs, gparams, clock, ex = setup(ros_context)
    try:
        t1, omega2 = 1.0, 3.0
        before = tick(ex, clock, refs, t1)
        check(before, OMEGA * t1)
        freq = probe.publisher(Float64, 'gait/frequency', qos.COMMAND)
        assert wait_matched(ex, freq)
        freq.publish(Float64(data=omega2))
        assert spin_until(ex, lambda: gait.get_parameter('frequency').value == omega2, 5.0)
        # same instant: same phase, same positions (continuous)
        same = tick(ex, clock, refs, t1)
        assert np.allclose(same.points[0].positions, before.points[0].positions, atol=1e-12)
        for h in (0.01, 0.5):
            check(tick(ex, clock, refs, t1 + h), OMEGA * t1 + omega2 * h, omega=omega2)
    finally:
        destroy(ex, [gait, probe])


def test_heading_mode_offset_from_heading_error(ros_context):
    from geometry_msgs.msg import PoseStamped
    gait, probe, refs, gparams, clock, ex = setup(
        ros_context, offset=0.0, heading_mode='heading', k_theta=0.5, max_offset=0.3)
    try:
        pose = probe.publisher(PoseStamped, 'cm_pose', qos.STATE)
        heading = probe.publisher(Float64, 'gait/heading', qos.COMMAND)
        assert wait_matched(ex, pose) and wait_matched(ex, heading)
        # before any pose: phi0 = 0
        check(tick(ex, clock, refs, 0.1), OMEGA * 0.1, phi0=0.0)
        pose.publish(messages.pose_msg(0, 'world', 0.0, 0.0, 0.9))
        heading.publish(Float64(data=1.0))
        assert spin_until(ex, lambda: gait.get_parameter('heading_ref').value == 1.0, 5.0)
        spin_until(ex, lambda: False, 0.2)
        check(tick(ex, clock, refs, 0.2), OMEGA * 0.2, phi0=0.5 * 0.1)
        # error wrapped to [-pi, pi): 2 pi - 0.1 -> -0.1
        pose.publish(messages.pose_msg(0, 'world', 0.0, 0.0, 1.0 - 2.0 * math.pi + 0.1))
        spin_until(ex, lambda: False, 0.2)
        check(tick(ex, clock, refs, 0.3), OMEGA * 0.3, phi0=-0.05)
        # offset clipped to max_offset
        pose.publish(messages.pose_msg(0, 'world', 0.0, 0.0, 0.0))
        spin_until(ex, lambda: False, 0.2)
        check(tick(ex, clock, refs, 0.4), OMEGA * 0.4, phi0=0.3)
    finally:
        destroy(ex, [gait, probe])


class _Recorder:
    """Stands in for the node's logger: keeps the warnings and passes everything on."""

    def __init__(self, logger):
        self.logger = logger
        self.warnings = []

    def warning(self, msg, **kwargs):
        self.warnings.append(msg)
        return self.logger.warning(msg, **kwargs)

    def __getattr__(self, name):
        return getattr(self.logger, name)


def test_colliding_gait_warned_once_per_change(ros_context, monkeypatch):
    """Issue 18: a gait whose body crosses itself is warned once and flagged in parameters."""
    import rclpy.logging
    from geometry_helpers import dense_cycle
    rec = _Recorder(rclpy.logging.get_logger('gait_node_test'))
    monkeypatch.setattr(GaitNode, 'get_logger', lambda self: rec)
    # N = 6 (links of 0.14 m): 1.2 rad at 0.3 rad crosses itself; 0.4 rad does not come near
    assert dense_cycle(N, 1.2, 0.3, PHI0, phases=3600) < 1e-12
    assert dense_cycle(N, 0.4, DELTA, PHI0, phases=3600) > 0.051
    gait, probe, refs, gparams, clock, ex = setup(ros_context)
    try:
        assert spin_until(ex, lambda: len(gparams) > 0)
        data = convert.json_from_msg(gparams[-1])
        assert data['self_collision']['collides'] is False and not rec.warnings
        assert gait.set_parameters([Parameter('amplitude', value=1.2),
                                    Parameter('phase_shift', value=0.3)])[0].successful
        assert spin_until(ex, lambda: convert.json_from_msg(gparams[-1])['amplitude'] == 1.2)
        data = convert.json_from_msg(gparams[-1])
        assert data['self_collision']['collides'] and data['self_collision']['crosses']
        assert len(rec.warnings) == 1 and 'crosses itself' in rec.warnings[0]
        # a change that leaves the shape alone (frequency) warns no more
        assert gait.set_parameters([Parameter('frequency', value=2.0)])[0].successful
        assert spin_until(ex, lambda: convert.json_from_msg(gparams[-1])['frequency'] == 2.0)
        assert len(rec.warnings) == 1
        # a wider body: a new verdict, a new warning; back to a clear gait: none
        assert gait.set_parameters([Parameter('body_width', value=0.08)])[0].successful
        assert len(rec.warnings) == 2
        assert gait.set_parameters([Parameter('amplitude', value=0.4)])[0].successful
        assert spin_until(ex, lambda: convert.json_from_msg(gparams[-1])['amplitude'] == 0.4)
        assert convert.json_from_msg(gparams[-1])['self_collision']['collides'] is False
        assert len(rec.warnings) == 2
        # a bad width is rejected with a reason, the node keeps running
        res = gait.set_parameters([Parameter('body_width', value=float('nan'))])[0]
        assert not res.successful
        check(tick(ex, clock, refs, 0.5), 2.0 * 0.5, alpha=0.4, omega=2.0)
    finally:
        destroy(ex, [gait, probe])
