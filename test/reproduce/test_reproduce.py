"""Tests of ``snake-ros reproduce`` (snake_ros/reproduce/)."""

import csv
import io
import math
import os
import re
import struct
import subprocess
import sys

from geometry_helpers import dense_cycle
import numpy as np
import pytest

from snake_ros import reproduce
from snake_ros.cli import main as cli_main
from snake_ros.reproduce import figures, report, runner, statistics

PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'
FIGURES = ('fig6', 'fig7', 'fig8', 'fig9', 'fig10')


def _png_size(path):
    with open(path, 'rb') as f:
        head = f.read(24)
    assert head[:8] == PNG_SIGNATURE, f'{path} is not a PNG'
    assert head[12:16] == b'IHDR'
    return struct.unpack('>II', head[16:24])


def _read_csv(path):
    with open(path, newline='') as f:
        reader = csv.DictReader(f)
        rows = list(reader)
        return reader.fieldnames, rows


@pytest.fixture(scope='module')
def quick_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp('reproduction')
    status = cli_main(['reproduce', '--quick', '--out', str(out), '--no-progress'])
    assert status == 0
    return out


def test_quick_writes_every_file(quick_dir):
    for name in FIGURES:
        path = os.path.join(quick_dir, f'{name}.png')
        width, height = _png_size(path)
        assert width >= 600 and height >= 600, (name, width, height)
    import matplotlib.image
    img = matplotlib.image.imread(os.path.join(quick_dir, 'fig7.png'))
    assert img.ndim == 3 and img.shape[0] >= 600
    assert os.path.getsize(os.path.join(quick_dir, 'report.md')) > 1000


def test_quick_runs_csv(quick_dir):
    fields, rows = _read_csv(os.path.join(quick_dir, 'runs.csv'))
    assert tuple(fields) == reproduce.CSV_COLUMNS
    plan = reproduce.Plan(quick=True)
    tasks = reproduce.build_tasks(plan)
    assert len(rows) == len(tasks)
    report = open(os.path.join(quick_dir, 'report.md')).read()
    assert f'- {len(rows)} runs on ' in report
    for row in rows:
        assert row['status'] == '0'
        v = float(row['average_velocity_m_s'])
        assert math.isfinite(v) and v >= 0.0
        assert float(row['wall_time_s']) >= 0.0
        if row['model'] == 'complex':
            assert row['friction'] in ('viscous', 'coulomb')
            assert math.isclose(math.degrees(float(row['alpha_rad'])), float(row['alpha_deg']))
            assert math.isclose(math.degrees(float(row['omega_rad_s'])),
                                float(row['omega_deg_s']))
            if row['friction'] == 'viscous':
                assert row['method'] == 'adaptive' and row['rtol']
            else:
                assert row['method'] == 'stick-slip' and float(row['step_s']) > 0
        else:
            assert row['cycle_v_t_m_s'] and row['pred_v_t_m_s']
    figs = {f for row in rows for f in row['figures'].split(';')}
    assert {'fig7', 'fig8', 'fig9', 'fig10', 'convergence', 'simplified'} <= figs


def _table_rows(report, heading):
    section = report.split(heading, 1)[1].split('\n## ', 1)[0]
    return [[c.strip() for c in line.strip('|').split('|')]
            for line in section.splitlines() if line.startswith('| ') and '---' not in line]


def test_quick_report_verdicts(quick_dir):
    report = open(os.path.join(quick_dir, 'report.md')).read()
    # Fig. 10: viscous N = 5, 10 peak within one grid step of the k_delta maximiser
    rows = _table_rows(report, '## Fig. 10')
    verdicts = {(r[0], r[1], r[2]): r[-1] for r in rows[1:]}
    for n in ('5', '10'):
        for alpha in ('30', '5'):
            assert verdicts[('viscous', n, alpha)] == 'within one grid step'
    # Fig. 8: vbar increases with omega at low omega
    rows = _table_rows(report, '## Fig. 8')
    assert len(rows) == 1 + 4
    for r in rows[1:]:
        assert r[-1] == 'yes', r
    # viscous, low end of the omega sweep: exponent near 1
    for r in rows[1:]:
        if r[0] == 'viscous':
            assert abs(float(r[2]) - 1.0) < 0.25, r
    # the paper's quoted maximisers against ours
    assert re.search(r'\| 5 \| 50\.4 \| 50\.60 \|', report)
    assert re.search(r'\| 20 \| 11\.5 \| 11\.74 \|', report)
    # Fig. 9 verdict is stated, simplified model against (28), convergence
    assert 'widen' in report.split('## Fig. 9', 1)[1]
    sim = _table_rows(report, '## Simplified model')
    assert any(float(r[3]) != 0.0 for r in sim[1:])  # a nonzero phi0 case
    for r in sim[1:]:
        assert float(r[-1].rstrip(' %')) < 2.0
    assert '## Solver settings and convergence' in report


# ---------------------------------------------------------------- self-intersecting gaits

LINK = 0.14  # SnakeParams' default link length [m]
WIDTH = 0.051  # the default body width [m] (CMU SEA Snake)
PHASES = 3600


def _dense(n, alpha, delta):
    """Least non-adjacent link distance on a dense psi grid and how far above the true one.

    A point of link j moves at most L alpha (j - i)(j - i + 1) / 2 per radian of psi in
    the frame of link i (joints i .. j - 1, |dphi / dpsi| <= alpha), so the grid value is
    at most that times half the grid spacing above the minimum over the cycle.
    """
    slack = LINK * abs(alpha) * (n - 1) * n / 2.0 * math.pi / PHASES
    return dense_cycle(n, alpha, delta, L=LINK, phases=PHASES), slack


def _check_flags(crosses, collides, dense, slack):
    if crosses:
        assert dense < 1e-12
    else:
        assert dense > 1e-12
    if collides:
        assert dense < WIDTH + slack
    else:
        assert dense >= WIDTH - 1e-6


def _section(report_md, heading):
    return report_md.split(heading, 1)[1].split('\n## ', 1)[0]


def test_quick_self_intersecting(quick_dir):
    """Issue 18: runs.csv marks the self-crossing gaits, and the report lists them.

    Crossing is checked here on a dense psi grid with the closest points of the links.
    """
    _, rows = _read_csv(os.path.join(quick_dir, 'runs.csv'))
    seen = {}
    for row in rows:
        if row['model'] != 'complex':
            assert row['self_intersecting'] == '' and row['self_colliding'] == ''
            continue
        assert row['self_intersecting'] in ('0', '1') and row['self_colliding'] in ('0', '1')
        assert float(row['phi0_rad']) == 0.0
        n, alpha, delta = int(row['n_links']), float(row['alpha_rad']), float(row['delta_rad'])
        # one gait, whatever the last bit of its angles (delta* on the Fig. 10 grid)
        key = (n, round(math.degrees(alpha), 6), round(math.degrees(delta), 6))
        if key not in seen:
            seen[key] = _dense(n, alpha, delta)
        _check_flags(row['self_intersecting'] == '1', row['self_colliding'] == '1', *seen[key])
    crossing = {k for k, (d, _) in seen.items() if d < 1e-12}
    # the quick sweep reaches 60 deg for N = 10, which crosses (issue 18)
    assert (10, 60.0, round(math.degrees(reproduce.Plan().dstar[10]), 6)) in crossing
    report_md = open(os.path.join(quick_dir, 'report.md')).read()
    table = _table_rows(report_md, '## Self-intersecting gaits')
    assert table[0][:3] == ['N', 'alpha [deg]', 'delta [deg]']
    listed = {(int(r[0]), float(r[1]), float(r[2])) for r in table[1:]}
    assert listed == {(n, a, round(d, 2)) for n, a, d in crossing}
    gaits = len(seen)
    assert f'{len(crossing)} of the {gaits} gaits swept' in _section(
        report_md, '## Self-intersecting gaits')
    assert f'crossing itself): {len(crossing)} of {gaits} ' in _section(
        report_md, '## Verdicts in short')


def _fake_results(tasks):
    """Results of the runs without running them: the verdicts, vbar rising with alpha."""
    return [dict(run_id=t['run_id'], average_velocity=1e-3 * (1.0 + t['alpha']),
                 final_heading=0.0, path_velocity=0.1, wall_time_s=0.0,
                 **runner.self_collision(t)) for t in tasks]


def test_self_collision_in_report_and_figure():
    """N = 10, the full alpha grid: 60 deg crosses, 50 deg only comes within the width.

    The verdicts are checked against the dense grid; then the report's table and the
    hollow markers of Fig. 7 must hold exactly the crossing amplitudes.
    """
    plan = reproduce.Plan(links=(10,), frictions=('viscous',), only=('fig7',))
    tasks = reproduce.build_tasks(plan)
    results = _fake_results(tasks)
    crossing, near = [], []
    for t, r in zip(tasks, results):
        dense, slack = _dense(t['n_links'], t['alpha'], t['delta'])
        _check_flags(r['self_intersecting'], r['self_colliding'], dense, slack)
        if dense < 1e-12:
            crossing.append(math.degrees(t['alpha']))
        elif dense < WIDTH:
            near.append(math.degrees(t['alpha']))
    assert crossing == [pytest.approx(60.0)] and near == [pytest.approx(50.0)]
    an = statistics.analyse(plan, tasks, results)
    text = report.report_text(plan, an, len(tasks), 'in-process', 1.0, 1.0, 1.0)
    table = _table_rows(text, '## Self-intersecting gaits')
    assert [(r[0], float(r[1]), r[3], r[4], r[5]) for r in table[1:]] == [
        ('10', pytest.approx(crossing[0]), '1', 'fig7', 'viscous')]
    section = _section(text, '## Self-intersecting gaits')
    assert re.search(r'1 more, N = 10 at alpha 50 deg, delta 24\.07 deg \(fig7\)', section)
    fig = figures.plot_sweep(io.BytesIO(), plan, tasks, results, 'fig7')
    (ax,) = fig.axes
    hollow = [ln for ln in ax.lines if ln.get_markerfacecolor() == 'white']
    assert len(hollow) == 1
    assert list(hollow[0].get_xdata()) == pytest.approx(crossing)
    assert ax.get_legend() is not None and figures.HOLLOW_LABEL in [
        t.get_text() for t in ax.get_legend().get_texts()]
    # without the marks nothing is hollow, and the report says none crosses
    for r in results:
        r.update(self_intersecting=False, self_colliding=False)
    fig = figures.plot_sweep(io.BytesIO(), plan, tasks, results, 'fig7')
    assert not [ln for ln in fig.axes[0].lines if ln.get_markerfacecolor() == 'white']
    an = statistics.analyse(plan, tasks, results)
    text = report.report_text(plan, an, len(tasks), 'in-process', 1.0, 1.0, 1.0)
    assert f'0 of the {len(tasks)} gaits swept' in text
    assert not _table_rows(text, '## Self-intersecting gaits')


def test_bad_values_exit_2(capsys, tmp_path):
    for argv in (['--links', '2'], ['--links', '5,x'], ['--friction', 'dry'],
                 ['--jobs', '0'], ['--step', '-1']):
        status = cli_main(['reproduce', '--out', str(tmp_path / 'x')] + argv)
        err = capsys.readouterr().err
        assert status == 2, argv
        assert err.count('\n') == 1 and err.startswith('snake-ros: error:'), err
    assert not (tmp_path / 'x').exists()


def test_python_m_entry_point(tmp_path):
    proc = subprocess.run([sys.executable, '-m', 'snake_ros.reproduce', '--friction',
                           'viscous,dry', '--out', str(tmp_path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().count('\n') == 0 and 'dry' in proc.stderr


def test_analysis_helpers():
    x = np.array([1.0, 2.0, 4.0, 8.0, 16.0])
    v = 0.5 * x ** 2
    v[-1] *= 0.5
    assert reproduce.loglog_slope(x[:3], v[:3]) == pytest.approx(2.0)
    assert reproduce.exponent_range(x, v, 2.0) == (1.0, 8.0)
    a, dep = reproduce.linear_departure(x, 3.0 * x * np.array([1, 1, 1, 1.05, 1.3]))
    assert a == pytest.approx(3.0) and dep == 16.0
    d = np.linspace(0, 100, 11)
    best, refined = reproduce.peak_delta(d, -(d - 43.0) ** 2)
    assert best == 40.0 and refined == pytest.approx(43.0)
    w = np.array([10.0, 20, 30, 40, 50])
    assert reproduce.first_maximum(w, np.array([1.0, 2, 3, 2.5, 3.5]))[0] == 30.0
    assert reproduce.first_maximum(w, w) is None


def _values(path):
    _, rows = _read_csv(path)
    skip = {'wall_time_s'}
    return [{k: v for k, v in r.items() if k not in skip} for r in rows]


@pytest.mark.slow
def test_dask_executor_matches_process_pool(tmp_path):
    distributed = pytest.importorskip('distributed')
    argv = ['--only', 'fig8', '--quick', '--links', '5', '--friction', 'viscous,coulomb',
            '--no-progress']
    pool_dir = tmp_path / 'pool'
    assert cli_main(['reproduce', '--out', str(pool_dir), '--jobs', '2'] + argv) == 0
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=':0') as cluster:
        dask_dir = tmp_path / 'dask'
        assert cli_main(['reproduce', '--out', str(dask_dir), '--dask',
                         cluster.scheduler_address] + argv) == 0
    pool, dask = _values(pool_dir / 'runs.csv'), _values(dask_dir / 'runs.csv')
    assert len(pool) == 2 * len(reproduce.Plan(quick=True).omega_grid_deg())
    assert pool == dask
    assert _png_size(dask_dir / 'fig8.png')[0] >= 600
    assert 'the dask scheduler' in (dask_dir / 'report.md').read_text()
