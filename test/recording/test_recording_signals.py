"""A recording subprocess killed with SIGTERM (file finished) or SIGKILL (recovered).

Run as a script, this file is the child: one node publishes JointState at RATE Hz
(frame_id = sequence number, stamp = wall time) and records it with TopicRecorder.
It prints ``RECORDING`` after its first message, ``RECORDED n`` once its recorder has
written n >= REPORT messages, and ``CLOSED i`` (i published) when it has closed the file.
"""

import os
import selectors
import signal
import subprocess
import sys
import time

import pytest

RATE = 200.0
REPORT = 300  # messages recorded before the child says so (and the SIGTERM test stops it)
TOPIC = '/snake/joint_states'


def child(path):
    """Publish and record until SIGINT/SIGTERM; SIGKILL leaves a file without summary."""
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from snake_ros.recording import McapBagWriter
    from snake_ros.recording.ros_recorder import TopicRecorder

    rclpy.init()
    node = Node('rec_child', namespace='/snake')
    pub = node.create_publisher(JointState, 'joint_states', 100)
    writer = McapBagWriter(path, flush_period=1.0)
    recorder = TopicRecorder(node, writer, discover_period=0.1)
    state = {'i': 0, 'reported': False}

    def tick():
        if pub.get_subscription_count() == 0:
            return
        msg = JointState(name=[f'j{k}' for k in range(20)], position=[0.1] * 20,
                         velocity=[0.2] * 20, effort=[0.3] * 20)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(time.time_ns(), 10**9)
        msg.header.frame_id = str(state['i'])
        pub.publish(msg)
        state['i'] += 1
        if state['i'] == 1:
            print('RECORDING', flush=True)
        written = recorder.counts.get(TOPIC, 0)
        if not state['reported'] and written >= REPORT:
            state['reported'] = True
            print(f'RECORDED {written}', flush=True)

    node.create_timer(1.0 / RATE, tick)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        recorder.close()
        print(f'CLOSED {state["i"]}', flush=True)
        executor.shutdown()
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


def _start(path, env):
    """Start the child; binary pipes, read by :func:`_wait_line` alone until communicate."""
    return subprocess.Popen([sys.executable, __file__, path], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, bufsize=0)


def _wait_line(proc, word, timeout, out):
    """
    Read the child's stdout and stderr until a stdout line starts with ``word``.

    Bounded by ``timeout`` [s] (a select on both pipes, no blocking read); what was
    read is appended to ``out = [stdout, stderr]`` (bytes). Returns the line, or
    kills the child and fails the test if it ended or the time ran out first.
    """
    sel = selectors.DefaultSelector()
    for k, pipe in enumerate((proc.stdout, proc.stderr)):
        sel.register(pipe, selectors.EVENT_READ, k)
    deadline = time.monotonic() + timeout
    try:
        while sel.get_map():
            for line in out[0].decode(errors='replace').splitlines():
                if line.startswith(word):
                    return line
            left = deadline - time.monotonic()
            if left <= 0:
                break
            for key, _ in sel.select(timeout=left):
                data = os.read(key.fileobj.fileno(), 65536)
                if data:
                    out[key.data] += data
                else:  # end of file: the child closed it (exited)
                    sel.unregister(key.fileobj)
    finally:
        sel.close()
    for line in out[0].decode(errors='replace').splitlines():
        if line.startswith(word):
            return line
    proc.kill()
    text = [b.decode(errors='replace') for b in out]
    pytest.fail(f'child did not print {word} within {timeout:g} s: {text[0]}{text[1][-2000:]}')


def _finish(proc, out, timeout=20):
    """Wait for the child's end (killed after ``timeout`` s); its whole stdout, stderr."""
    try:
        rest = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            rest = proc.communicate()
    return [(a + b).decode(errors='replace') for a, b in zip(out, rest)]


def _frame_ids(reader):
    return [int(m.message.header.frame_id) for m in reader.decoded()]


def test_sigterm_finishes_file(tmp_path, ros_env):
    """SIGTERM once the child has recorded REPORT messages: all of them, in a finished file."""
    from snake_ros.recording import BagReader
    path = str(tmp_path / 'term.mcap')
    proc = _start(path, ros_env)
    out = [b'', b'']
    try:
        _wait_line(proc, 'RECORDING', 30.0, out)
        # stopped after a count of messages, not a time: the same test on any CPU
        written = int(_wait_line(proc, 'RECORDED', 60.0, out).split()[1])
        proc.send_signal(signal.SIGTERM)
    finally:
        out, err = _finish(proc, out)
    assert 'CLOSED' in out, err[-2000:]
    with BagReader(path, allow_recovery=False) as reader:  # summary present
        assert not reader.recovered
        ids = _frame_ids(reader)
        assert reader.metadata['rosbag2']['serialized_metadata'].count('message_count') >= 2
    assert written >= REPORT
    assert len(ids) >= written  # what the recorder had written before the signal, and on
    assert ids == list(range(len(ids)))  # no gaps, in order


def test_sigkill_loses_at_most_about_one_second(tmp_path, ros_env):
    from snake_ros.recording import BagReader
    from ros_helpers import shm_ports, udp_loopback_env  # not in the child: run as a script
    path = str(tmp_path / 'kill.mcap')
    # SIGKILLed on UDP over loopback alone: a shared-memory port it held locked would stay
    # locked in /dev/shm for the later tests of this run, which share its domain id
    proc = _start(path, udp_loopback_env(ros_env))
    out = [b'', b'']
    try:
        _wait_line(proc, 'RECORDING', 30.0, out)
        assert not shm_ports(proc.pid), 'the process to be killed maps shared-memory ports'
        time.sleep(3.0)  # some flushes (flush_period 1 s) before the kill
        kill_ns = time.time_ns()
        proc.send_signal(signal.SIGKILL)
    finally:
        _finish(proc, out)
    with BagReader(path) as reader:
        assert reader.recovered
        ids = _frame_ids(reader)
        stamps = [m.publish_time for m in reader.messages()]
    assert ids == list(range(len(ids)))  # every message of the complete chunks
    lost_s = (kill_ns - stamps[-1]) / 1e9
    print(f'SIGKILL: recovered {len(ids)} messages, newest {lost_s:.2f} s before the kill')
    assert lost_s < 1.6, lost_s


if __name__ == '__main__':
    child(sys.argv[1])
