"""``snake-ros simulate --path``, ``bringup --path`` errors, ``analyze`` of a guided log."""

import json
import os

import numpy as np
import pytest
from snake_ros.cli import main
from snake_ros.cli.bringup import BringupError, with_path
from snake_ros.core.config import default_config_path, load_parameters, params_from_mapping
from snake_ros.core.guidance import GuidanceParams, parse_waypoints
from snake_ros.core.guided_run import run_guided


def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_simulate_path_is_the_offline_guided_run_with_the_bringup_config(capsys, tmp_path):
    png = tmp_path / 'g.png'
    code, out, err = run_cli(capsys, 'simulate', '--path', '0,0.5 30,0.5', '--duration', '2',
                             '--json', '--plot', str(png))
    assert code == 0, err
    report = json.loads(out)
    values = load_parameters(default_config_path())
    snake, gait, gains, _ = params_from_mapping(values)
    ref = run_guided(parse_waypoints('0,0.5 30,0.5'), snake, gait, gains,
                     GuidanceParams(values['lookahead_distance'], values['acceptance_radius']),
                     k_theta=values['k_theta'], max_offset=values['max_offset'], duration=2.0,
                     dt=1.0 / values['control_rate'])
    np.testing.assert_array_equal(report['final_cm'], ref.p[-1])
    assert report['final_cross_track_error'] == ref.cross_track_error[-1]
    assert report['path'] == '0.0,0.5 30.0,0.5' and report['segments'] == 1
    assert report['settling']['threshold'] == 0.05
    assert report['settling']['settling_time'] is None  # 2 s: still converging
    assert report['solver']['method'] == 'held' and png.stat().st_size > 1000


def test_simulate_path_text_summary(capsys, tmp_path):
    f = tmp_path / 'path.yaml'
    f.write_text('waypoints: [[0, 0.1], [3, 0.1]]\n')
    code, out, err = run_cli(capsys, 'simulate', '--path', str(f), '--duration', '1',
                             '--friction', 'coulomb', '--lookahead-distance', '1.0')
    assert code == 0, err
    assert 'Delta = 1 m' in out and 'stick-slip' in out and 'coulomb friction' in out


@pytest.mark.parametrize('argv,message', [
    (['--path', '0,0'], 'at least 2 points'),
    (['--path', '0,0 0,0'], 'zero length'),
    (['--path', '0,0 1,nan'], 'not finite'),
    (['--path', 'nofile.yaml'], 'cannot read path file'),
    (['--path', '0,0 1,0', '--lookahead-distance', '0'], 'lookahead_distance'),
    (['--path', '0,0 1,0', '--settle-threshold', '-1'], 'settle-threshold'),
    (['--path', '0,0 1,0', '--model', 'simplified'], 'complex model'),
])
def test_simulate_path_errors_exit_2(capsys, argv, message):
    code, out, err = run_cli(capsys, 'simulate', '--duration', '0.1', *argv)
    assert code == 2 and out == ''
    assert len(err.strip().splitlines()) == 1 and message in err


def test_bringup_path_errors_exit_2(capsys):
    code, _, err = run_cli(capsys, 'bringup', '--in-process', '--path', '1,1 1,1')
    assert code == 2 and err.startswith('bringup: --path: ') and 'zero length' in err


def test_with_path_needs_cm_pose_every_period():
    path = parse_waypoints('0,0 1,0')
    with pytest.raises(BringupError, match='output_rate'):
        with_path(dict(sim_node=dict(output_rate=10.0)), path)
    params = with_path(dict(sim_node=dict(output_rate=100.0)), path)
    assert params['gait_node'] == dict(heading_mode='heading', heading_sync=True)
    assert params['guidance_node'] == dict(waypoints='0.0,0.0 1.0,0.0')


def test_analyze_reports_the_cross_track_error_of_a_guided_log(capsys, tmp_path):
    from snake_ros.cli.bringup import run_in_process

    log = tmp_path / 'guided.mcap'
    six = dict(n_links=6)
    params = with_path(dict(sim_node=six, gait_node=six, controller_node=six,
                            monitor_node=dict(six, record=True, record_path=str(log)),
                            guidance_node=dict(status_period=0.05)),
                       parse_waypoints('0,0.2 0.02,0.2 3,0.2'))
    # the single-threaded executor: the EventsExecutor's faulthandler needs a real stderr
    summary = run_in_process(duration=3.0, node_params=params, timeout=300, executor='single')
    assert summary['sim']['finished'] and summary['guidance']['segment'] == 1
    code, out, err = run_cli(capsys, 'analyze', str(log), '--json', '--plots',
                             str(tmp_path / 'plots'), '--settle-threshold', '0.5')
    assert code == 0, err
    g = json.loads(out)['guidance']
    assert g['samples'] >= 3.0 / 0.05 - 1 and g['t_end'] == pytest.approx(3.0)
    assert g['final_cross_track_error'] == pytest.approx(
        summary['guidance']['cross_track_error'], abs=1e-12)
    assert g['final_segment'] == 1 and g['waypoints'] == '0.0,0.2 0.02,0.2 3.0,0.2'
    # |e| < 0.5 m all along (0.2 m at the start): settled at the first sample
    assert g['settling']['settling_time'] == pytest.approx(g['t_start'])
    assert g['settling']['peak'] == pytest.approx(g['max_abs_cross_track_error'])
    assert os.path.getsize(tmp_path / 'plots' / 'cross_track.png') > 1000
    code, out, _ = run_cli(capsys, 'analyze', str(log), '--settle-threshold', '0.5')
    assert code == 0 and 'guidance:' in out and 'settled (|e| < 0.5 m' in out
    code, out, _ = run_cli(capsys, 'analyze', str(log))  # 5 cm: not within 3 s
    assert code == 0 and 'not settled: |e| is not below 0.05 m' in out
