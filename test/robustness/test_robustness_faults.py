"""Faults injected into running node processes (DDS on localhost, the test's own domain).

* the controller SIGKILLed mid-run: realtime -> zero torque within command_timeout
  (and a warning); lockstep -> the simulator waits, warns, and resumes with a
  restarted controller, and the run still equals simulate.run_held;
* the recorder (record_node) SIGKILLed mid-run: the file is readable up to the last
  flushed chunk; a restart writes a new file beside it, the old one untouched;
* absurd gains: the simulator stops integrating with one error line, exit 2;
* malformed YAML, missing file, out-of-range or mistyped parameters at start:
  exit 1 with one line naming the file or parameter, no traceback.
"""

import hashlib
import os
import signal
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from ros_helpers import leave, Probe, shm_ports, spin_until, UDP_LOOPBACK_PROFILE
from ros_helpers import udp_loopback_env
from sensor_msgs.msg import JointState

from snake_ros.cli.bringup import node_command, stop_processes
from snake_ros.core.config import default_config_path
from snake_ros.core.params import SnakeParams
from snake_ros.core.simulate import run_held
from snake_ros.transport import convert, parse, qos

CONFIG = default_config_path()
N = 6
HOGS = 4  # busy processes beside the run, on the 2 cores here
FAULTS = []


def _start(name, env, params, log_dir, tag=None, module=False, killed=False):
    """
    Start a node process; ``killed``: one this test SIGKILLs, on UDP over loopback alone.

    Fast DDS's shared-memory transport locks a port of the receiving process while
    it takes from it; a process SIGKILLed meanwhile leaves the lock taken, and a
    writer to that port then waits for it (a publish here blocked 1.0 s, then
    2.0 s, in 1 of 30 kills of a subscriber process; once the lockstep simulator
    stopped for good 2 s after the recorder was killed: it never stepped again nor
    answered the restarted recorder's discovery). That stops the simulator's steps
    and holds up the timer thread that sends a participant's discovery
    announcements; a participant removed while that thread is busy can deadlock
    the process in Fast DDS (the discovery lock against the timer thread). The
    process to be killed has no shared-memory transport (``udp_loopback_env``;
    ``FASTDDS_BUILTIN_TRANSPORTS`` alone is overridden by rmw_fastrtps), so no
    other process writes into its memory; :func:`_kill` checks that it maps no
    shared-memory port.
    """
    cmd = node_command(name, CONFIG, params=dict(params))
    if module:
        cmd = [sys.executable, '-m', f'snake_ros.nodes.{name}'] + cmd[cmd.index('--executor'):]
    if killed:
        env = udp_loopback_env(env)
    log = open(os.path.join(str(log_dir), f'{tag or name}.log'), 'w')
    proc = subprocess.Popen(cmd, env=env, start_new_session=True, stdout=log,
                            stderr=subprocess.STDOUT)
    return (tag or name, proc)


def _log(log_dir, tag):
    with open(os.path.join(str(log_dir), f'{tag}.log')) as fh:
        return fh.read()


def _kill(proc):
    # no peer writes into the memory of a process killed here (see _start)
    assert not shm_ports(proc.pid), shm_ports(proc.pid)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    FAULTS.append('SIGKILL')


def _env_ok(proc, env):
    """The child runs on this test's domain, DDS confined to loopback (or UDP on it alone)."""
    import time
    deadline = time.monotonic() + 10.0
    while True:  # right after the fork the child may still show this process's environment
        with open(f'/proc/{proc.pid}/environ', 'rb') as fh:
            penv = dict(kv.split(b'=', 1) for kv in fh.read().split(b'\0') if b'=' in kv)
        if b'ROS_AUTOMATIC_DISCOVERY_RANGE' in penv or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    assert penv.get(b'ROS_AUTOMATIC_DISCOVERY_RANGE') == b'LOCALHOST' or (
        penv.get(b'ROS_AUTOMATIC_DISCOVERY_RANGE') == b'SYSTEM_DEFAULT'
        and penv.get(b'FASTDDS_DEFAULT_PROFILES_FILE') == str(UDP_LOOPBACK_PROFILE).encode())
    assert penv[b'ROS_DOMAIN_ID'] == env['ROS_DOMAIN_ID'].encode()


def _effort_at(joints):
    return [(convert.stamp_to_ns(m.header.stamp), np.array(m.effort)) for m in joints]


def _applied(joints, cmds):
    """Count the different nonzero efforts of joint states stamped up to the newest command."""
    last = max((convert.stamp_to_ns(m.header.stamp) for m in cmds), default=-1)
    return len({tuple(m.effort) for m in joints
                if convert.stamp_to_ns(m.header.stamp) <= last and np.any(m.effort)})


def _newest(msgs):
    return max(convert.stamp_to_ns(m.header.stamp) for m in msgs)


def _zeros_after(joints, cmds):
    """Stamps [ns] of the joint states with zero effort after the newest command received."""
    last = _newest(cmds)
    return [ns for ns, e in _effort_at(joints) if ns > last and np.all(e == 0)]


def _timeouts(diags):
    """(stamp [ns], command_timeouts) of the simulator's diagnostics."""
    return [(convert.stamp_to_ns(d.header.stamp),
             int({kv.key: kv.value for kv in d.status[0].values}['command_timeouts']))
            for d in diags if d.status and d.status[0].hardware_id == 'snake_ros/sim']


def _zero_seen(joints, cmds, diags, log):
    """
    Whether this listener has seen the input go to zero after the newest command.

    A joint state with zero effort after it, five more steps of states from there
    (to see it stay zero), a simulator diagnostic stamped after the first zero with
    more command timeouts than the last one before the newest command (the zero
    input of the first tick counts one too), and the warning in the log ``log()``.
    """
    zero = _zeros_after(joints, cmds)
    if not zero or _newest(joints) < zero[0] + convert.sec_to_ns(0.05):
        return False
    counts = _timeouts(diags)
    before = max((c for ns, c in counts if ns <= _newest(cmds)), default=0)
    return (any(ns > zero[0] and c > before for ns, c in counts)
            and 'zero input' in log())


@pytest.mark.slow
def test_controller_killed_realtime_zero_torque(ros_context, ros_env, tmp_path):
    """Realtime: no commands for command_timeout -> zero input, said so; restart resumes."""
    common = dict(n_links=N)
    timeout = 0.1
    probe = Probe(ros_context)
    joints = probe.listen(JointState, 'joint_states', qos.STATE)
    cmds = probe.listen(JointState, 'joint_commands', qos.STATE)
    diags = probe.listen(DiagnosticArray, 'diagnostics', qos.STATE)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(probe)
    procs = []
    try:
        procs = [_start('gait_node', ros_env, common, tmp_path),
                 _start('controller_node', ros_env, common, tmp_path, killed=True),
                 _start('sim_node', ros_env, dict(common, mode='realtime',
                                                  command_timeout=timeout), tmp_path)]
        for _, p in procs:
            _env_ok(p, ros_env)
        # running with commands, and this listener has seen them applied: two different
        # nonzero efforts stamped before its newest command (its joint_states can match
        # long after its joint_commands: once only from 0.91 s, with commands from 0)
        assert spin_until(ex, lambda: len(cmds) > 50 and _applied(joints, cmds) >= 2, 60.0)
        _kill(procs[1][1])
        # until this listener sees the zero input applied, said so and counted (a
        # listener's lag is no fixed time: a bounded wait on what it receives)
        assert spin_until(ex, lambda: _zero_seen(joints, cmds, diags,
                                                 lambda: _log(tmp_path, 'sim_node')), 60.0), \
            'the input never went to zero'
        last_cmd = _newest(cmds)
        efforts = _effort_at(joints)
        after = [(ns, e) for ns, e in efforts if ns > last_cmd]
        zero = _zeros_after(joints, cmds)
        # the probe can miss the last commands (the killed writer takes them along); the
        # simulator's own record is the input it held: the run of equal efforts before zero
        before = [(ns, e) for ns, e in efforts if ns < zero[0]]
        held = before[-1][1]
        start = next(ns for ns, e in reversed(before) if not np.array_equal(e, held))
        last_cmd = max(last_cmd, start)  # efforts at t_k+1 show the command stamped t_k
        # within its command timeout (+ one period for the hold, + one of slack)
        assert (zero[0] - last_cmd) * 1e-9 <= timeout + 0.02 + 1e-9
        assert all(np.all(e == 0) for ns, e in after if ns >= zero[0])
        # a restarted controller takes over again
        n_cmd = len(cmds)
        procs.append(_start('controller_node', ros_env, common, tmp_path, tag='controller2'))
        # (a reader joining late may first get the states queued while it started, all at
        # once, seconds later: it answers those too, stale, before it is current)
        assert spin_until(ex, lambda: len(cmds) > n_cmd + 20 and all(
            np.any(m.effort) for m in joints[-10:]), 60.0)
        assert procs[2][1].poll() is None  # the simulator stayed up
    finally:
        leave(ex, [probe], ros_context, procs, grace=3.0)


@pytest.mark.slow
def test_controller_killed_lockstep_waits_and_resumes(ros_context, ros_env, tmp_path):
    """Lockstep: the sim waits and warns; a restarted controller resumes the same run."""
    duration = 6.0  # long enough to be stopped in: 1.5 s ran through in 0.22 s wall
    common = dict(n_links=N)
    probe = Probe(ros_context)
    states = probe.listen(JointState, 'model_state', qos.STATE)
    probe.listen(PoseStamped, 'cm_pose', qos.STATE)  # the sim starts when this matches
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(probe)
    procs = []
    try:
        procs = [_start('gait_node', ros_env, common, tmp_path),
                 _start('controller_node', ros_env, common, tmp_path, killed=True),
                 _start('sim_node', ros_env, dict(common, duration=duration,
                                                  start_subscribers=1), tmp_path)]
        assert spin_until(ex, lambda: states and convert.stamp_to_ns(
            states[-1].header.stamp) >= convert.sec_to_ns(0.3), 60.0)
        _kill(procs[1][1])
        spin_until(ex, lambda: False, 2.5)
        stuck = max(convert.stamp_to_ns(m.header.stamp) for m in states)
        spin_until(ex, lambda: False, 0.5)
        assert max(convert.stamp_to_ns(m.header.stamp) for m in states) == stuck
        assert stuck < convert.sec_to_ns(duration)
        assert 'is controller_node running?' in _log(tmp_path, 'sim_node')
        procs.append(_start('controller_node', ros_env, common, tmp_path, tag='controller2'))
        sim = procs[2][1]
        assert spin_until(ex, lambda: sim.poll() is not None, 90.0)
        assert sim.returncode == 0
        final = convert.sec_to_ns(duration)
        assert spin_until(ex, lambda: any(convert.stamp_to_ns(m.header.stamp) == final
                                          for m in states), 10.0)
        got = {convert.stamp_to_ns(m.header.stamp): parse.model_state_from_msg(m)[1]
               for m in states}
        _, gait, gains, _ = _config()
        ref = run_held(SnakeParams(n_links=N), gait, gains, duration=duration, dt=0.01)
        # every state this listener received (a listener lagging under load can miss some:
        # the state publisher keeps the last 10) equals the uninterrupted run at its time
        steps = {convert.sec_to_ns(k * 0.01): k for k in range(len(ref.t))}
        assert set(got) <= set(steps) and len(got) > len(steps) // 2
        for ns, x in got.items():
            np.testing.assert_allclose(x, ref.x[steps[ns]], rtol=0, atol=1e-9)
        np.testing.assert_allclose(got[final], ref.x[-1], rtol=0, atol=1e-9)
        assert 'resent states' in _log(tmp_path, 'sim_node')
    finally:
        leave(ex, [probe], ros_context, procs, grace=3.0)


def _config():
    from snake_ros.core.config import load_parameters, params_from_mapping
    return params_from_mapping(load_parameters(CONFIG))


def _sha(path):
    with open(path, 'rb') as fh:
        return hashlib.sha256(fh.read()).hexdigest()


@pytest.mark.slow
def test_recorder_sigkill_readable_and_restart_new_file(ros_context, ros_env, tmp_path):
    """SIGKILL the recorder: the file reads up to the last flush; a restart never overwrites."""
    import time

    from snake_ros.recording import BagReader
    path = str(tmp_path / 'run.mcap')
    common = dict(n_links=N)
    flush = 0.5
    probe = Probe(ros_context)
    poses = probe.listen(PoseStamped, 'cm_pose', qos.STATE)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(probe)
    procs = []
    try:
        rec = _start('record_node', ros_env, dict(record_path=path, flush_period=flush),
                     tmp_path, module=True, killed=True)
        procs = [rec, _start('gait_node', ros_env, common, tmp_path),
                 _start('controller_node', ros_env, common, tmp_path),
                 _start('sim_node', ros_env, dict(common, start_subscribers=2), tmp_path)]
        assert spin_until(ex, lambda: len(poses) > 200, 60.0)

        def recorded_states(file=path):
            # what a reader recovers from the live file (streaming: no summary yet)
            try:
                with BagReader(file) as live:
                    return live.counts().get('/model_state', 0)
            except Exception:  # noqa: BLE001 - not readable yet
                return 0

        # the recorder may start late under load: kill it once it has flushed states
        assert spin_until(ex, lambda: recorded_states() > 50, 30.0, step=0.2)
        spin_until(ex, lambda: False, 1.0)
        kill_ns = time.time_ns()
        _kill(rec[1])
        with BagReader(path) as reader:
            assert reader.recovered  # no summary: streaming recovery
            stamps = [convert.stamp_to_ns(m.message.header.stamp)
                      for m in reader.decoded(topics=['/model_state'])]
            log_times = [m.log_time for m in reader.messages()]
        assert len(stamps) > 50
        # every state of the flushed chunks, in order, no gap (resends repeat a stamp)
        ks = sorted(set(round(ns * 1e-7) for ns in stamps))
        assert ks == list(range(ks[0], ks[-1] + 1))
        assert ks[0] == 0
        lost = (kill_ns - max(log_times)) * 1e-9
        assert lost < flush + 1.0, lost
        digest = _sha(path)
        # restart with the same record_path: a new file, the old one untouched
        procs.append(_start('record_node', ros_env, dict(record_path=path, flush_period=flush),
                            tmp_path, tag='record2', module=True))
        new = str(tmp_path / 'run_1.mcap')
        assert spin_until(ex, lambda: os.path.exists(new), 30.0)
        assert spin_until(ex, lambda: recorded_states(new) > 10, 30.0, step=0.2)
        stop_processes(procs[-1:], grace=5.0)
        assert _sha(path) == digest
        with BagReader(new, allow_recovery=False) as reader:
            assert reader.counts().get('/model_state', 0) > 10
        assert f'recording to {new}' in _log(tmp_path, 'record2')
    finally:
        leave(ex, [probe], ros_context, procs, grace=3.0)


@pytest.mark.slow
def test_recorder_process_loses_nothing_under_cpu_load(ros_env, tmp_path):
    """
    CPU hogs beside a lockstep run and a record_node process: every message recorded.

    The lockstep loop does not wait for a recorder; a recorder process starved of
    CPU falls behind, and what overflows its keep-last queue is lost (subscribed
    100 deep it lost states here). The recorder is stopped once it has caught up
    (it once lagged 33 ticks when the simulator ended).
    """
    from snake_ros.recording import BagReader
    path = str(tmp_path / 'loaded.mcap')
    duration = 8.0
    steps = int(round(duration * 100))
    common = dict(n_links=N)
    # busy for at most 300 s even if this test is killed before its finally
    hog = 'import time\nend = time.monotonic() + 300\nwhile time.monotonic() < end: pass'
    hogs = [subprocess.Popen([sys.executable, '-c', hog]) for _ in range(HOGS)]
    procs = []
    try:
        procs = [_start('record_node', ros_env, dict(record_path=path), tmp_path, module=True),
                 _start('gait_node', ros_env, common, tmp_path),
                 _start('controller_node', ros_env, common, tmp_path)]
        # the recorder subscribes to what it discovers; under this load discovery can take
        # longer than the run (once no /joint_references at all): the gait's and the
        # controller's topics first, then the simulator's (cm_pose gates its start)
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and not all(
                f'recording /{t} ' in _log(tmp_path, 'record_node')
                for t in ('joint_references', 'joint_commands')):
            time.sleep(0.1)
        procs.append(_start('sim_node', ros_env, dict(common, start_subscribers=1,
                                                      duration=duration), tmp_path))
        sim = procs[-1][1]
        assert sim.wait(timeout=240) == 0, _log(tmp_path, 'sim_node')

        def caught_up():
            # the starved recorder may lag the simulator: stopping it at once would drop
            # what it has not taken yet (as any recorder stopped mid-stream); give it time
            try:
                with BagReader(path) as live:  # the flushed chunks of the live file
                    return live.counts().get('/cm_pose', 0) >= steps + 1
            except Exception:  # noqa: BLE001 - not readable yet
                return False

        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and not caught_up():
            time.sleep(0.2)
        codes = stop_processes(procs, grace=10.0)
        assert codes['record_node'] in (0, -signal.SIGINT), _log(tmp_path, 'record_node')
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()
        stop_processes(procs, grace=3.0)
    FAULTS.append('CPU load')
    with BagReader(path, allow_recovery=False) as reader:
        ks = {}
        for m in reader.decoded(topics=['/model_state', '/cm_pose', '/joint_commands',
                                        '/joint_references', '/clock']):
            stamp = m.message.clock if m.topic == '/clock' else m.message.header.stamp
            got = ks.setdefault(m.topic, set())
            if m.topic == '/joint_references':  # every point: the gait's horizon
                got.update(round(t * 1e-7) for t in parse.references_from_msg(m.message)[0])
            else:
                got.add(round(convert.stamp_to_ns(stamp) * 1e-7))
    # cm_pose gates the start (start_subscribers); the recorder subscribes to the other
    # topics as it discovers them, maybe after t = 0: from then on, every message
    assert ks['/cm_pose'] == set(range(steps + 1))
    for topic in ('/model_state', '/joint_commands', '/joint_references', '/clock'):
        got = ks[topic]  # (the references published ahead go beyond the last tick)
        missing = set(range(min(got), steps + 1)) - got
        assert not missing, (topic, sorted(missing)[:20])


@pytest.mark.slow
def test_divergence_stops_with_one_error(ros_env, tmp_path):
    """Absurd gains: the sim stops integrating, one error line, exit 2, no flood."""
    common = dict(n_links=N, kp=1.0e5, kd=10.0)
    procs = []
    try:
        procs = [_start('gait_node', ros_env, common, tmp_path),
                 _start('controller_node', ros_env, common, tmp_path),
                 _start('sim_node', ros_env, dict(common, duration=5.0), tmp_path)]
        FAULTS.append('absurd gains')
        sim = procs[2][1]
        sim.wait(timeout=90)
        assert sim.returncode == 2
        log = _log(tmp_path, 'sim_node')
        errors = [line for line in log.splitlines() if '[ERROR]' in line]
        assert len(errors) == 1 and 'diverged' in errors[0] and 'stopped' in errors[0], log
        assert 'Traceback' not in log
        assert len(log.splitlines()) < 10, log
    finally:
        stop_processes(procs, grace=3.0)


BAD_YAML = """/**:
  ros__parameters:
    control_rate: [1, 2
    mode: : lockstep
"""


@pytest.mark.parametrize('case', ['malformed_yaml', 'missing_file', 'out_of_range', 'int_type',
                                  'bad_choice', 'yaml_out_of_range'])
def test_bad_start_parameters_one_line(ros_env, tmp_path, case):
    """Each node exits 1 with one clear line naming the parameter/file, no traceback."""
    bad = tmp_path / 'bad.yaml'
    bad.write_text(BAD_YAML)
    ranged = tmp_path / 'range.yaml'
    ranged.write_text('/**:\n  ros__parameters:\n    control_rate: 5000.0\n    '
                      'frequency: -1.0\n    kp: -3.0\n')
    cases = {
        'malformed_yaml': (['--params-file', str(bad)], 'bad.yaml'),
        'missing_file': (['--params-file', str(tmp_path / 'nope.yaml')], 'nope.yaml'),
        'out_of_range': (['-p', 'control_rate:=5000.0', '-p', 'frequency:=-1.0', '-p',
                          'kp:=-3.0'], None),
        'int_type': (['-p', 'control_rate:=100', '-p', 'frequency:=2', '-p', 'kp:=20'], None),
        'bad_choice': (['-p', 'mode:=fast', '-p', 'heading_mode:=north', '-p',
                        'law:=magic'], None),
        'yaml_out_of_range': (['--params-file', str(ranged)], None),
    }
    expect_param = {'sim_node': ('control_rate', 'mode'),
                    'gait_node': ('frequency', 'heading_mode'),
                    'controller_node': ('kp', 'law')}
    args, name = cases[case]
    nodes = ('sim_node', 'gait_node', 'controller_node')
    if case not in ('malformed_yaml', 'out_of_range'):  # one node each: process starts cost
        nodes = (nodes[sorted(cases).index(case) % 3],)
    for node in nodes:
        cmd = node_command(node) + args
        out = subprocess.run(cmd, env=ros_env, capture_output=True, text=True, timeout=60)
        FAULTS.append(f'bad start {case}')
        text = (out.stdout + out.stderr).strip()
        assert out.returncode == 1, (node, case, text)
        assert 'Traceback' not in text, text
        lines = [line for line in text.splitlines() if line.strip()]
        assert len(lines) == 1, (node, case, lines)
        want = name or next(p for p in expect_param[node] if p in lines[0])
        assert want in lines[0], (node, case, lines[0])


def test_report_faults():
    """Print the faults injected by this file."""
    print(f'FAULTS {len(FAULTS)} injected: '
          f'{ {f: FAULTS.count(f) for f in sorted(set(FAULTS))} }')
