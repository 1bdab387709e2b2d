"""controller_node: commands equal control.compute_input for a given state."""

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from ros_helpers import destroy, Probe, spin_until, wait_matched
from sensor_msgs.msg import JointState

from snake_ros.core import complex_model as cm
from snake_ros.core.control import compute_input, PDGains
from snake_ros.core.gait import references
from snake_ros.core.params import ControllerGains, GaitParams, SnakeParams
from snake_ros.nodes.controller_node import ControllerNode
from snake_ros.transport import convert, messages, qos


def a_state(snake, seed=1):
    rng = np.random.default_rng(seed)
    x = cm.straight_state(snake)
    return x + 0.1 * rng.standard_normal(x.size)


def rig(ctx, overrides):
    """
    Start a controller with ``overrides`` and a probe matched to it.

    Returns (ctrl, probe, commands received, state publisher, references
    publisher, executor).
    """
    ctrl = ControllerNode(context=ctx, parameter_overrides=[
        Parameter(k, value=v) for k, v in overrides.items()])
    probe = Probe(ctx)
    cmds = probe.listen(JointState, 'joint_commands', qos.STATE)
    state_pub = probe.publisher(JointState, 'model_state', qos.STATE)
    refs_pub = probe.publisher(type(messages.references_msg(0, ([0.0],) * 3)),
                               'joint_references', qos.STATE)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(ctrl)
    ex.add_node(probe)
    try:
        assert wait_matched(ex, state_pub) and wait_matched(ex, refs_pub)
        assert spin_until(ex, lambda: probe.count_publishers('joint_commands') >= 1)
    except BaseException:
        destroy(ex, [ctrl, probe])
        raise
    return ctrl, probe, cmds, state_pub, refs_pub, ex


@pytest.mark.parametrize('law', ['linearizing', 'pd'])
def test_torques_equal_compute_input(ros_context, law):
    snake = SnakeParams(n_links=8, mass=1.2)
    overrides = dict(law=law, n_links=8, mass=1.2, kp=15.0, kd=4.0, pd_kp=3.0, pd_kd=0.7,
                     pd_kff=0.1, torque_limit=0.0)
    ctrl, probe, cmds, state_pub, refs_pub, ex = rig(ros_context, overrides)
    try:
        gait = GaitParams(alpha=0.4, phi0=0.02)
        for k, t in enumerate((0.0, 0.25, 0.5)):
            ns = convert.sec_to_ns(t)
            x = a_state(snake, seed=k)
            refs = references(gait.omega * t, 8, gait)
            # state first, references later: no command until both have the stamp
            state_pub.publish(messages.model_state_msg(ns, x, 'complex', 8))
            refs_pub.publish(messages.references_msg(ns + 1, refs))  # other stamp
            spin_until(ex, lambda: False, 0.2)
            assert not [m for m in cmds if convert.stamp_to_ns(m.header.stamp) == ns]
            refs_pub.publish(messages.references_msg(ns, refs))
            assert spin_until(ex, lambda: any(convert.stamp_to_ns(m.header.stamp) == ns
                                              for m in cmds), 5.0)
            msg = [m for m in cmds if convert.stamp_to_ns(m.header.stamp) == ns][-1]
            want = compute_input(law, x, refs, snake, gains=ControllerGains(15.0, 4.0),
                                 pd_gains=PDGains(3.0, 0.7, 0.1))
            np.testing.assert_allclose(msg.effort, want, rtol=0, atol=1e-12)
        # a state of the wrong size is rejected
        state_pub.publish(messages.model_state_msg(convert.sec_to_ns(1.0), np.zeros(10),
                                                   'complex', 3))
        assert spin_until(ex, lambda: ctrl.counters['rejected_states'] == 1, 5.0)
    finally:
        destroy(ex, [ctrl, probe])


def test_law_model_mismatch_rejected(ros_context):
    ctrl = ControllerNode(context=ros_context)
    try:
        res = ctrl.set_parameters([Parameter('law', value='simplified')])[0]
        assert not res.successful and 'model' in res.reason
        res = ctrl.set_parameters([Parameter('law', value='bogus')])[0]
        assert not res.successful
        assert ctrl.get_parameter('law').value == 'linearizing'
    finally:
        ctrl.destroy_node()


def test_each_point_of_a_references_message_answers_its_state(ros_context):
    """A message of 5 points, 10 ms apart: every state of those times gets its own point."""
    snake = SnakeParams(n_links=6)
    ctrl, probe, cmds, state_pub, refs_pub, ex = rig(ros_context, dict(n_links=6))

    def command_for(ns, x):
        state_pub.publish(messages.model_state_msg(ns, x, 'complex', 6))
        spin_until(ex, lambda: any(convert.stamp_to_ns(m.header.stamp) == ns for m in cmds),
                   1.0)
        got = [m for m in cmds if convert.stamp_to_ns(m.header.stamp) == ns]
        return np.array(got[-1].effort) if got else None

    try:
        gait = GaitParams(alpha=0.4, phi0=0.02)
        t0, step = 2_000_000_000, 10_000_000
        times = [t0 + j * step for j in range(5)]
        chunk = [references(gait.omega * t * 1e-9, 6, gait) for t in times]
        refs_pub.publish(messages.references_msg(t0, tuple(np.array(r) for r in zip(*chunk)),
                                                 step))
        spin_until(ex, lambda: False, 0.2)
        for j in (3, 0, 4, 1):  # any order: each point is kept by its time
            x = a_state(snake, seed=j)
            want = compute_input('linearizing', x, chunk[j], snake)
            np.testing.assert_allclose(command_for(times[j], x), want, rtol=0, atol=1e-12)
        x = a_state(snake)
        assert command_for(t0 + step // 2, x) is None  # no point of that time: no answer
        # without match_stamps: the newest message's first point before it, last after it
        assert ctrl.set_parameters([Parameter('match_stamps', value=False)])[0].successful
        for ns, j in ((t0 - step, 0), (t0 + 7 * step, 4), (t0 + 2 * step, 2)):
            want = compute_input('linearizing', x, chunk[j], snake)
            np.testing.assert_allclose(command_for(ns, x), want, rtol=0, atol=1e-12)
    finally:
        destroy(ex, [ctrl, probe])
