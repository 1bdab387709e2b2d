"""Replay: recorded bytes republished with scaled timing, latched QoS, /clock, node/CLI."""

import os
import subprocess
import sys
import time

import pytest

from snake_ros.recording import BagError, McapBagWriter

N = 20
STEP_NS = 50_000_000  # 20 messages over 0.95 s of log time


def _write_log(path):
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    t0 = 1_700_000_000 * 10**9
    with McapBagWriter(path) as writer:
        writer.add_topic('/snake/joint_states', 'sensor_msgs/msg/JointState',
                         [QoSProfile(depth=10)])
        writer.add_topic('/snake/description', 'std_msgs/msg/String', [QoSProfile(
            depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)])
        writer.add_topic('/snake/other', 'std_msgs/msg/String', [QoSProfile(depth=10)])
        writer.write('/snake/description', serialize_message(String(data='urdf')), t0,
                     1000 * 10**9)
        for i in range(N):
            msg = JointState(name=['a'], position=[float(i)], velocity=[0.0], effort=[0.0])
            msg.header.frame_id = str(i)
            msg.header.stamp.sec = 1000 + i
            stamp = t0 + i * STEP_NS
            writer.write('/snake/joint_states', serialize_message(msg), stamp,
                         (1000 + i) * 10**9)
            writer.write('/snake/other', serialize_message(String(data=str(i))), stamp + 1,
                         (1000 + i) * 10**9)
    return t0


def _spin_until(executor, cond, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        executor.spin_once(timeout_sec=0.02)
    return cond()


@pytest.fixture
def log_file(tmp_path):
    path = str(tmp_path / 'log.mcap')
    _write_log(path)
    return path


def test_replay_rate_4_counts_order_timing_latched_clock(ros_context, log_file):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    from snake_ros.recording.replay import Replayer

    executor = SingleThreadedExecutor(context=ros_context)
    player = Node('player', context=ros_context)
    listener = Node('listener', context=ros_context)
    replayer = None
    got, clocks, other, latched = [], [], [], []
    try:
        executor.add_node(player)
        executor.add_node(listener)
        listener.create_subscription(
            JointState, '/snake/joint_states',
            lambda m: got.append((time.monotonic(), m.header.frame_id)), 100)
        listener.create_subscription(Clock, '/clock', lambda m: clocks.append(m.clock.sec), 100)
        listener.create_subscription(String, '/snake/other', other.append, 100)
        replayer = Replayer(player, log_file, rate=4.0, clock=True,
                            topics=['/snake/joint_states', '/snake/description'])
        assert '/snake/other' not in replayer.topics
        pub = replayer._publishers['/snake/joint_states']
        assert _spin_until(executor, lambda: pub.get_subscription_count() > 0, 10.0)
        assert _spin_until(executor, lambda: replayer._clock_pub.get_subscription_count() > 0,
                           10.0)
        start = time.monotonic()
        replayer.start()
        assert _spin_until(executor, lambda: replayer.done and len(got) >= N, 15.0), len(got)
        elapsed = time.monotonic() - start
        # latched: a late subscriber still gets the description
        listener.create_subscription(
            String, '/snake/description', latched.append,
            QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        assert _spin_until(executor, lambda: latched, 10.0)
        _spin_until(executor, lambda: len(clocks) >= N, 2.0)
    finally:
        if replayer is not None:
            replayer.close()
        executor.shutdown()
        player.destroy_node()
        listener.destroy_node()
    assert [fid for _, fid in got] == [str(i) for i in range(N)]
    assert replayer.published == {'/snake/joint_states': N, '/snake/description': 1}
    assert other == []
    assert latched[0].data == 'urdf'
    assert clocks == sorted(clocks) and clocks[-1] == 1000 + N - 1
    log_span = (N - 1) * STEP_NS / 1e9
    spread = got[-1][0] - got[0][0]
    # rate 4: about 0.24 s; generous bounds only (never a tight timing assertion)
    assert log_span / 4 * 0.5 < spread < log_span, spread
    assert elapsed < 10.0


def test_replay_start_offset_and_loop(ros_context, log_file):
    from rclpy.node import Node

    from snake_ros.recording.replay import Replayer
    node = Node('player2', context=ros_context)
    try:
        rep = Replayer(node, log_file, rate=50.0, start_offset=0.5,
                       topics=['/snake/joint_states'])
        assert rep.play_once() == N - 10  # messages at 0.5 s .. 0.95 s
        rep.close()
        rep = Replayer(node, log_file, rate=100.0, loop=True, topics=['/snake/other'])
        rep.start()
        end = time.monotonic() + 10.0
        while rep.loops < 2 and time.monotonic() < end:
            time.sleep(0.01)
        rep.stop()
        assert rep.loops >= 2 and rep.published['/snake/other'] >= 2 * N
        rep.close()
        with pytest.raises(BagError):
            Replayer(node, log_file, rate=0.0)
    finally:
        node.destroy_node()


def test_replay_node_parameters(ros_context, log_file, tmp_path):
    from rclpy.exceptions import InvalidParameterValueException
    from rclpy.parameter import Parameter

    from snake_ros.nodes.replay_node import ReplayNode
    node = ReplayNode(context=ros_context, parameter_overrides=[
        Parameter('file', value=log_file), Parameter('rate', value=100.0),
        Parameter('topics', value=['/snake/other'])])
    try:
        assert node.replayer.topics == ['/snake/other']
        node.start()
        assert node.replayer.wait(10.0) and node.done
        assert node.replayer.published == {'/snake/other': N}
    finally:
        node.destroy_node()
    with pytest.raises(BagError, match='cannot open'):
        ReplayNode(context=ros_context, parameter_overrides=[
            Parameter('file', value=str(tmp_path / 'missing.mcap'))])
    with pytest.raises(InvalidParameterValueException):
        ReplayNode(context=ros_context, parameter_overrides=[
            Parameter('file', value=log_file), Parameter('rate', value=500.0)])


def _run(args, env, timeout=60):
    return subprocess.run([sys.executable, '-m', 'snake_ros.nodes.replay_node'] + args,
                          env=env, capture_output=True, text=True, timeout=timeout)


def test_replay_main_help_bad_file_and_run(ros_env, log_file, tmp_path):
    out = _run(['--help'], ros_env)
    assert out.returncode == 0 and 'usage: replay_node' in out.stdout
    bad = tmp_path / 'bad.mcap'
    bad.write_bytes(os.urandom(100))
    out = _run([str(bad)], ros_env)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines()[-1].startswith('replay: ')
    assert 'not an MCAP file' in out.stderr and 'Traceback' not in out.stderr
    out = _run([log_file, '--rate', '20', '--topics', '/snake/other', '--ros-args',
                '--log-level', 'warn'], ros_env)
    assert out.returncode == 0, out.stderr[-2000:]


def test_cli_helpers(log_file):
    import argparse

    from snake_ros.nodes.replay_node import add_replay_arguments, run_replay
    parser = add_replay_arguments(argparse.ArgumentParser())
    args = parser.parse_args([log_file, '--rate', '2', '--loop', '--topics', '/a', '/b',
                              '--start-offset', '0.5', '--clock'])
    assert (args.rate, args.loop, args.topics, args.start_offset, args.clock) == (
        2.0, True, ['/a', '/b'], 0.5, True)
    assert run_replay(parser.parse_args([log_file, '--rate', '0'])) == 2
    plain = parser.parse_args([log_file])
    assert (plain.rate, plain.start_offset, plain.loop, plain.topics) == (None, None, False, None)


def test_ros_args_rate_out_of_range_exits_2(ros_env, log_file):
    out = _run([log_file, '--ros-args', '-p', 'rate:=500.0'], ros_env)
    assert out.returncode == 2 and 'out of range' in out.stderr
    assert 'Traceback' not in out.stderr


def test_replay_node_looping_exits_0_on_sigint(ros_context, ros_env, log_file):
    """replay_node --loop, playing, then SIGINT: exit 0, no traceback, each of 3 times."""
    import signal

    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    node = Node('sigint_listener', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    got = []
    node.create_subscription(JointState, '/snake/joint_states', got.append, 10)
    try:
        for attempt in range(3):
            proc = subprocess.Popen(
                [sys.executable, '-m', 'snake_ros.nodes.replay_node', log_file, '--loop',
                 '--rate', '20'], env=ros_env, stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT, text=True, start_new_session=True)
            try:
                n0 = len(got)
                # playing: messages of a later loop arrive (the first could be a resend)
                assert _spin_until(executor, lambda: proc.poll() is not None
                                   or len(got) >= n0 + 2 * N, 60.0), 'nothing replayed'
                assert proc.poll() is None, proc.communicate()[0][-2000:]
                proc.send_signal(signal.SIGINT)
                out, _ = proc.communicate(timeout=30)
            finally:
                if proc.poll() is None:
                    proc.kill()
                    proc.communicate()
            assert proc.returncode == 0, f'attempt {attempt}: exit {proc.returncode}\n{out}'
            assert 'Traceback' not in out and 'replay failed' not in out, out
    finally:
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown(timeout_sec=1.0)


def test_publish_racing_the_context_shutdown_is_a_stop(domain_id, log_file):
    """The context shut down under a playing Replayer (as SIGINT does): no playback error."""
    import rclpy
    from rclpy.node import Node

    from snake_ros.recording.replay import Replayer
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    node = Node('racer', context=context)
    rep = None
    try:
        rep = Replayer(node, log_file, rate=100.0, loop=True, topics=['/snake/other'])
        rep.start()
        end = time.monotonic() + 10.0
        while rep.published['/snake/other'] < 2 and time.monotonic() < end:
            time.sleep(0.01)
        assert rep.published['/snake/other'] >= 2
        rclpy.shutdown(context=context)  # no stop: the next publish fails
        assert rep.wait(10.0), 'the playback thread did not end'
        assert rep.error is None, rep.error
    finally:
        if rep is not None:
            rep.stop()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
