"""The four console scripts as four processes: final CM equals simulate.run_held."""

import os
import signal

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from ros_helpers import leave, Probe, spin_until
from snake_ros.cli.bringup import start_processes
from snake_ros.core.config import default_config_path, load_parameters, params_from_mapping
from snake_ros.core.params import SnakeParams
from snake_ros.core.simulate import run_held
from snake_ros.transport import convert, qos

DURATION = 1.0


@pytest.mark.parametrize('executor', ['single', 'events'])
def test_four_processes_lockstep(ros_context, ros_env, executor):
    probe = Probe(ros_context, name='process_probe')
    poses = probe.listen(PoseStamped, 'cm_pose', qos.STATE)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(probe)
    procs = []
    try:
        procs = start_processes(default_config_path(), DURATION, env=ros_env,
                                executor=executor,
                                node_params=dict(sim_node=dict(n_links=6, start_subscribers=2),
                                                 gait_node=dict(n_links=6),
                                                 controller_node=dict(n_links=6),
                                                 monitor_node=dict(n_links=6)))
        sim = procs[-1][1]
        final = convert.sec_to_ns(DURATION)
        assert spin_until(ex, lambda: sim.poll() is not None, 120.0), 'sim did not finish'
        assert sim.returncode == 0
        assert spin_until(ex, lambda: any(convert.stamp_to_ns(m.header.stamp) == final
                                          for m in poses), 10.0)
        msg = [m for m in poses if convert.stamp_to_ns(m.header.stamp) == final][-1]
        _, gait, gains, _ = params_from_mapping(load_parameters(default_config_path()))
        ref = run_held(SnakeParams(n_links=6), gait, gains, duration=DURATION, dt=0.01)
        np.testing.assert_allclose([msg.pose.position.x, msg.pose.position.y], ref.p[-1],
                                   rtol=0, atol=1e-9)
        # the other nodes stop cleanly on SIGINT alone (a bounded wait, no SIGTERM after it)
        for _, proc in procs[:-1]:
            os.killpg(proc.pid, signal.SIGINT)
        codes = {name: proc.wait(timeout=60.0) for name, proc in procs[:-1]}
        assert all(rc in (0, -signal.SIGINT) for rc in codes.values()), codes
    finally:
        leave(ex, [probe], ros_context, procs, grace=2.0)


def test_invalid_parameter_exits_1(ros_env):
    import subprocess
    from snake_ros.cli.bringup import node_command
    cmd = node_command('sim_node', params={'control_rate': 5000.0})
    out = subprocess.run(cmd, env=ros_env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 1
    assert 'Traceback' not in out.stderr + out.stdout
    assert 'control_rate' in out.stderr + out.stdout
