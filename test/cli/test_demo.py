"""The README's main job, ``snake-ros demo``: node set, recording, analysis, plots."""

import glob
import json
import os
import re
import subprocess
import sys

import pytest
from repo_paths import REPO


@pytest.mark.slow
@pytest.mark.ros
def test_demo_runs_the_node_set_and_the_log_matches_the_live_monitor(tmp_path, ros_env):
    """
    The live (30), the log's (30) and the offline ZOH run agree; log and plots written.

    The gait runs at 200 deg/s (P = 1.8 s) so that 3 s hold a whole period: the demo's
    last gait period (the live monitor's) is the one ``analyze`` finds in the log, and
    beside (28) the demo says where (28) holds and that 30 deg is beyond it.
    """
    exe = os.path.join(os.path.dirname(sys.executable), 'snake-ros')
    with open(os.path.join(REPO, 'config', 'snake_ros.yaml'), encoding='utf-8') as f:
        text = f.read()
    text, count = re.subn(r'(?m)^(\s+frequency:).*$', r'\1 3.490658503988659', text)
    assert count == 1
    config = tmp_path / 'fast.yaml'
    config.write_text(text, encoding='utf-8')
    proc = subprocess.run([exe, 'demo', '--duration', '3', '--out', str(tmp_path / 'out'),
                           '--config', str(config)],
                          env=ros_env, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout

    def value(label):
        m = re.search(re.escape(label) + r'\s+([0-9.eE+-]+) m/s', out)
        assert m, (label, out)
        return float(m.group(1))

    live = value('average velocity (30), monitor (live)')
    logged = value('average velocity (30), from the MCAP log')
    offline = value('offline run, same zero-order hold')
    assert logged == pytest.approx(live, rel=1e-6)
    assert offline == pytest.approx(live, rel=1e-6)
    assert 'fitted c1..c4' in out
    run_dir, = glob.glob(str(tmp_path / 'out' / 'demo-*'))
    for name in ('run.mcap', 'path.png', 'velocity.png', 'joints.png'):
        path = os.path.join(run_dir, name)
        assert os.path.getsize(path) > 1000, name
    with open(os.path.join(run_dir, 'path.png'), 'rb') as f:
        assert f.read(8) == b'\x89PNG\r\n\x1a\n'
    assert 'Traceback' not in proc.stderr
    # the analysis of the log predicts with the coefficients the live monitor used
    predicted = float(re.search(r'fitted c1\.\.c4\s+v_t ([0-9.eE+-]+) m/s', out).group(1))
    ana = subprocess.run([exe, 'analyze', os.path.join(run_dir, 'run.mcap'), '--json'],
                         env=ros_env, capture_output=True, text=True, timeout=120)
    assert ana.returncode == 0, ana.stderr
    pred = json.loads(ana.stdout)['prediction']
    assert 'fitted to the complex model' in pred['coefficients_source']
    assert pred['v_t'] == pytest.approx(predicted, rel=1e-3)
    # one last gait period: the demo's (the monitor's summary) is analyze's of the log
    m = re.search(r'last gait period, t = ([0-9.]+) \.\. ([0-9.]+) s: v_t ([0-9.eE+-]+) m/s',
                  out)
    assert m, out
    last = json.loads(ana.stdout)['last_period']
    assert float(m.group(1)) == pytest.approx(last['t_start'], abs=1e-3) == pytest.approx(1.2)
    assert float(m.group(2)) == pytest.approx(last['t_end']) == pytest.approx(3.0)
    assert float(m.group(3)) == pytest.approx(last['v_t'], rel=1e-5)
    assert 'the log gives another last period' not in out
    assert 'where (28) holds: (28) holds within 10 % up to alpha \u2248 ' in out
    assert 'this gait (alpha = 30 deg) is beyond it, so a gap to the measured speed is ' \
        'expected' in out


def test_demo_rejects_bad_duration(capsys):
    """A non-positive duration is a usage error (exit 2, one line)."""
    from snake_ros.cli import main
    assert main(['demo', '--duration', '-1', '--offline']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'duration' in err[0]
