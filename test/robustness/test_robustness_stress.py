"""Stress: every input topic of every node, each node in its own process, flooded.

sim_node, gait_node, controller_node, monitor_node, record_node and replay_node run
as six processes, each in a namespace of its own (the sim's and the gait's ``/clock``
remapped into theirs), on the test's domain. For each node in turn, every topic it
subscribes to is flooded from this process for ``STORM_SECONDS`` (at most
``STORM_MAX`` messages per topic), as fast as a publisher of pre-serialised bytes
goes, with valid, invalid (NaN, inf, out of range, wrong sizes, empty names and
arrays, malformed JSON and counters) and malformed messages (raw CDR bytes: empty,
cut short, lengths beyond the payload, an unknown encapsulation, invalid UTF-8), and
a few huge ones (``HUGE_DOUBLES`` doubles, 1 MB strings, 5000 statuses). A typed
subscription never sees the malformed bytes (rmw drops what it cannot
deserialise); a raw one (the loop topics, the recorder) gets them and rejects them.

Afterwards, with the hog of the CI machine or without, nothing here depends on
rates or timing (every wait is bounded, every check is on a count or a state):

* every process is alive, and stops with exit 0 on SIGINT without a traceback;
* its state is still right: after the storm a valid input is still applied (the
  sim applies a command and keeps stepping; the gait takes a new gait and heading
  and its references obey it; the controller answers a state with
  ``compute_input``; the monitor predicts (28) for a new gait and measures a known
  average velocity; the recorder records a new topic into its file; the replay
  still plays its log);
* an invalid input after the storm is still rejected and counted, and the counts of
  rejected inputs are on each node's diagnostics (sim, controller, monitor
  ``diagnostics``; the gait's latched ``gait/parameters``; ``record_node/diagnostics``),
  with ``failed_takes`` per topic there too.
"""

import collections
import json
import math
import signal
import struct
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import serialize_message
from ros_helpers import destroy, Probe, spin_for, spin_until, wait_matched
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from snake_ros.cli.bringup import node_command
from snake_ros.core.averaging import predict
from snake_ros.core.control import compute_input
from snake_ros.core.gait import references
from snake_ros.core.params import ControllerGains, GaitParams, SimplifiedCoeffs, SnakeParams
from snake_ros.transport import convert, messages, qos
from std_msgs.msg import Float64, Float64MultiArray, String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

N = 6
NJ = N - 1
STORM_SECONDS = 1.5  # wall time each node's topics are flooded
STORM_MAX = 30000  # messages per topic at most
HUGE_MAX = 20  # huge messages per topic at most
HUGE_DOUBLES = 50_000  # 400 kB: one shared-memory segment of Fast DDS
HDR = b'\x00\x01\x00\x00'  # CDR little endian
# bound of each wait after the storm [s]: a node may first have to work through the
# keep-last-1000 queues of the loop topics (here, on 2 cores under a load of 13, the
# simulator took some 100 rejected commands a second)
WAIT = 60.0
NS = {name: f'/stress_{short}' for name, short in (
    ('sim_node', 'sim'), ('gait_node', 'gait'), ('controller_node', 'ctl'),
    ('monitor_node', 'mon'), ('record_node', 'rec'), ('replay_node', 'rep'))}
SENT = {}  # topic -> {kind: messages}, for the report


def _ser(msg):
    return serialize_message(msg)


def _malformed(valid):
    """Raw CDR that is not a message: empty, cut short, lengths beyond it, other encodings."""
    return [b'', HDR, HDR + b'\xff' * 3, valid[:len(valid) // 2], valid[:-3],
            HDR + b'\xff\xff\xff\x7f' * 8, b'\x07\x07\x00\x00' + valid[4:],
            b'\x00\x00\x00\x00' + valid[4:], bytes(range(256))]


def _kinds(valid=(), invalid=(), malformed=(), huge=()):
    return ([('valid', v) for v in valid] + [('invalid', v) for v in invalid]
            + [('malformed', v) for v in malformed] + [('huge', v) for v in huge])


class Flood:
    """
    A publisher of one topic and the messages (bytes) it floods it with.

    Empty payloads (``b''``) go out through a second publisher of their own: a
    reliable Fast DDS writer with a deep history (1000) that has published one
    stops delivering its later messages to reliable readers (measured: 9 of 1,100
    arrived after a flood with one in 17 empty; a second publisher of the same
    topic in the same process was heard all along). The node is not affected, the
    jammed publisher is; the checks after the storm go through ``pub``, which so
    stays behind its own storm on the topic (one writer keeps its order).
    """

    def __init__(self, probe, msg_type, topic, qos_profile, variants):
        self.topic = topic
        self.pub = probe.create_publisher(msg_type, topic, qos_profile)
        self.empty = probe.create_publisher(msg_type, topic, qos_profile)
        self.variants = variants
        self.sent = collections.Counter()
        self.refused = 0  # payloads rmw refuses at the sender

    def publish_next(self, i):
        kind, data = self.variants[i % len(self.variants)]
        if kind == 'huge' and self.sent['huge'] >= HUGE_MAX:
            return
        try:
            (self.pub if data else self.empty).publish(data)
        except Exception:  # noqa: BLE001 - rmw refuses some payloads at the sender
            self.refused += 1
            return
        self.sent[kind if data else 'empty'] += 1

    def total(self):
        return sum(self.sent.values()) + self.refused


def storm(floods):
    """Flood ``floods`` round robin for STORM_SECONDS (at most STORM_MAX each)."""
    deadline = time.monotonic() + STORM_SECONDS
    i = 0
    while time.monotonic() < deadline:
        live = [f for f in floods if f.total() < STORM_MAX]
        if not live:
            break
        for f in live:
            f.publish_next(i)
        i += 1
    for f in floods:
        SENT[f.topic] = dict(f.sent, refused=f.refused)


def _values(status):
    return {kv.key: kv.value for kv in status.values}


def _status(msgs, hardware_id):
    """Key/values of the newest status of ``hardware_id`` in DiagnosticArray messages."""
    for msg in reversed(msgs):
        for status in msg.status:
            if status.hardware_id == hardware_id:
                return _values(status)
    return None


# -- the messages ----------------------------------------------------------------------

def _command(effort, sec=0, names=None):
    msg = JointState(effort=[float(v) for v in effort],
                     name=list(names) if names is not None else [f'joint_{i + 1}'
                                                                 for i in range(len(effort))])
    msg.header.stamp.sec = sec
    return msg


def _state(pos, vel, ns):
    msg = JointState(position=[float(v) for v in pos], velocity=[float(v) for v in vel])
    msg.header.stamp = convert.ns_to_stamp(ns)
    return msg


def _refs(points, ns):
    msg = JointTrajectory()
    msg.header.stamp = convert.ns_to_stamp(ns)
    msg.points = [JointTrajectoryPoint(positions=[float(v) for v in p],
                                       velocities=[0.0] * len(p),
                                       accelerations=[0.0] * len(p)) for p in points]
    return msg


def _pose(t, x, y, q, frame='world'):
    msg = PoseStamped()
    msg.header.stamp = convert.ns_to_stamp(convert.sec_to_ns(t))
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y = float(x), float(y)
    (msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z,
     msg.pose.orientation.w) = (float(v) for v in q)
    return msg


def _yaw_q(yaw):
    return (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


def _raw_string(payload):
    return HDR + struct.pack('<I', len(payload) + 1) + payload + b'\x00'


def _gait_json(**over):
    data = dict(amplitude=0.5, frequency=1.0, phase_shift=0.4, offset=0.0, n_links=N,
                rejected=0, changed_at=0.0)
    data.update(over)
    return String(data=json.dumps(data))


def _diag(values, name='stress', n=1):
    return DiagnosticArray(status=[DiagnosticStatus(
        name=name, hardware_id='stress', values=[KeyValue(key=k, value=v)
                                                 for k, v in values.items()])] * n)


NAN, INF = math.nan, math.inf
HUGE = np.linspace(0.0, 1.0, HUGE_DOUBLES)


def sim_floods(probe):
    ns = NS['sim_node']
    valid = _ser(_command([0.1] * NJ))
    variants = _kinds(
        valid=[valid, _ser(_command([0.0] * NJ, names=[''] * NJ))],
        invalid=[_ser(_command([NAN] * NJ)), _ser(_command([0.1, INF, 0.1, 0.1, 0.1])),
                 _ser(_command([0.1] * 3)), _ser(_command([])), _ser(JointState()),
                 _ser(_command([1e7] * NJ)), _ser(_command([-1e308] * NJ))],
        malformed=_malformed(valid), huge=[_ser(_command(HUGE))])
    return [Flood(probe, JointState, f'{ns}/joint_commands', qos.STATE, variants)]


GAIT_FLOAT = {'amplitude': ([0.3, 0.5], [NAN, INF, -1.0, 1e9]),
              'frequency': ([1.0, 1.5], [NAN, -INF, -1.0, 0.0]),
              'phase_shift': ([0.4, -0.3], [NAN, INF, 100.0]),
              'offset': ([0.1, -0.1], [NAN, 10.0, -INF]),
              'heading': ([0.3, -2.0], [NAN, INF])}


def gait_floods(probe):
    ns = NS['gait_node']
    floods = []
    ticks = [_ser(Clock(clock=convert.ns_to_stamp(k * 10_000_000))) for k in range(1, 6)]
    floods.append(Flood(probe, Clock, f'{ns}/clock', qos.CLOCK_PUBLISHER, _kinds(
        valid=ticks, malformed=_malformed(ticks[0])[:7])))
    for name, (good, bad) in GAIT_FLOAT.items():
        valid = [_ser(Float64(data=v)) for v in good]
        floods.append(Flood(probe, Float64, f'{ns}/gait/{name}', qos.COMMAND, _kinds(
            valid=valid, invalid=[_ser(Float64(data=v)) for v in bad],
            malformed=_malformed(valid[0]))))
    valid = _ser(_pose(0.1, 1.0, 2.0, _yaw_q(0.1)))
    floods.append(Flood(probe, PoseStamped, f'{ns}/cm_pose', qos.STATE, _kinds(
        valid=[valid, _ser(_pose(0.2, 0.0, 0.0, _yaw_q(-0.1), frame=''))],
        invalid=[_ser(_pose(0.1, 0.0, 0.0, (0.0, 0.0, 0.0, 0.0))),
                 _ser(_pose(0.1, 0.0, 0.0, (NAN, 0.0, 0.0, 1.0))),
                 _ser(_pose(0.1, 0.0, 0.0, (0.0, 0.0, INF, 1.0)))],
        malformed=_malformed(valid))))
    return floods


def _x(ns_offset=0.0):
    return np.concatenate([np.linspace(-0.1, 0.1, N) + ns_offset, [0.3, -0.2],
                           np.full(N, 0.05), [0.01, 0.02]])


def controller_floods(probe):
    ns = NS['controller_node']
    x = _x()
    half = N + 2
    valid_state = _ser(_state(x[:half], x[half:], 10**9))
    state = Flood(probe, JointState, f'{ns}/model_state', qos.STATE, _kinds(
        valid=[valid_state],
        invalid=[_ser(_state([NAN] * half, x[half:], 10**9)),
                 _ser(_state(x[:half - 1], x[half:], 10**9)),
                 _ser(_state(x[:half], x[half:-1], 10**9)), _ser(_state([], [], 10**9)),
                 _ser(_state(x[:half], [INF] * half, 10**9)), _ser(JointState())],
        malformed=_malformed(valid_state),
        huge=[_ser(_state(HUGE, HUGE[:half], 10**9))]))
    r = [0.1] * NJ
    valid_refs = _ser(_refs([r], 10**9))
    refs = Flood(probe, JointTrajectory, f'{ns}/joint_references', qos.STATE, _kinds(
        valid=[valid_refs, _ser(_refs([r] * 200, 2 * 10**9))],
        invalid=[_ser(_refs([[NAN] * NJ], 10**9)), _ser(_refs([r[:-1]], 10**9)),
                 _ser(_refs([], 10**9)), _ser(_refs([[INF] + r[1:]], 10**9)),
                 _ser(JointTrajectory())],
        malformed=_malformed(valid_refs), huge=[_ser(_refs([HUGE], 10**9))]))
    return [state, refs]


def monitor_floods(probe):
    ns = NS['monitor_node']
    valid_pose = _ser(_pose(1.0, 0.0, 0.0, _yaw_q(0.0)))
    poses = Flood(probe, PoseStamped, f'{ns}/cm_pose', qos.STATE, _kinds(
        valid=[valid_pose, _ser(_pose(1.5, 0.1, 0.0, _yaw_q(0.0)))],  # time goes back
        invalid=[_ser(_pose(1.2, NAN, 0.0, _yaw_q(0.0))),
                 _ser(_pose(1.2, 0.0, INF, _yaw_q(0.0))),
                 _ser(_pose(1.2, 0.0, 0.0, (NAN, 0.0, 0.0, 1.0)))],
        malformed=_malformed(valid_pose)))
    valid_gait = _ser(_gait_json())
    bad_json = ['not json', '[]', '{}', '', '{"amplitude": NaN}',
                json.dumps(dict(amplitude=NAN, frequency=1.0, phase_shift=0.0, offset=0.0))]
    bad_json = [_ser(String(data=t)) for t in bad_json] + [_ser(_gait_json(**over)) for over in (
        dict(frequency=-1.0), dict(n_links='abc'), dict(n_links=0), dict(n_links=10**9),
        dict(n_links=2.5), dict(rejected='x'), dict(rejected=-3), dict(changed_at='x'),
        dict(amplitude='0.5x'), dict(offset=None))]
    gait = Flood(probe, String, f'{ns}/gait/parameters', qos.LATCHED, _kinds(
        valid=[valid_gait], invalid=bad_json + [_raw_string(b'\xff\xfe{"amplitude": 1}')],
        malformed=_malformed(valid_gait),
        huge=[_ser(String(data='x' * 1_000_000))]))
    valid_diag = _ser(_diag(dict(rejected_commands='2', command_timeouts='1')))
    diags = Flood(probe, DiagnosticArray, f'{ns}/diagnostics', qos.STATE, _kinds(
        valid=[valid_diag, _ser(_diag(dict(other='x'), name=''))],
        invalid=[_ser(_diag(dict(rejected_commands=v))) for v in ('abc', '-1', 'nan', '1e400',
                                                                  '')]
        + [_ser(_diag(dict(rejected_commands='1', command_timeouts='2.5')))],
        malformed=_malformed(valid_diag),
        huge=[_ser(_diag(dict(rejected_commands='1'), n=5000))]))
    return [poses, gait, diags]


def record_floods(probe):
    ns = NS['record_node']
    valid = _ser(_command([0.1] * NJ))
    joints = Flood(probe, JointState, f'{ns}/joint_states', qos.STATE, _kinds(
        valid=[valid], invalid=[_ser(_command([NAN] * NJ))], malformed=_malformed(valid),
        huge=[_ser(_command(HUGE))]))
    text = _ser(String(data='text'))
    texts = Flood(probe, String, f'{ns}/text', qos.STATE, _kinds(
        valid=[text, _ser(String(data=''))], invalid=[_raw_string(b'\xff\xfe\xfd')],
        malformed=_malformed(text), huge=[_ser(String(data='y' * 1_000_000))]))
    return [joints, texts]


def replay_floods(probe):
    ns = NS['replay_node']
    valid = _ser(_command([0.1] * NJ))
    return [Flood(probe, JointState, f'{ns}/joint_states', qos.STATE, _kinds(
        valid=[valid], malformed=_malformed(valid)))]


def _write_replay_log(path):
    from rclpy.qos import QoSProfile
    from snake_ros.recording import McapBagWriter
    t0 = 1_700_000_000 * 10**9
    with McapBagWriter(path) as writer:
        writer.add_topic(f'{NS["replay_node"]}/joint_states', 'sensor_msgs/msg/JointState',
                         [QoSProfile(depth=10)])
        for i in range(20):
            msg = JointState(name=['a'], position=[float(i)])
            msg.header.frame_id = f'replayed {i}'
            writer.write(f'{NS["replay_node"]}/joint_states', _ser(msg),
                         t0 + i * 50_000_000, t0 + i * 50_000_000)


# -- the test ----------------------------------------------------------------------------

def _start(name, env, tmp_path):
    ns = NS[name]
    log = open(tmp_path / f'{name}.log', 'w')
    if name == 'replay_node':
        path = str(tmp_path / 'replay.mcap')
        _write_replay_log(path)
        cmd = [sys.executable, '-m', 'snake_ros.nodes.replay_node', path, '--loop',
               '--ros-args', '-r', f'__ns:={ns}']
    else:
        params = dict(n_links=N)
        if name == 'sim_node':
            # realtime: it steps on its own, and a command holds until a newer one. At 20 Hz:
            # an executor takes one message of a topic per wait, and at 100 Hz under load
            # the step timer was ready at every wait (some 20 commands taken a second)
            params.update(mode='realtime', command_timeout=1e6, control_rate=20.0)
        elif name == 'gait_node':
            params.update(heading_mode='heading', transition_time=0.0)
        elif name == 'monitor_node':
            params.update(coefficients_source='given')
        elif name == 'record_node':
            params = dict(record_path=str(tmp_path / 'record.mcap'), flush_period=0.5)
        cmd = node_command(name, namespace=ns, params=params)
        if name in ('sim_node', 'gait_node'):
            cmd += ['-r', f'/clock:={ns}/clock']
    proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)
    return proc, log


def _read(tmp_path, name):
    return (tmp_path / f'{name}.log').read_text()


def _json(msgs):
    return json.loads(msgs[-1].data) if msgs else None


@pytest.mark.slow
@pytest.mark.ros
def test_stress_every_input_topic_of_every_node(ros_context, ros_env, tmp_path):
    """Flood every input of every node process: all alive, state right, rejections counted."""
    procs = {name: _start(name, ros_env, tmp_path) for name in NS}
    probe = Probe(ros_context, name='stress')
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(probe)
    sim_ns, gait_ns, ctl_ns, mon_ns, rec_ns, rep_ns = (NS[n] for n in (
        'sim_node', 'gait_node', 'controller_node', 'monitor_node', 'record_node',
        'replay_node'))
    listen = probe.listen
    joints = listen(JointState, f'{sim_ns}/joint_states', qos.STATE)
    sim_diag = listen(DiagnosticArray, f'{sim_ns}/diagnostics', qos.STATE)
    gait_params = listen(String, f'{gait_ns}/gait/parameters', qos.LATCHED)
    gait_refs = listen(JointTrajectory, f'{gait_ns}/joint_references', qos.STATE)
    commands = listen(JointState, f'{ctl_ns}/joint_commands', qos.STATE)
    ctl_diag = listen(DiagnosticArray, f'{ctl_ns}/diagnostics', qos.STATE)
    prediction = listen(Float64MultiArray, f'{mon_ns}/monitor/prediction', qos.STATE)
    average = listen(Float64, f'{mon_ns}/monitor/average_velocity', qos.STATE)
    mon_diag = listen(DiagnosticArray, f'{mon_ns}/diagnostics', qos.STATE)
    rec_diag = listen(DiagnosticArray, f'{rec_ns}/record_node/diagnostics', qos.STATE)
    replayed = listen(JointState, f'{rep_ns}/joint_states', qos.STATE)
    floods = dict(sim_node=sim_floods(probe), gait_node=gait_floods(probe),
                  controller_node=controller_floods(probe),
                  monitor_node=monitor_floods(probe), record_node=record_floods(probe),
                  replay_node=replay_floods(probe))
    PUBS.update((f.topic, f.pub) for fl in floods.values() for f in fl)
    t_start = time.monotonic()
    try:
        # every node has subscribed to its topics (the replay has none: it plays a file)
        for name, fl in floods.items():
            if name == 'replay_node':
                continue
            for f in fl:
                own = 1 if f.topic in probe.received else 0  # this probe listens there too
                assert wait_matched(ex, f.pub, count=1 + own, timeout=60.0) and wait_matched(
                    ex, f.empty, count=1 + own, timeout=60.0), \
                    f'{name} did not subscribe to {f.topic}:\n{_read(tmp_path, name)[-2000:]}'
        assert spin_until(ex, lambda: replayed, 60.0), 'replay_node plays nothing'
        PHASES['start'] = time.monotonic() - t_start
        t_storm = time.monotonic()
        for name, fl in floods.items():
            storm(fl)
            spin_for(ex, 0.1)
        t_storm = time.monotonic() - t_storm
        for name, (proc, _) in procs.items():
            assert proc.poll() is None, f'{name} died in the storm:\n{_read(tmp_path, name)}'

        for name, check, args in (
                ('sim_node', _check_sim, (joints, sim_diag)),
                ('gait_node', _check_gait, (gait_params, gait_refs)),
                ('controller_node', _check_controller, (commands, ctl_diag)),
                ('monitor_node', _check_monitor, (prediction, average, mon_diag)),
                ('record_node', _check_record, (rec_diag,))):
            t0 = time.monotonic()
            check(ex, probe, *args)
            PHASES[f'check {name}'] = time.monotonic() - t0
        n0 = len(replayed)
        assert spin_until(ex, lambda: any(m.header.frame_id.startswith('replayed ')
                                          for m in replayed[n0:]), WAIT), 'replay stopped'
        for name, (proc, _) in procs.items():
            assert proc.poll() is None, f'{name} died:\n{_read(tmp_path, name)}'
    finally:
        destroy(ex, [probe])
        codes = {}
        for name, (proc, log) in procs.items():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for name, (proc, log) in procs.items():
            try:
                codes[name] = proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                codes[name] = proc.wait()
            log.close()
    for name, code in codes.items():
        out = _read(tmp_path, name)
        assert code == 0, f'{name} exit {code}:\n{out[-3000:]}'
        assert 'Traceback' not in out, f'{name}:\n{out[-3000:]}'
    _check_record_file(tmp_path)
    total = sum(sum(v.values()) for v in SENT.values())
    print(f'\nSTRESS {total} messages on {len(SENT)} topics in {t_storm:.1f} s of storm '
          f'({time.monotonic() - t_start:.1f} s in all)')
    for topic, kinds in SENT.items():
        print(f'  {topic}: {kinds}')
    for line in REJECTED:
        print(f'  {line}')
    print('  wall time [s]: ' + ', '.join(f'{k} {v:.1f}' for k, v in PHASES.items()))


REJECTED = []
PHASES = {}
PUBS = {}  # topic -> the flood's publisher (which the checks after the storm use too)


def _wait_status(ex, msgs, hardware_id, predicate, timeout=WAIT):
    """Spin until the newest status of ``hardware_id`` satisfies ``predicate``; return it."""
    ok = spin_until(ex, lambda: (_status(msgs, hardware_id) is not None
                                 and predicate(_status(msgs, hardware_id))), timeout)
    return _status(msgs, hardware_id) if ok else None


def _check_sim(ex, probe, joints, diag):
    ns = NS['sim_node']
    pub = PUBS[f'{ns}/joint_commands']
    # a valid command after the storm is applied (a newer stamp than any before)
    u = [0.3] * NJ
    pub.publish(_command(u, sec=1000))
    assert spin_until(ex, lambda: joints and list(joints[-1].effort) == u, WAIT), \
        ('the sim does not apply a valid command after the storm: '
         f'{joints[-1] if joints else None}, {_status(diag, "snake_ros/sim")}')
    first = _wait_status(ex, diag, 'snake_ros/sim', lambda v: True)
    assert first is not None, 'no sim diagnostics'
    # an invalid one is still rejected and counted; the sim still steps
    pub.publish(_command([NAN] * NJ, sec=1001))
    values = _wait_status(ex, diag, 'snake_ros/sim', lambda v: int(v['steps']) > int(
        first['steps']) and int(v['rejected_commands']) > int(first['rejected_commands']))
    assert values is not None, f'sim diagnostics: {first} -> {_status(diag, "snake_ros/sim")}'
    assert list(joints[-1].effort) == u  # the last good command still in use
    REJECTED.append(f'sim_node: rejected_commands {values["rejected_commands"]}, '
                    f'failed_takes {values["failed_takes"]}, steps {values["steps"]}')


def _check_gait(ex, probe, params, refs):
    ns = NS['gait_node']
    pubs = PUBS
    clock = pubs[f'{ns}/clock']
    assert spin_until(ex, lambda: params, WAIT), 'no gait/parameters'
    before = dict(_json(params)['rejected_topics'])
    # valid inputs after the storm are applied
    for name, value in (('amplitude', 0.4), ('frequency', 0.9), ('phase_shift', 0.5),
                        ('heading', 0.0)):
        pubs[f'{ns}/gait/{name}'].publish(Float64(data=value))
    pubs[f'{ns}/cm_pose'].publish(_pose(0.1, 0.0, 0.0, _yaw_q(0.2)))
    phi0 = max(-math.radians(30.0), min(math.radians(30.0),
                                        0.5 * convert.wrap_angle(0.0 - 0.2)))
    tick = [100 * 10**9]

    def applied():
        data = _json(params)
        if data and (data['amplitude'], data['frequency'], data['phase_shift'],
                     data['heading_ref']) == (0.4, 0.9, 0.5, 0.0) and \
                math.isclose(data['offset'], phi0, abs_tol=1e-12):
            return True
        tick[0] += 10**9  # a tick republishes the parameters in heading mode (best effort)
        clock.publish(Clock(clock=convert.ns_to_stamp(tick[0])))
        return False
    assert spin_until(ex, applied, WAIT), f'gait after the storm: {_json(params)}'
    # its references obey that gait: phi_i = alpha sin(psi + i delta) + phi0, so
    # s_i = (phi_i - phi0) / alpha has s_{i+2} + s_i = 2 cos(delta) s_{i+1}
    n0 = len(refs)
    t_ref = tick[0] + 10**9

    def answered():
        if any(convert.stamp_to_ns(m.header.stamp) == t_ref for m in refs[n0:]):
            return True
        clock.publish(Clock(clock=convert.ns_to_stamp(t_ref)))
        return False
    assert spin_until(ex, answered, WAIT), 'no references for a tick after the storm'
    msg = [m for m in refs[n0:] if convert.stamp_to_ns(m.header.stamp) == t_ref][-1]
    s = (np.array(msg.points[0].positions) - phi0) / 0.4
    assert s.size == NJ and np.all(np.abs(s) <= 1.0 + 1e-12)
    np.testing.assert_allclose(s[2:] + s[:-2], 2.0 * math.cos(0.5) * s[1:-1], atol=1e-12)
    # invalid ones after the storm are still rejected, per topic
    for name in GAIT_FLOAT:
        pubs[f'{ns}/gait/{name}'].publish(Float64(data=NAN))
    pubs[f'{ns}/cm_pose'].publish(_pose(0.1, 0.0, 0.0, (0.0, 0.0, 0.0, 0.0)))
    topics = [f'{ns}/gait/{name}' for name in GAIT_FLOAT] + [f'{ns}/cm_pose', f'{ns}/clock']

    def rejected():
        data = _json(params)['rejected_topics']
        if all(data.get(t, 0) > before.get(t, 0) for t in topics):
            return True
        if data.get(f'{ns}/clock', 0) <= before.get(f'{ns}/clock', 0):
            clock.publish(HDR + b'\x01\x02\x03\x04')  # best effort: again until counted
        return False
    assert spin_until(ex, rejected, WAIT), f'{before} -> {_json(params)["rejected_topics"]}'
    data = _json(params)
    assert (data['amplitude'], data['frequency']) == (0.4, 0.9)  # the gait unchanged
    REJECTED.append(f'gait_node: rejected {data["rejected"]} {data["rejected_topics"]}, '
                    f'failed_takes {data["failed_takes"]}')


def _check_controller(ex, probe, commands, diag):
    ns = NS['controller_node']
    pubs = PUBS
    state_pub, refs_pub = pubs[f'{ns}/model_state'], pubs[f'{ns}/joint_references']
    first = _wait_status(ex, diag, 'snake_ros/controller', lambda v: True)
    assert first is not None, 'no controller diagnostics'
    # a valid pair after the storm: the command of compute_input
    gait = GaitParams()
    ns_t = convert.sec_to_ns(5000.0)
    x = _x()
    r = references(gait.omega * 5000.0, N, gait)
    state_pub.publish(messages.model_state_msg(ns_t, x, 'complex', N))
    refs_pub.publish(messages.references_msg(ns_t, r))
    assert spin_until(ex, lambda: any(convert.stamp_to_ns(m.header.stamp) == ns_t
                                      for m in commands), WAIT), 'no command after the storm'
    msg = [m for m in commands if convert.stamp_to_ns(m.header.stamp) == ns_t][-1]
    want = compute_input('linearizing', x, r, SnakeParams(n_links=N), gains=ControllerGains())
    np.testing.assert_allclose(msg.effort, want, rtol=0, atol=1e-12)
    # invalid ones still rejected and counted
    state_pub.publish(_state([NAN] * (N + 2), x[N + 2:], ns_t))
    refs_pub.publish(_refs([[NAN] * NJ], ns_t))
    values = _wait_status(ex, diag, 'snake_ros/controller', lambda v: all(
        int(v[k]) > int(first[k]) for k in ('rejected_states', 'rejected_references')))
    assert values is not None, f'{first} -> {_status(diag, "snake_ros/controller")}'
    REJECTED.append(f'controller_node: rejected_states {values["rejected_states"]}, '
                    f'rejected_references {values["rejected_references"]}, failed_takes '
                    f'{values["failed_takes"]}')


def _check_monitor(ex, probe, prediction, average, diag):
    ns = NS['monitor_node']
    pubs = PUBS
    gait_pub, pose_pub, diag_pub = (pubs[f'{ns}/{t}'] for t in (
        'gait/parameters', 'cm_pose', 'diagnostics'))
    # a valid gait after the storm: its prediction (28)
    gait = GaitParams(alpha=0.45, omega=1.25, delta=0.35, phi0=0.0)
    gait_pub.publish(_gait_json(amplitude=gait.alpha, frequency=gait.omega,
                                phase_shift=gait.delta, offset=gait.phi0))
    pred = predict(N, gait, SimplifiedCoeffs(), SnakeParams().mass)
    want = [pred.v_t, pred.v_n, pred.v_theta, 1.0]
    assert spin_until(ex, lambda: prediction and np.allclose(
        prediction[-1].data, want, rtol=1e-12, atol=0.0), WAIT), 'no prediction after storm'
    # invalid inputs after it: still rejected (and the gait kept)
    gait_pub.publish(String(data='{"amplitude": "not a gait"}'))
    pose_pub.publish(_pose(0.3, NAN, 0.0, _yaw_q(0.0)))
    diag_pub.publish(_diag(dict(rejected_commands='many')))
    # poses from t = 0.5 (time goes back: measurements restart): 1 m in 2 s
    period = 2.0 * math.pi / gait.omega
    n0 = len(average)
    for t, x in ((0.5, 0.0), (2.5, 1.0)):
        pose_pub.publish(_pose(t, x, 0.0, _yaw_q(0.0)))
    assert spin_until(ex, lambda: any(m.data == 0.5 for m in average[n0:]), WAIT), \
        f'average velocity after the storm: {[m.data for m in average[n0:]]}'
    # a pose a period later closes one: diagnostics, with every count (again, until the
    # three rejections above have been taken: they are on other topics)
    t_next = [0.5]
    keys = ('rejected_poses', 'rejected_gait_parameters', 'rejected_diagnostics')

    def counted(v):
        return all(int(v[k]) > 0 for k in keys) and float(v['predicted_v_t']) == pred.v_t

    def close_period():
        v = _status(diag, 'snake_ros/monitor')
        if v is not None and counted(v):
            return True
        t_next[0] += period + 0.01
        pose_pub.publish(_pose(t_next[0], 1.0, 0.0, _yaw_q(0.0)))
        spin_for(ex, 0.05)
        return False
    assert spin_until(ex, close_period, WAIT), f'monitor: {_status(diag, "snake_ros/monitor")}'
    v = _status(diag, 'snake_ros/monitor')
    REJECTED.append('monitor_node: ' + ', '.join(f'{k} {v[k]}' for k in keys)
                    + f', failed_takes {v["failed_takes"]}')


def _check_record(ex, probe, diag):
    ns = NS['record_node']
    after = probe.create_publisher(String, f'{ns}/after', qos.STATE)
    keys = [f'recorded:{ns}/joint_states', f'recorded:{ns}/text', f'recorded:{ns}/after']

    def recorded():
        v = _status(diag, 'snake_ros/record')
        if v is not None and all(int(v.get(k, 0)) > 0 for k in keys):
            return True
        after.publish(String(data='after the storm'))
        spin_for(ex, 0.1)
        return False
    assert spin_until(ex, recorded, WAIT), f'record_node: {_status(diag, "snake_ros/record")}'
    v = _status(diag, 'snake_ros/record')
    REJECTED.append('record_node: ' + ', '.join(f'{k} {v[k]}' for k in keys)
                    + f', failed_takes {v["failed_takes"]}')


def _check_record_file(tmp_path):
    """The recorder's file: the new topic's message and the flooded topics in it."""
    from rclpy.serialization import deserialize_message
    from snake_ros.recording import BagReader
    ns = NS['record_node']
    with BagReader(str(tmp_path / 'record.mcap')) as reader:
        counts = reader.counts()
        texts = [deserialize_message(m.data, String).data for m in reader.messages()
                 if m.topic == f'{ns}/after']
    assert counts.get(f'{ns}/joint_states', 0) > 0 and counts.get(f'{ns}/text', 0) > 0, counts
    assert 'after the storm' in texts
