"""sim_node: one step equals Plant.step; bad commands rejected, counted, last good used."""

import math

import numpy as np
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from ros_helpers import destroy, Probe, spin_until, wait_matched
from sensor_msgs.msg import JointState

from snake_ros.core.params import SnakeParams
from snake_ros.core.plant import Plant
from snake_ros.nodes.sim_node import SimNode
from snake_ros.transport import convert, messages, parse, qos

N = 5


def setup(ctx, **overrides):
    params = dict(n_links=N, control_rate=200.0)
    params.update(overrides)
    sim = SimNode(context=ctx, parameter_overrides=[Parameter(k, value=v)
                                                    for k, v in params.items()])
    probe = Probe(ctx)
    states = probe.listen(JointState, 'model_state', qos.STATE)
    joints = probe.listen(JointState, 'joint_states', qos.STATE)
    cmd = probe.publisher(JointState, 'joint_commands', qos.STATE)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(sim)
    ex.add_node(probe)
    assert wait_matched(ex, cmd)
    return sim, probe, states, joints, cmd, ex


def state_at(ex, states, ns, timeout=5.0):
    assert spin_until(ex, lambda: any(convert.stamp_to_ns(m.header.stamp) == ns
                                      for m in states), timeout)
    msg = [m for m in states if convert.stamp_to_ns(m.header.stamp) == ns][-1]
    return parse.model_state_from_msg(msg)[1]


def test_one_step_equals_plant_step(ros_context):
    sim, probe, states, joints, cmd, ex = setup(ros_context)
    try:
        dt = 1.0 / 200.0
        plant = Plant(SnakeParams(n_links=N))
        x0 = state_at(ex, states, 0)
        np.testing.assert_array_equal(x0, plant.initial_state())
        u = np.array([0.1, -0.2, 0.05, 0.3])
        cmd.publish(messages.command_msg(0, u))
        x1 = state_at(ex, states, convert.sec_to_ns(dt))
        np.testing.assert_allclose(x1, plant.step(x0, u, dt, 0.0), rtol=0, atol=1e-14)
        assert spin_until(ex, lambda: any(list(m.effort) == list(u) for m in joints))
        assert sim.counters['steps'] == 1 and sim.counters['rejected_commands'] == 0
    finally:
        destroy(ex, [sim, probe])


def test_bad_commands_rejected_last_good_used(ros_context):
    sim, probe, states, joints, cmd, ex = setup(ros_context)
    try:
        dt = 1.0 / 200.0
        plant = Plant(SnakeParams(n_links=N))
        x = state_at(ex, states, 0)
        good = np.array([0.2, 0.1, -0.1, 0.0])
        cmd.publish(messages.command_msg(0, good))
        k = 1
        x = state_at(ex, states, convert.sec_to_ns(k * dt))
        x = plant.step(plant.initial_state(), good, dt, 0.0)
        bad = [np.array([1.0, 2.0]), np.array([math.nan, 0, 0, 0]),
               np.array([0, math.inf, 0, 0])]
        for i, u in enumerate(bad):
            ns = convert.sec_to_ns(k * dt)
            cmd.publish(messages.command_msg(ns, u))
            k += 1
            got = state_at(ex, states, convert.sec_to_ns(k * dt))
            x = plant.step(x, good, dt, (k - 1) * dt)
            np.testing.assert_allclose(got, x, rtol=0, atol=1e-14)
            assert sim.counters['rejected_commands'] == i + 1
        # a command for another stamp is not used (stale) and the sim waits
        cmd.publish(messages.command_msg(convert.sec_to_ns(99.0), good))
        assert spin_until(ex, lambda: sim.counters['stale_commands'] == 1)
        assert sim.counters['steps'] == k
    finally:
        destroy(ex, [sim, probe])


def test_duration_and_invalid_start_parameter(ros_context):
    import pytest
    from snake_ros.nodes.parameters import ParameterError
    with pytest.raises(ParameterError):
        SimNode(context=ros_context, parameter_overrides=[Parameter('control_rate',
                                                                    value=5000.0)])
    with pytest.raises(ParameterError):
        SimNode(context=ros_context, parameter_overrides=[Parameter('friction', value='ice')])
    sim, probe, states, joints, cmd, ex = setup(ros_context, duration=0.01)
    try:
        for k in range(2):
            state_at(ex, states, convert.sec_to_ns(k * 0.005))
            cmd.publish(messages.command_msg(convert.sec_to_ns(k * 0.005), np.zeros(N - 1)))
        assert spin_until(ex, lambda: sim.finished)
        assert sim.counters['steps'] == 2
    finally:
        destroy(ex, [sim, probe])
