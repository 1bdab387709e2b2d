"""snake_ros.analysis on logs built here from run_held (no node set needed).

The log holds the messages the node set publishes (joint_states, cm_pose,
cm_velocity, link_poses, model_state, joint_references, gait/parameters,
/clock), built from a zero-order-hold closed-loop run and serialized with
rclpy, in a McapBagWriter file with the run's config as metadata.
"""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from repo_paths import REPO

from snake_ros import analysis
from snake_ros.core import complex_model as cm
from snake_ros.core.averaging import predict, validity_range
from snake_ros.core.fitting import period_averages
from snake_ros.core.gait import references
from snake_ros.core.params import GaitParams, SimplifiedCoeffs, SnakeParams
from snake_ros.core.periods import last_period_average
from snake_ros.core.simulate import run_held
from snake_ros.recording.writer import McapBagWriter
import yaml

NS = 1_000_000_000
QOS = [dict(history='keep_last', depth=10, reliability='reliable', durability='volatile',
            deadline='0', lifespan='0', liveliness='automatic',
            liveliness_lease_duration='0', avoid_ros_namespace_conventions=False)]
SNAKE = SnakeParams(n_links=6)
GAIT = GaitParams(alpha=math.radians(30.0), omega=math.radians(120.0), delta=0.6,
                  phi0=math.radians(2.0))
COEFFS = dict(c1=0.5, c2=2.5, c3=0.6, c4=15.0)
DURATION = 8.0
PNG = b'\x89PNG\r\n\x1a\n'


def _stamp(ns):
    from builtin_interfaces.msg import Time
    return Time(sec=int(ns) // NS, nanosec=int(ns) % NS)


def _quat(yaw):
    from geometry_msgs.msg import Quaternion
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


def _messages(result, k, ns, gait):
    """(topic suffix, type, message) of sample k of a complex-model RunResult."""
    from geometry_msgs.msg import Pose, PoseArray, PoseStamped, TwistStamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    n = result.n
    x = result.x[k]
    theta, p, thetadot, pdot = x[:n], x[n:n + 2], x[n + 2:2 * n + 2], x[2 * n + 2:]
    u = result.meta['u'][k - 1] if k > 0 else np.zeros(n - 1)
    names = [f'joint_{i + 1}' for i in range(n - 1)]
    out = [('/clock', 'rosgraph_msgs/msg/Clock', Clock(clock=_stamp(ns)))]
    js = JointState(name=names, position=cm.joint_angles(theta).tolist(),
                    velocity=cm.joint_angles(thetadot).tolist(), effort=u.tolist())
    js.header.stamp = _stamp(ns)
    out.append(('joint_states', 'sensor_msgs/msg/JointState', js))
    ms = JointState(name=[f'theta_{i + 1}' for i in range(n)] + ['p_x', 'p_y'],
                    position=x[:n + 2].tolist(), velocity=x[n + 2:].tolist(),
                    effort=[0.0] * (n + 2))
    ms.header.stamp = _stamp(ns)
    ms.header.frame_id = 'world'
    out.append(('model_state', 'sensor_msgs/msg/JointState', ms))
    pose = PoseStamped()
    pose.header.stamp, pose.header.frame_id = _stamp(ns), 'world'
    pose.pose.position.x, pose.pose.position.y = float(p[0]), float(p[1])
    pose.pose.orientation = _quat(float(np.mean(theta)))
    out.append(('cm_pose', 'geometry_msgs/msg/PoseStamped', pose))
    tw = TwistStamped()
    tw.header.stamp, tw.header.frame_id = _stamp(ns), 'world'
    tw.twist.linear.x, tw.twist.linear.y = float(pdot[0]), float(pdot[1])
    tw.twist.angular.z = float(np.mean(thetadot))
    out.append(('cm_velocity', 'geometry_msgs/msg/TwistStamped', tw))
    X, Y = cm.link_positions(theta, p, result.snake)
    pa = PoseArray()
    pa.header.stamp, pa.header.frame_id = _stamp(ns), 'world'
    poses = []
    for xi, yi, th in zip(X, Y, theta):
        q = Pose()
        q.position.x, q.position.y = float(xi), float(yi)
        q.orientation = _quat(float(th))
        poses.append(q)
    pa.poses = poses
    out.append(('link_poses', 'geometry_msgs/msg/PoseArray', pa))
    ref = references(gait.omega * result.t[k], n, gait)
    jt = JointTrajectory(joint_names=names)
    jt.header.stamp = _stamp(ns)
    jt.points = [JointTrajectoryPoint(positions=ref[0].tolist(), velocities=ref[1].tolist(),
                                      accelerations=ref[2].tolist())]
    out.append(('joint_references', 'trajectory_msgs/msg/JointTrajectory', jt))
    return out


def write_log(path, result, namespace='', skip=(), config=True, gait_topic=True,
              chunk_size=64 * 1024, ref_points=1, metadata=None):
    """
    Serialize ``result`` (a complex-model run_held RunResult) into an MCAP log.

    ``ref_points`` H > 1: joint_references as the gait's horizon writes them, a
    message of H points every H/2 ticks; the second half of each message is
    wrong (doubled), as a stale look-ahead is, and the next message corrects it.
    """
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String
    gait = result.gait
    values = dict(SNAKE.to_dict(), amplitude=gait.alpha, frequency=gait.omega,
                  phase_shift=gait.delta, offset=gait.phi0, kp=20.0, kd=5.0, **COEFFS)
    meta = {'config_yaml': yaml.safe_dump({'/**': {'ros__parameters': values}})} if config \
        else {}
    meta.update(metadata or {})
    ns_prefix = namespace.rstrip('/')
    with McapBagWriter(path, snake_ros_metadata=meta, chunk_size=chunk_size) as w:
        def put(suffix, type_name, msg, ns):
            if suffix in skip:
                return
            topic = suffix if suffix.startswith('/') else f'{ns_prefix}/{suffix}'
            if not w.has_topic(topic):
                w.add_topic(topic, type_name, QOS)
            w.write(topic, serialize_message(msg), log_time=10 * NS + ns, publish_time=ns)

        if gait_topic:
            put('gait/parameters', 'std_msgs/msg/String', String(data=json.dumps(dict(
                amplitude=gait.alpha, frequency=gait.omega, phase_shift=gait.delta,
                offset=gait.phi0, n_links=result.n))), 0)
        for k in range(len(result.t)):
            ns = int(round(result.t[k] * NS))
            for suffix, type_name, msg in _messages(result, k, ns, gait):
                if suffix != 'joint_references' or ref_points == 1:
                    put(suffix, type_name, msg, ns)
            if ref_points > 1 and k % (ref_points // 2) == 0:
                put('joint_references', 'trajectory_msgs/msg/JointTrajectory',
                    _ref_chunk(result, k, ref_points), ns)
    return path


def _ref_chunk(result, k, count):
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    gait, n = result.gait, result.n
    jt = JointTrajectory(joint_names=[f'joint_{i + 1}' for i in range(n - 1)])
    jt.header.stamp = _stamp(int(round(result.t[k] * NS)))
    for j in range(min(count, len(result.t) - k)):
        ref = references(gait.omega * result.t[k + j], n, gait)
        ref = [r * (2.0 if j >= count // 2 else 1.0) for r in ref]
        d = int(round(result.t[k + j] * NS)) - int(round(result.t[k] * NS))
        jt.points.append(JointTrajectoryPoint(
            positions=ref[0].tolist(), velocities=ref[1].tolist(), accelerations=ref[2].tolist(),
            time_from_start=Duration(sec=d // NS, nanosec=d % NS)))
    return jt


@pytest.fixture(scope='module')
def run():
    return run_held(SNAKE, GAIT, duration=DURATION, dt=0.01)


@pytest.fixture(scope='module')
def log(run, tmp_path_factory):
    return write_log(str(tmp_path_factory.mktemp('log') / 'run.mcap'), run)


def _cli(*args):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    return subprocess.run([sys.executable, '-m', 'snake_ros.cli', *args], capture_output=True,
                          text=True, timeout=240, env=env)


def test_analysis_matches_the_run(run, log):
    res = analysis.analyze_file(log)
    assert res['recovered'] is False
    assert res['average_velocity'] == pytest.approx(run.average_velocity(), rel=1e-9, abs=1e-12)
    assert res['n_links'] == SNAKE.n_links
    assert res['gait']['source'].endswith('gait/parameters')
    assert res['gait']['omega'] == pytest.approx(GAIT.omega)
    after = res['after']
    assert after == pytest.approx(2.0)  # 5 / 2.5 s with kp = 20, kd = 5
    rows = period_averages(run.t, run.p, run.heading, GAIT.omega, after)
    assert len(res['periods']) == len(rows) >= 2
    got = np.array([[r['t_end'], r['v_t'], r['v_n'], r['turn_rate']] for r in res['periods']])
    np.testing.assert_allclose(got, rows, rtol=1e-9, atol=1e-12)
    te = res['tracking_error']
    assert te['max'] == pytest.approx(run.tracking_error_max(after), rel=1e-9)
    sel = run.t >= after - 1e-9
    rms = float(np.sqrt(np.mean((run.phi_ref[sel] - run.phi[sel]) ** 2)))
    assert te['rms'] == pytest.approx(rms, rel=1e-9)
    assert te['samples'] == int(sel.sum())
    pred = res['prediction']
    expected = predict(SNAKE.n_links, GAIT, SimplifiedCoeffs(**COEFFS), SNAKE.mass)
    assert pred['stable'] and pred['v_t'] == pytest.approx(expected.v_t)
    assert 'log config' in pred['coefficients_source']
    assert res['link_length']['value'] == pytest.approx(SNAKE.link_length)
    # the last gait period [T - P, T] (the demo's and the monitor's), from the log as from
    # the run's own arrays
    last = res['last_period']
    period = 2.0 * math.pi / GAIT.omega
    assert last['t_end'] == pytest.approx(DURATION) and last['t_start'] == pytest.approx(
        DURATION - period)
    direct = last_period_average(run.t, run.p, np.unwrap(run.heading), GAIT.omega)
    for key in ('v_t', 'v_n', 'turn_rate'):
        assert last[key] == pytest.approx(direct[key], rel=1e-9, abs=1e-12)
    # given c1..c4: where (28) holds is not known, and analyze says so
    assert pred['range']['status'] == 'unknown' and 'not known' in pred['range']['text']


def test_references_of_several_points_a_message(run, log, tmp_path):
    """The gait's horizon (overlapping messages of 8 points): as one point a message."""
    path = write_log(str(tmp_path / 'chunks.mcap'), run, gait_topic=False, config=False,
                     ref_points=8)
    one, eight = analysis.load_log(log), analysis.load_log(path)
    np.testing.assert_array_equal(eight.t_refs, one.t_refs)
    np.testing.assert_array_equal(eight.refs, one.refs)
    res = analysis.analyze_file(path)
    assert res['tracking_error'] == analysis.analyze_file(log)['tracking_error']
    assert res['gait']['source'] == 'identified from joint_references'
    assert res['gait']['omega'] == pytest.approx(GAIT.omega, rel=1e-9)


def test_explicit_after_and_json_is_strict(run, log):
    res = analysis.analyze_file(log, after=0.5)
    rows = period_averages(run.t, run.p, run.heading, GAIT.omega, 0.5)
    np.testing.assert_allclose([r['v_t'] for r in res['periods']], rows[:, 1], rtol=1e-9)
    json.dumps(analysis.json_safe(res), allow_nan=False)


def test_without_config_defaults_and_identified_gait(run, tmp_path):
    path = write_log(str(tmp_path / 'bare.mcap'), run, config=False, gait_topic=False,
                     skip=('link_poses',))
    res = analysis.analyze_file(path)
    g = res['gait']
    assert g['source'] == 'identified from joint_references'
    for key in ('alpha', 'omega', 'delta', 'phi0'):
        assert g[key] == pytest.approx(getattr(GAIT, key), rel=1e-6, abs=1e-9)
    assert res['prediction']['coefficients_source'].startswith('default SimplifiedCoeffs')
    assert res['average_velocity'] == pytest.approx(run.average_velocity(), rel=1e-9)
    # link length estimated from link CM distances when no config
    path2 = write_log(str(tmp_path / 'bare2.mcap'), run, config=False)
    data = analysis.load_log(path2, need_links=True)
    assert data.link_length_source == 'distances between link CMs'
    assert data.link_length == pytest.approx(SNAKE.link_length, rel=1e-9)


def test_range_of_28_from_the_monitors_fit_report(run, tmp_path):
    """The monitor's fit report in the metadata: analyze states the range beside (28)."""
    alphas = np.radians([2.5, 5.0, 10.0])
    validity = dict(validity_range(alphas, -4.0 * alphas ** 2), omega=GAIT.omega,
                    delta=GAIT.delta)
    fit = dict(c2_over_c1=COEFFS['c2'] / COEFFS['c1'], validity=validity)
    path = write_log(str(tmp_path / 'fit.mcap'), run, metadata=dict(
        coefficients=json.dumps(COEFFS), coefficients_source='fitted',
        coefficient_fit=json.dumps(fit)))
    res = analysis.analyze_file(path)
    rng = res['prediction']['range']
    assert rng['status'] == 'beyond'
    assert rng['alpha_max'] == pytest.approx(math.sqrt(0.1 / 4.0), rel=1e-9)
    text = analysis.summary_text(dict(res, file='fit.mcap'))
    assert ('where (28) holds: (28) holds within 10 % up to alpha \u2248 9.1 deg for this '
            'robot; this gait (alpha = 30 deg) is beyond it, so a gap to the measured speed '
            'is expected') in text
    assert 'measured (last period) / predicted v_t' in text
    # a fit report from before the range was measured: not known, and why
    del fit['validity']
    path = write_log(str(tmp_path / 'old.mcap'), run, metadata=dict(
        coefficients=json.dumps(COEFFS), coefficient_fit=json.dumps(fit)))
    rng = analysis.analyze_file(path)['prediction']['range']
    assert rng['status'] == 'unknown' and 'recorded before' in rng['text']


def test_unstable_prediction_is_reported(tmp_path):
    gait = GAIT.replace(phi0=0.5)  # beyond c1 N / (2 c2 (N-1)) = 0.06
    r = run_held(SNAKE, gait, duration=1.0, dt=0.01)
    res = analysis.analyze_file(write_log(str(tmp_path / 'u.mcap'), r))
    assert res['prediction']['stable'] is False
    assert 'stability threshold' in res['prediction']['reason']
    assert 'no prediction: ' in analysis.summary_text(dict(res, file='u.mcap'))


def test_missing_references_skips_tracking(run, tmp_path):
    path = write_log(str(tmp_path / 'norefs.mcap'), run, skip=('joint_references',))
    res = analysis.analyze_file(path)
    assert res['tracking_error'] is None
    assert any('no joint_references' in n for n in res['notes'])
    assert res['average_velocity'] == pytest.approx(run.average_velocity(), rel=1e-9)


def test_namespaced_log_and_link_pose_fallback(run, tmp_path):
    path = write_log(str(tmp_path / 'ns.mcap'), run, namespace='/snake1', skip=('cm_pose',))
    res = analysis.analyze_file(path)
    assert res['topics']['link_poses'] == '/snake1/link_poses'
    assert any('no cm_pose' in n for n in res['notes'])
    # the CM as the mean of equal-mass link CMs is the robot's CM
    assert res['average_velocity'] == pytest.approx(run.average_velocity(), rel=1e-9)
    assert analysis.analyze_file(path, namespace='snake1')['samples'] == len(run.t)
    with pytest.raises(analysis.AnalysisError, match='no cm_pose or link_poses'):
        analysis.analyze_file(path, namespace='/other')


def test_cli_analyze_summary_json_and_plots(log, tmp_path):
    proc = _cli('analyze', log)
    assert proc.returncode == 0, proc.stderr
    assert 'average velocity (30)' in proc.stdout
    assert 'prediction (28)' in proc.stdout and 'log config' in proc.stdout
    plots = tmp_path / 'plots'
    proc = _cli('analyze', log, '--json', '--plots', str(plots))
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout)
    names = sorted(os.path.basename(p) for p in res['plots'])
    assert names == ['joints.png', 'path.png', 'velocity.png']
    for p in res['plots']:
        with open(p, 'rb') as f:
            assert f.read(8) == PNG
        assert os.path.getsize(p) > 5000


def _gif_frames(path):
    """The decoded frames of a GIF, shape (n, H, W, 3) uint8."""
    from PIL import Image
    with Image.open(path) as im:
        frames = []
        for k in range(im.n_frames):
            im.seek(k)
            frames.append(np.asarray(im.convert('RGB')))
    return np.stack(frames)


def _near(frames, rgb, tol=40):
    """Pixels per frame within ``tol`` levels (each channel) of colour ``rgb``, shape (n,)."""
    close = (np.abs(frames.astype(int) - np.array(rgb)) <= tol).all(axis=-1)
    return close.reshape(len(frames), -1).sum(axis=1)


def _check_frames(frames, count, width, height):
    """Frame count and size, and every frame shows the links and the head, moving."""
    import matplotlib.colors as mcolors
    assert frames.shape == (count, height, width, 3)
    blue = [round(255 * c) for c in mcolors.to_rgb('C0')]  # the links
    red = [round(255 * c) for c in mcolors.to_rgb('C3')]  # the head
    # N = 6 links of 3 pt (>= 1.5 px at 40 dpi) spanning >= 0.84 m of a view <= 3 m wide
    assert (_near(frames, blue) > 20).all()
    assert (_near(frames, red) > 0).all()
    assert (_near(frames, (255, 255, 255), tol=0) > 0.3 * width * height).all()
    assert not np.array_equal(frames[0], frames[-1])


def test_render_gif(log, tmp_path):
    out = str(tmp_path / 'snake.gif')
    info = analysis.render_file(log, out, fps=10, speed=2.0, size=(3.0, 3.0), dpi=60)
    assert info['frames'] == 41  # 8 s at 2x, 10 fps: 40 steps + the first frame
    with open(out, 'rb') as f:
        assert f.read(6) == b'GIF89a'
    _check_frames(_gif_frames(out), 41, 180, 180)  # 3 in at 60 dpi
    info = analysis.render_file(log, out.replace('.gif', '_f.gif'), fps=50, speed=0.1,
                                camera='follow', size=(2.0, 2.0), dpi=40, max_frames=30)
    assert info['frames'] <= 30
    assert any('speed raised' in n for n in info['notes'])
    _check_frames(_gif_frames(out.replace('.gif', '_f.gif')), info['frames'], 80, 80)


@pytest.mark.parametrize('camera', ['fixed', 'follow'])
def test_animation_frames_are_full_draws(log, camera):
    """Each frame (fixed camera: the static part restored, the rest drawn) is a full draw."""
    data = analysis.load_log(log, need_links=True)
    t, xy, yaw, _ = analysis.body_frames(data)
    idx, _ = analysis.frame_times(t, 10.0, 2.0)
    # 2 in at 50 dpi: the legend covers part of the path, so both ways of drawing it run
    frames = analysis.AnimationFrames(data, t, xy, yaw, idx, camera, (2.0, 2.0), 50)
    full = analysis.AnimationFrames(data, t, xy, yaw, idx, camera, (2.0, 2.0), 50,
                                    full_draw=True)
    assert len(frames) == len(full) == len(idx) and frames.shape == (100, 100)
    drawn = np.stack([frames[f][..., :3].copy() for f in range(len(frames))])
    for f in range(len(full)):
        assert np.array_equal(drawn[f], full[f][..., :3]), f
    assert np.array_equal(frames[-1], full[len(full) - 1])
    _check_frames(drawn, len(idx), 100, 100)
    with pytest.raises(IndexError):
        frames[len(frames)]


def test_animation_frames_trail_under_the_legend():
    """The CM trail runs into the legend (upper left): frames before and after are full draws."""
    from types import SimpleNamespace
    n, length, k = 4, 0.25, 30
    t = np.linspace(0.0, 3.0, k)
    s = t / t[-1]
    # the body slides along y = 0 (the view: x -0.625..1.625, y -1.125..1.125); the
    # trail goes from its start to the upper left corner, under the legend from s ~ 0.8
    xy = np.stack([np.column_stack([s + length * (j - 1.5), np.zeros(k)]) for j in range(n)],
                  axis=1)
    data = SimpleNamespace(link_length=length, t_pose=t,
                           p=np.column_stack([0.5 - 1.1 * s, 1.1 * s]))
    yaw = np.zeros((k, n))
    idx = np.arange(k)
    frames = analysis.AnimationFrames(data, t, xy, yaw, idx, 'fixed', (2.5, 2.5), 60)
    full = analysis.AnimationFrames(data, t, xy, yaw, idx, 'fixed', (2.5, 2.5), 60,
                                    full_draw=True)
    for f in range(k):
        assert np.array_equal(frames[f], full[f]), f


def test_write_gif_palette(tmp_path):
    """Up to 256 colours are kept exactly; beyond that the most frequent ones are."""
    rng = np.random.default_rng(5)
    few = rng.integers(0, 256, (40, 3), dtype=np.uint8)
    frames = [np.full((30, 40, 4), 255, np.uint8) for _ in range(5)]
    for k, frame in enumerate(frames):
        frame[..., :3] = few[rng.integers(0, 40, (30, 40))]
        frame[k, k] = (0, 0, 0, 255)
    out = str(tmp_path / 'few.gif')
    assert analysis.write_gif(out, frames, 10.0) == 5
    assert np.array_equal(_gif_frames(out), np.stack([f[..., :3] for f in frames]))
    many = [np.full((60, 60, 4), 255, np.uint8) for _ in range(3)]
    for frame in many:  # 1200 random colours on a white background
        frame[:20, :, :3] = rng.integers(0, 256, (20, 60, 3), dtype=np.uint8)
    out = str(tmp_path / 'many.gif')
    assert analysis.write_gif(out, many, 10.0) == 3
    decoded = _gif_frames(out).astype(int)
    assert (decoded[:, 20:] == 255).all()
    assert np.abs(decoded - np.stack([f[..., :3] for f in many])).mean() < 10


def test_render_mp4(log, tmp_path):
    pytest.importorskip('imageio_ffmpeg')
    import imageio
    out = str(tmp_path / 'snake.mp4')
    info = analysis.render_file(log, out, fps=10, speed=4.0, size=(3.2, 3.2), dpi=50)
    with imageio.get_reader(out) as reader:
        assert reader.count_frames() == info['frames'] == 21
        assert reader.get_data(0).shape == (160, 160, 3)


def test_cli_render_and_bad_output(log, tmp_path):
    out = str(tmp_path / 'cli.gif')
    proc = _cli('render', log, '-o', out, '--fps', '5', '--speed', '4')
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f'wrote {out}: ')
    proc = _cli('render', log, '-o', str(tmp_path / 'x.avi'))
    assert proc.returncode == 2
    assert proc.stderr.count('\n') == 1 and 'Traceback' not in proc.stderr


def _bad_file_cases(tmp_path, log):
    with open(log, 'rb') as f:
        data = f.read()
    cases = {}
    (tmp_path / 'text.mcap').write_bytes(b'this is not an mcap file\n' * 10)
    cases['not an MCAP file'] = str(tmp_path / 'text.mcap')
    (tmp_path / 'head.mcap').write_bytes(data[:5])
    cases['truncated'] = str(tmp_path / 'head.mcap')
    (tmp_path / 'empty.mcap').write_bytes(b'')
    cases['empty'] = str(tmp_path / 'empty.mcap')
    from mcap.writer import Writer
    with open(tmp_path / 'other.mcap', 'wb') as f:
        w = Writer(f)
        w.start(profile='x-custom', library='test')
        w.finish()
    cases['profile'] = str(tmp_path / 'other.mcap')
    cases['No such file'] = str(tmp_path / 'missing.mcap')
    with McapBagWriter(str(tmp_path / 'notopics.mcap')) as w:
        w.add_topic('/chatter', 'std_msgs/msg/String', QOS)
    cases['no cm_pose or link_poses'] = str(tmp_path / 'notopics.mcap')
    return cases


def _main(capsys, *args):
    from snake_ros import cli
    rc = cli.main(list(args))
    out, err = capsys.readouterr()
    return rc, out, err


def test_bad_files_exit_2_with_one_line(log, tmp_path, capsys):
    cases = _bad_file_cases(tmp_path, log)
    for expect, path in cases.items():
        for cmd in (('analyze', path), ('render', path, '-o', str(tmp_path / 'o.gif'))):
            rc, out, err = _main(capsys, *cmd)
            assert rc == 2, (expect, out, err)
            assert err.count('\n') == 1, (expect, err)
            assert err.startswith('snake-ros: error: ')
            assert expect in err, (expect, err)
            assert 'Traceback' not in err
    # and as a separate process: one line on stderr, exit status 2
    proc = _cli('analyze', cases['profile'])
    assert proc.returncode == 2
    assert proc.stderr.count('\n') == 1 and 'Traceback' not in proc.stderr


def test_truncated_copy_still_analyses(run, tmp_path):
    full = write_log(str(tmp_path / 'full.mcap'), run, chunk_size=16 * 1024)
    with open(full, 'rb') as f:
        data = f.read()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[:int(0.7 * len(data))])
    res = analysis.analyze_file(str(cut))
    assert res['recovered'] is True
    assert any('recovered' in n for n in res['notes'])
    assert 0.3 * DURATION < res['duration'] < DURATION
    # what was recovered gives the same numbers as the run up to that time
    k = int(round(res['t_end'] / 0.01))
    assert run.t[k] == pytest.approx(res['t_end'])
    expected = np.linalg.norm(run.p[k] - run.p[0]) / run.t[k]
    assert res['average_velocity'] == pytest.approx(expected, rel=1e-9)
    proc = _cli('analyze', str(cut))
    assert proc.returncode == 0, proc.stderr
    assert 'recovered' in proc.stdout


def test_cli_plugin_table_names_this_module():
    from snake_ros.cli import app as cli
    table = {name: (module, adder, runner) for name, module, adder, runner, _ in cli.PLUGINS}
    assert table['analyze'] == ('snake_ros.analysis', 'add_analyze_arguments', 'run_analyze')
    assert table['render'] == ('snake_ros.analysis', 'add_render_arguments', 'run_render')


def test_foxglove_layout_is_consistent():
    path = os.path.join(REPO, 'config',
                        'foxglove_layout.json')
    with open(path, encoding='utf-8') as f:
        layout = json.load(f)
    ids = set(layout['configById'])

    def leaves(node):
        if isinstance(node, str):
            return [node]
        return leaves(node['first']) + leaves(node['second'])

    assert set(leaves(layout['layout'])) == ids
    three_d = [v for k, v in layout['configById'].items() if k.startswith('3D!')]
    assert three_d and three_d[0]['topics']['/link_poses']['visible'] is True
    assert three_d[0]['followTf'] == 'world'
    # display_node's markers (links, head, trail, and the path) in the frame of link_poses,
    # and the path guidance follows (not its input: a rejected path is never shown)
    assert three_d[0]['topics']['/markers']['visible'] is True
    assert three_d[0]['topics']['/guidance/path']['visible'] is True
    assert '/path' not in three_d[0]['topics']
    plots = [v for k, v in layout['configById'].items() if k.startswith('Plot!')]
    values = [p['value'] for plot in plots for p in plot['paths']]
    assert '/joint_states.position[0]' in values
    assert '/joint_references.points[0].positions[0]' in values
    assert any(v.startswith('/monitor/prediction') for v in values)
    assert any(v.startswith('/monitor/average_velocity') for v in values)


@pytest.mark.slow
@pytest.mark.ros
def test_real_recorded_log_of_an_in_process_run(tmp_path, domain_id):
    """A log the monitor recorded during bringup.run_in_process, against run_held and the monitor.

    The monitor's recorder discovers topics on a 1 s wall timer, so the log can start
    later than the monitor's own measurement: each average is compared with the
    lockstep-equivalent run_held over its own window, and with each other when the
    windows coincide.
    """
    bringup = pytest.importorskip('snake_ros.cli.bringup')
    path = str(tmp_path / 'live.mcap')
    summary = bringup.run_in_process(
        duration=4.0, domain_id=domain_id, timeout=120,
        node_params={'monitor_node': {'record': True, 'record_path': path}})
    assert summary['sim']['finished']
    res = analysis.analyze_file(path)
    # the default config's run; the sim integrates at its own tolerances (about 4e-6 apart)
    held = run_held(duration=4.0, dt=0.01)

    def window_average(t0, t1):
        k0, k1 = int(round(t0 / 0.01)), int(round(t1 / 0.01))
        return float(np.linalg.norm(held.p[k1] - held.p[k0]) / (held.t[k1] - held.t[k0]))

    assert res['average_velocity'] == pytest.approx(
        window_average(res['t_start'], res['t_end']), rel=1e-4)
    # the monitor's window ends at its last pose (found by its final CM), lasts 'duration'
    k1 = int(np.argmin(np.linalg.norm(held.p - np.asarray(summary['final_cm']), axis=1)))
    t1_mon = float(held.t[k1])
    t0_mon = t1_mon - summary['duration']
    assert summary['average_velocity'] == pytest.approx(window_average(t0_mon, t1_mon),
                                                        rel=1e-4)
    if abs(res['t_start'] - t0_mon) < 1e-9 and abs(res['t_end'] - t1_mon) < 1e-9:
        assert res['average_velocity'] == pytest.approx(summary['average_velocity'], rel=1e-9)
    assert res['monitor_last']['average_velocity'] > 0.0
    te = res['tracking_error']
    assert te is not None and te['max'] < 0.01
