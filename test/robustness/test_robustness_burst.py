"""Bursts of bad input against a node process, and two test runs side by side.

* Thousands of invalid gait inputs per second into a ``gait_node`` process: it stays up,
  keeps publishing unchanged references, counts the rejections (latched
  ``gait/parameters``) and throttles its warnings (a handful of log lines, not one per
  message).
* Two pytest runs of a ROS test module at once: each takes its own domain id (the file
  lock of ``conftest.py``), so neither sees the other's nodes and both pass.
"""

import json
import math
import os
import signal
import subprocess
import sys
import time

import pytest
from rclpy.executors import SingleThreadedExecutor
from repo_paths import REPO
from ros_helpers import destroy, Probe, spin_until, wait_matched
from rosgraph_msgs.msg import Clock
from snake_ros.transport import convert, messages, qos
from std_msgs.msg import Float64, String
from trajectory_msgs.msg import JointTrajectory

BIN = os.path.dirname(sys.executable)


@pytest.mark.slow
@pytest.mark.ros
def test_burst_of_bad_gait_inputs(ros_context, ros_env):
    """5000 NaN/negative frequencies in about a second: node up, gait unchanged, logs throttled."""
    omega = 1.2
    proc = subprocess.Popen(
        [os.path.join(BIN, 'gait_node'), '--ros-args', '-p', f'frequency:={omega}',
         '-p', 'transition_time:=0.0'],
        env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    probe = Probe(ros_context)
    refs = probe.listen(JointTrajectory, 'joint_references', qos.STATE)
    params = probe.listen(String, 'gait/parameters', qos.LATCHED)
    clock = probe.publisher(Clock, '/clock', qos.CLOCK_PUBLISHER)
    freq = probe.publisher(Float64, 'gait/frequency', qos.COMMAND)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(probe)
    sent = 0
    try:
        # the bound of a process start: on 2 cores under a load of 20 (other test runs, a
        # hog) the gait_node took more than 20 s to import and subscribe
        assert wait_matched(ex, clock, timeout=60.0) and wait_matched(ex, freq, timeout=60.0), \
            'gait_node did not subscribe'
        t0 = time.monotonic()
        k = 0
        while sent < 5000:
            for _ in range(50):
                freq.publish(Float64(data=math.nan if sent % 2 else -1.0))
                sent += 1
            k += 1
            clock.publish(messages.clock_msg(convert.sec_to_ns(0.01 * k)))
            # paced to about a second: unpaced, the 5000 went out in 0.1 s here and the
            # keep-last-10 queues let through 11 of them
            ex.spin_once(timeout_sec=max(0.0, t0 + 0.01 * k - time.monotonic()))
        burst = time.monotonic() - t0
        # most of the burst is dropped by the keep-last-10 command QoS before the node
        assert spin_until(ex, lambda: params and json.loads(params[-1].data)['rejected'] >= 20,
                          15.0)
        assert proc.poll() is None, 'gait_node died under the burst'
        # still publishing, with the gait it had
        n0 = len(refs)
        tick = messages.clock_msg(convert.sec_to_ns(0.01 * (k + 1)))

        def answered():
            # the gait takes /clock best effort: resend the tick until it answers
            if len(refs) > n0:
                return True
            clock.publish(tick)
            return False

        assert spin_until(ex, answered, 10.0)
        last = json.loads(params[-1].data)
        assert last['frequency'] == omega
    finally:
        destroy(ex, [probe])
        proc.send_signal(signal.SIGINT)
        try:
            out, _ = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
    assert proc.returncode == 0, out
    warnings = [line for line in out.splitlines() if 'rejected frequency' in line]
    rejected = last['rejected']
    print(f'BURST sent {sent} bad inputs in {burst:.2f} s, {rejected} rejected (the rest '
          f'dropped by the keep-last-10 QoS), {len(warnings)} warning lines')
    assert 1 <= len(warnings) <= 10 + int(burst) * 2
    assert 'Traceback' not in out


@pytest.mark.slow
@pytest.mark.ros
def test_two_runs_in_parallel():
    """The gait node tests, twice at the same time: each run on its own domain, both pass."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.pop('ROS_DOMAIN_ID', None)
    cmd = [sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider',
           str(next((REPO / 'test').rglob('test_nodes_gait.py')))]
    runs = [subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True) for _ in range(2)]
    outs = []
    for p in runs:
        try:
            outs.append(p.communicate(timeout=240)[0])
        except subprocess.TimeoutExpired:
            p.kill()
            outs.append(p.communicate()[0])
    for p, out in zip(runs, outs):
        assert p.returncode == 0, out[-3000:]
        assert ' passed' in out
