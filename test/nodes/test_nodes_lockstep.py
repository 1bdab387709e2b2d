"""The four nodes in lockstep, in one process: the trajectory equals simulate.run_held."""

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from ros_helpers import destroy, Probe, spin_until
from sensor_msgs.msg import JointState

from snake_ros.cli.bringup import create_nodes
from snake_ros.core.control import PDGains
from snake_ros.core.params import GaitParams, SnakeParams
from snake_ros.core.simulate import run_held
from snake_ros.nodes.intra_process import BusExecutor, IntraProcessBus, IntraProcessMixin
from snake_ros.transport import convert, parse, qos

DURATION = 2.0


class BusProbe(IntraProcessMixin, Probe):
    """The probe on the nodes' intra-process bus."""


def run_lockstep(ctx, namespace=None, params=None, intra_process=False):
    params = params or {}
    bus = IntraProcessBus() if intra_process else None
    nodes = create_nodes(ctx, namespace=namespace, duration=DURATION, node_params=params,
                         intra_process=bus)
    probe = Probe(ctx, namespace=namespace) if bus is None else BusProbe(
        ctx, namespace=namespace, intra_process=bus)
    states = probe.listen(JointState, 'model_state', qos.STATE)
    ex = SingleThreadedExecutor(context=ctx)
    for n in list(nodes.values()) + [probe]:
        ex.add_node(n)
    return nodes, probe, states, ex if bus is None else BusExecutor(bus, ex)


def trajectory(states):
    """{stamp ns: state} (a resent state has the same content)."""
    return {convert.stamp_to_ns(m.header.stamp): parse.model_state_from_msg(m)[1]
            for m in states}


def compare(traj, ref, dt, tol=1e-9):
    steps = int(round(DURATION / dt))
    assert len(traj) == steps + 1
    for k in range(steps + 1):
        ns = convert.sec_to_ns(k * dt)
        np.testing.assert_allclose(traj[ns], ref.x[k], rtol=0, atol=tol)


@pytest.mark.parametrize('law,intra_process', [('linearizing', False), ('pd', False),
                                               ('linearizing', True), ('pd', True)])
def test_lockstep_equals_run_held(ros_context, law, intra_process):
    gait = dict(amplitude=0.5, frequency=1.3, phase_shift=0.4, offset=0.05)
    common = dict(n_links=6, **gait)
    params = dict(sim_node=dict(common, control_rate=100.0),
                  gait_node=dict(common, use_sim_time=True),
                  controller_node=dict(common, law=law, pd_kp=0.5, pd_kd=0.05,
                                       use_sim_time=True),
                  monitor_node=dict(n_links=6, use_sim_time=True))
    nodes, probe, states, ex = run_lockstep(ros_context, params=params,
                                            intra_process=intra_process)
    try:
        sim = nodes['sim_node']
        assert spin_until(ex, lambda: sim.finished, 120.0)
        spin_until(ex, lambda: False, 0.3)
        ref = run_held(SnakeParams(n_links=6), GaitParams(0.5, 1.3, 0.4, 0.05),
                       duration=DURATION, dt=0.01, law=law,
                       pd_gains=PDGains(kp=0.5, kd=0.05))
        compare(trajectory(states), ref, 0.01)
        np.testing.assert_allclose(sim.state, ref.x[-1], rtol=0, atol=1e-9)
        s = nodes['monitor_node'].summary()
        assert abs(s['average_velocity'] - ref.average_velocity()) < 1e-9
        assert s['prediction_valid']
        assert sim.counters['rejected_commands'] == 0
    finally:
        destroy(ex, list(nodes.values()) + [probe])
