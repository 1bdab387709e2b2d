"""Two snakes, /snake1 and /snake2, on one domain: no cross-talk."""

import numpy as np
from rclpy.executors import SingleThreadedExecutor
from ros_helpers import destroy, Probe, spin_until
from sensor_msgs.msg import JointState

from snake_ros.cli.bringup import create_nodes
from snake_ros.core.params import GaitParams, SnakeParams
from snake_ros.core.simulate import run_held
from snake_ros.transport import convert, parse, qos

DURATION = 1.0


def test_two_snakes_no_cross_talk(ros_context):
    amps = {'/snake1': 0.5, '/snake2': 0.25}
    all_nodes, probes, states = [], {}, {}
    ex = SingleThreadedExecutor(context=ros_context)
    try:
        for ns, amp in amps.items():
            common = dict(n_links=5, amplitude=amp)
            params = dict(sim_node=dict(common), gait_node=dict(common, use_sim_time=True),
                          controller_node=dict(common, use_sim_time=True),
                          monitor_node=dict(n_links=5, use_sim_time=True))
            nodes = create_nodes(ros_context, namespace=ns, duration=DURATION,
                                 node_params=params)
            probe = Probe(ros_context, name='probe', namespace=ns)
            states[ns] = probe.listen(JointState, 'model_state', qos.STATE)
            all_nodes += list(nodes.values()) + [probe]
            probes[ns] = nodes
        for n in all_nodes:
            ex.add_node(n)
        assert spin_until(ex, lambda: all(p['sim_node'].finished for p in probes.values()),
                          120.0)
        spin_until(ex, lambda: False, 0.3)
        for ns, amp in amps.items():
            assert probes[ns]['sim_node'].get_fully_qualified_name() == f'{ns}/sim_node'
            ref = run_held(SnakeParams(n_links=5), GaitParams(alpha=amp), duration=DURATION)
            got = {convert.stamp_to_ns(m.header.stamp): parse.model_state_from_msg(m)[1]
                   for m in states[ns]}
            assert len(got) == 101
            np.testing.assert_allclose(got[convert.sec_to_ns(DURATION)], ref.x[-1], rtol=0,
                                       atol=1e-9)
            np.testing.assert_allclose(probes[ns]['sim_node'].state, ref.x[-1], atol=1e-9)
            assert probes[ns]['sim_node'].counters['rejected_commands'] == 0
    finally:
        destroy(ex, all_nodes)
