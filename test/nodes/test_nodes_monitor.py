"""monitor_node: rejected poses keep the state, a restart never overwrites, topic selection.

Its last gait period and consecutive periods against a motion whose averages are known,
the same last period as ``snake-ros analyze`` finds in its log, and the range where (28)
holds beside the prediction.
"""

import hashlib
import math

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from ros_helpers import destroy, Probe, spin_until, wait_matched
from snake_ros.nodes.monitor_node import MonitorNode
from snake_ros.recording import BagReader
from snake_ros.transport import convert, qos
from std_msgs.msg import String


def _pose(t, x, y, yaw=0.0):
    msg = PoseStamped()
    msg.header.stamp = convert.ns_to_stamp(convert.sec_to_ns(t))
    msg.pose.position.x, msg.pose.position.y = float(x), float(y)
    msg.pose.orientation.z, msg.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return msg


def test_non_finite_pose_rejected_and_average_kept(ros_context):
    """A NaN/inf pose is counted and ignored: (30) stays what the good poses give."""
    mon = MonitorNode(context=ros_context, parameter_overrides=[
        Parameter('coefficients_source', value='given')])
    probe = Probe(ros_context)
    pub = probe.publisher(PoseStamped, 'cm_pose', qos.STATE)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(mon)
    ex.add_node(probe)
    try:
        assert wait_matched(ex, pub)
        pub.publish(_pose(0.0, 0.0, 0.0))
        pub.publish(_pose(1.0, 0.3, 0.4))
        assert spin_until(ex, lambda: mon.average_velocity == mon.average_velocity)
        assert mon.average_velocity == 0.5
        for bad in (_pose(2.0, math.nan, 0.0), _pose(2.0, 0.0, math.inf),
                    _pose(2.0, 1.0, 1.0, yaw=math.nan)):
            pub.publish(bad)
        assert spin_until(ex, lambda: mon.rejected_poses == 3)
        assert mon.average_velocity == 0.5
        assert mon.summary()['rejected_poses'] == 3
        # payloads that are no PoseStamped: rmw drops them before an object subscription,
        # the monitor's raw one (no intra-process bus) rejects and counts each
        rejected = 3
        for data in (b'\x00\x01\x00\x00\x01', b'\x00\x01\x00\x00' + b'\xff' * 40):
            pub.publish(data)
            rejected += 1 if mon._wire.raw else 0
            assert spin_until(ex, lambda: mon.rejected_poses == rejected, 5.0)
        spin_until(ex, lambda: False, 0.05)
        assert mon.rejected_poses == rejected and mon.average_velocity == 0.5
        pub.publish(_pose(2.0, 0.6, 0.8))
        assert spin_until(ex, lambda: abs(mon.average_velocity - 0.5) < 1e-12
                          and mon.summary()['duration'] == 2.0)
        assert mon.summary()['rejected_poses'] == rejected
    finally:
        destroy(ex, [mon, probe])


def test_restarted_recorder_writes_a_new_file(ros_context, tmp_path):
    """record_path already taken: the new log gets a new name, the old one is untouched."""
    old = tmp_path / 'run.mcap'
    old.write_bytes(b'an earlier log')
    digest = hashlib.sha256(old.read_bytes()).hexdigest()
    mon = MonitorNode(context=ros_context, parameter_overrides=[
        Parameter('coefficients_source', value='given'), Parameter('record', value=True),
        Parameter('record_path', value=str(old))])
    try:
        path = mon._writer.path
        assert path != str(old) and path.endswith('.mcap')
    finally:
        mon.on_exit()
        mon.destroy_node()
    assert hashlib.sha256(old.read_bytes()).hexdigest() == digest
    assert (tmp_path / path.split('/')[-1]).stat().st_size > 0


def test_record_include_and_exclude_select_the_topics(ros_context, tmp_path):
    """Relative patterns are in the node's namespace; exclude wins; a blank one is refused."""
    from sensor_msgs.msg import JointState
    from snake_ros.nodes.parameters import ParameterError
    from std_msgs.msg import String
    ns = '/snake1'
    probe = Probe(ros_context, namespace=ns)
    for topic in ('joint_states', 'link_poses', 'model_state'):
        probe.publisher(JointState, topic, qos.STATE)
    probe.publisher(String, 'notes', qos.STATE)
    probe.publisher(String, '/elsewhere/notes', qos.STATE)
    mon = MonitorNode(context=ros_context, namespace=ns, parameter_overrides=[
        Parameter('coefficients_source', value='given'), Parameter('record', value=True),
        Parameter('record_path', value=str(tmp_path / 'sel.mcap')),
        Parameter('record_include', value=['*_state*', 'link_poses', 'notes']),
        Parameter('record_exclude', value=['/snake1/model_state', 'not*'])])
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(mon)
    ex.add_node(probe)
    try:
        recorder = mon._recorder
        assert spin_until(ex, lambda: {f'{ns}/joint_states', f'{ns}/link_poses'}
                          <= set(recorder.topics), 10.0), recorder.topics
        ex.spin_once(timeout_sec=0.3)  # a further discovery round
        assert set(recorder.topics) == {f'{ns}/joint_states', f'{ns}/link_poses'}
    finally:
        mon.on_exit()
        destroy(ex, [mon, probe])
    for bad in ([' '], ['ok', '']):
        try:
            MonitorNode(context=ros_context, parameter_overrides=[
                Parameter('record_exclude', value=bad)]).destroy_node()
        except ParameterError as exc:
            assert 'record_exclude: empty topic pattern' in str(exc)
        else:
            raise AssertionError(f'{bad!r} accepted')


def test_record_node_takes_the_same_patterns(ros_context, tmp_path):
    """record_node: record_exclude adds to its own path topic, which is never recorded."""
    from sensor_msgs.msg import JointState
    from snake_ros.nodes.record_node import RecordNode
    probe = Probe(ros_context)
    for topic in ('joint_states', 'link_poses'):
        probe.publisher(JointState, topic, qos.STATE)
    rec = RecordNode(context=ros_context, parameter_overrides=[
        Parameter('record_path', value=str(tmp_path / 'rn.mcap')),
        Parameter('record_exclude', value=['link_*', '/rosout', '/parameter_events'])])
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(rec)
    ex.add_node(probe)
    try:
        assert spin_until(ex, lambda: '/joint_states' in rec.recorder.topics, 10.0)
        ex.spin_once(timeout_sec=0.3)
        assert set(rec.recorder.topics) == {'/joint_states'}
    finally:
        rec.on_exit()
        destroy(ex, [rec, probe])


def test_bringup_gates_on_the_recorder_only_when_it_records_cm_pose(domain_id, tmp_path):
    """The sim waits for the recorder's cm_pose subscription only if the recorder takes it."""
    from snake_ros.cli.bringup import _node_defaults, run_in_process

    def gate(monitor, namespace=None):
        return _node_defaults('sim_node', None, {'monitor_node': monitor},
                              namespace)['start_subscribers']

    assert gate({}) == 1 and gate({'record': True}) == 2
    assert gate({'record': True, 'record_exclude': ['cm_pose']}) == 1
    assert gate({'record': True, 'record_include': ['joint_*']}) == 1
    assert gate({'record': True, 'record_include': ['*pose*']}) == 2
    assert gate({'record': True, 'record_exclude': ['/s1/cm_pose']}, '/s1') == 1
    assert gate({'record': True, 'record_exclude': ['/s2/cm_pose']}, '/s1') == 2
    # without the fix this run waited for a second cm_pose subscriber forever
    path = tmp_path / 'no_pose.mcap'
    summary = run_in_process(duration=0.5, domain_id=domain_id, timeout=60, node_params={
        'monitor_node': dict(coefficients_source='given', record=True, record_path=str(path),
                             record_exclude=['cm_pose'])})
    assert summary['sim']['finished'], summary['sim']
    with BagReader(str(path)) as reader:
        counts = reader.counts()
    assert '/cm_pose' not in counts and counts['/model_state'] >= 50, counts


def _gait_msg(alpha, omega, delta=0.42, n_links=10):
    return convert.json_msg(dict(amplitude=alpha, frequency=omega, phase_shift=delta,
                                 offset=0.0, n_links=n_links))


def test_last_period_and_periods_are_the_core_windows(ros_context):
    """Poses of a known motion: the last period [t - P, t] and whole periods from t0."""
    mon = MonitorNode(context=ros_context, parameter_overrides=[
        Parameter('coefficients_source', value='given')])
    probe = Probe(ros_context)
    pub = probe.publisher(PoseStamped, 'cm_pose', qos.STATE)
    gait_pub = probe.publisher(String, 'gait/parameters', qos.LATCHED)
    diags = probe.listen(DiagnosticArray, 'diagnostics', qos.STATE)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(mon)
    ex.add_node(probe)
    period, v, h0, rate = 1.5, (0.3, -0.1), math.pi - 0.2, 0.4
    t = np.round(np.arange(0.0, 4.0, 0.035), 9)  # period ends fall between the samples
    try:
        assert wait_matched(ex, pub) and wait_matched(ex, gait_pub)
        gait_pub.publish(_gait_msg(0.3, 2.0 * math.pi / period))
        assert spin_until(ex, lambda: mon._gait is not None)
        for ti in t:  # constant velocity, heading through pi (a wrap in the quaternions)
            pub.publish(_pose(ti, v[0] * ti, v[1] * ti, yaw=h0 + rate * ti))
            spin_until(ex, lambda: mon.summary()['duration'] >= ti - 1e-9, 5.0)
        assert mon.summary()['duration'] == pytest.approx(t[-1])

        def expected(start, end):
            hbar = float(np.mean(h0 + rate * t[(t >= start - 1e-9) & (t <= end + 1e-9)]))
            c, s = math.cos(hbar), math.sin(hbar)
            return c * v[0] + s * v[1], -s * v[0] + c * v[1], rate

        last = mon.summary()['last_period']
        assert last['t_end'] == pytest.approx(t[-1]) and last['t_start'] == pytest.approx(
            t[-1] - period)
        assert (last['v_t'], last['v_n'], last['turn_rate']) == pytest.approx(
            expected(last['t_start'], last['t_end']), rel=1e-9)
        # whole periods from the first pose, exactly P long
        np.testing.assert_allclose([(r['t_start'], r['t_end']) for r in mon.periods],
                                   [(0.0, 1.5), (1.5, 3.0)], rtol=0, atol=1e-12)
        for r in mon.periods:
            assert (r['v_t'], r['v_n'], r['turn_rate']) == pytest.approx(
                expected(r['t_start'], r['t_end']), rel=1e-9)
        assert len(mon._poses) <= period / 0.035 + 2  # only the last period is kept
        # with given c1..c4 the range where (28) holds is not known, and it says so
        rng = mon.summary()['prediction_range']
        assert rng['status'] == 'unknown' and 'not known' in rng['text']
        assert spin_until(ex, lambda: len(diags) >= 2)
        values = {kv.key: kv.value for kv in diags[-1].status[0].values}
        assert values['prediction_range_status'] == 'unknown'
        # published as the second period closes, at the first pose past 3 s: its last period
        t_close = t[t >= 3.0][0]
        assert float(values['period_t_end']) == pytest.approx(t_close)
        assert float(values['period_t_start']) == pytest.approx(t_close - period)
        assert 'not known' in values['prediction_range']
    finally:
        destroy(ex, [mon, probe])


def test_range_of_28_beside_the_fitted_prediction(ros_context):
    """Fitted c1..c4 for the paper's robot: 30 deg is beyond where (28) holds, 3 deg not."""
    mon = MonitorNode(context=ros_context)  # coefficients_source fit, the N = 10 robot
    probe = Probe(ros_context)
    gait_pub = probe.publisher(String, 'gait/parameters', qos.LATCHED)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(mon)
    ex.add_node(probe)
    omega, delta = math.radians(70.0), 0.42009515036395406
    try:
        assert wait_matched(ex, gait_pub)
        gait_pub.publish(_gait_msg(math.radians(30.0), omega, delta))
        assert spin_until(ex, lambda: mon._gait is not None)
        s = mon.summary()
        rng = s['prediction_range']
        assert s['coefficients_source'] == 'fitted' and s['prediction_valid']
        assert rng['status'] == 'beyond'
        assert math.radians(2.5) < rng['alpha_max'] < math.radians(10.0)
        assert rng['text'].startswith('(28) holds within 10 % up to alpha \u2248 ')
        assert 'this gait (alpha = 30 deg) is beyond it, so a gap to the measured speed is ' \
            'expected' in rng['text']
        assert rng['text'] in mon.summary_line()
        gait_pub.publish(_gait_msg(math.radians(3.0), omega, delta))
        assert spin_until(ex, lambda: mon.summary()['prediction_range']['status'] == 'within')
        assert 'this gait (alpha = 3 deg) is within it' in mon.summary()['prediction_range'][
            'text']
    finally:
        destroy(ex, [mon, probe])


def test_same_last_period_as_analyze_of_its_log(domain_id, tmp_path):
    """The node set's run: the monitor's last period is the one analyze finds in the log."""
    from snake_ros.analysis import analyze_file
    from snake_ros.cli.bringup import run_in_process
    path = tmp_path / 'run.mcap'
    omega = math.radians(200.0)  # P = 1.8 s: one whole period and the last in 2.5 s
    summary = run_in_process(duration=2.5, domain_id=domain_id, timeout=120, node_params={
        'gait_node': dict(frequency=omega),
        'monitor_node': dict(coefficients_source='given', record=True,
                             record_path=str(path))})
    assert summary['sim']['finished'], summary['sim']
    live = summary['last_period']
    logged = analyze_file(str(path))['last_period']
    assert live['t_start'] == pytest.approx(2.5 - 2.0 * math.pi / omega, abs=1e-9)
    for key in ('t_start', 't_end', 'v_t', 'v_n', 'turn_rate'):
        assert logged[key] == pytest.approx(live[key], rel=1e-9, abs=1e-12), key
    assert live['v_t'] > 0.01  # it crawls: the comparison is not of zeros
