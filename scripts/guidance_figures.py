"""
The figures and numbers of docs/guidance.md: LOS path following of the paper's robot.

Offline guided runs (snake_ros.core.guided_run.run_guided, the node set's sampled
loop; exact-sign Coulomb friction by the stick-slip method) of the paper's N = 10
robot with config/snake_ros.yaml's gait and heading controller, from rest at
the origin heading +x:

* the line 0,0.5 30,0.5 and the 90 deg corner 0,0.5 5,0.5 5,10, viscous and
  Coulomb: e(t) figures in docs/images/ and the settling time and residual
  oscillation (|e| < 5 cm from then on; RMS and, over the second half of that
  window, the peak |e|), the corner's largest distance to the path between the
  switch and the end;
* the look-ahead distance Delta swept on the line, and the acceptance radius on
  the corner.

Run: python scripts/guidance_figures.py [OUT_DIR] (default docs/images); a few minutes.
"""

import os
import sys

import numpy as np

from snake_ros.analysis.plotting import plot_guidance
from snake_ros.core.config import default_config_path, load_parameters, params_from_mapping
from snake_ros.core.guidance import GuidanceParams, parse_waypoints, settling
from snake_ros.core.guided_run import run_guided

THRESHOLD = 0.05
LINE, CORNER = '0,0.5 30,0.5', '0,0.5 5,0.5 5,10'


def config():
    values = load_parameters(default_config_path())
    _, gait, gains, _ = params_from_mapping(values)
    return gait, gains, values['k_theta'], values['max_offset'], 1.0 / values['control_rate']


def guided(friction, path, duration, delta=0.7, radius=0.35):
    from snake_ros.core.params import SnakeParams
    gait, gains, k_theta, max_offset, dt = config()
    return run_guided(parse_waypoints(path), SnakeParams(friction=friction), gait, gains,
                      GuidanceParams(delta, radius), k_theta=k_theta, max_offset=max_offset,
                      duration=duration, dt=dt, method='auto')


def row(run, label):
    """A table row: settling, residual oscillation, corner deviation, speed, done."""
    m = settling(run.t, run.cross_track_error, THRESHOLD)
    speed = float(np.linalg.norm(run.p[-1] - run.p[0]) / run.t[-1])
    corner = 'n/a'
    if run.path.n_segments > 1 and (run.segment > 0).any():
        start = int(np.argmax(run.segment > 0))
        stop = int(np.argmax(run.done)) if run.done.any() else len(run.t)
        corner = f'{100 * float(run.path.distance(run.p[start:stop]).max()):.1f}'
    cells = [label, f'{m["settling_time"]:.1f}' if m['settling_time'] is not None else 'n/a',
             f'{100 * m["rms"]:.1f}' if m['rms'] is not None else 'n/a',
             f'{100 * m["late_peak"]:.1f}' if m['late_peak'] is not None else 'n/a',
             corner, f'{speed:.3f}',
             f'{run.t[np.argmax(run.done)]:.1f}' if run.done.any() else 'no']
    return '| ' + ' | '.join(cells) + ' |'


HEAD = ('| run | settling time [s] | RMS after [cm] | late peak [cm] | '
        'corner: max distance to the path [cm] | mean speed [m/s] | done at [s] |\n'
        '|---|---|---|---|---|---|---|')


def main(out):
    os.makedirs(out, exist_ok=True)
    print(HEAD)
    for friction, t_line, t_corner in (('viscous', 90.0, 150.0), ('coulomb', 60.0, 90.0)):
        for path, duration, name in ((LINE, t_line, 'line'), (CORNER, t_corner, 'corner')):
            run = guided(friction, path, duration)
            m = settling(run.t, run.cross_track_error, THRESHOLD)
            plot_guidance(run.path, os.path.join(out, f'guidance_{name}_{friction}.png'), run.t,
                          run.cross_track_error, run.p, threshold=THRESHOLD, metrics=m,
                          segments=run.segment,
                          title=f'{friction} friction, path {path}, Delta = 0.7 m, R = 0.35 m')
            print(row(run, f'{name}, {friction}'))
    print()
    print(HEAD.replace('| run |', '| Delta [m] |'))
    for friction in ('viscous', 'coulomb'):
        for delta in (0.35, 0.7, 1.4, 2.8):
            print(row(guided(friction, LINE, 90.0, delta=delta), f'{delta:g} ({friction})'))
    print()
    print(HEAD.replace('| run |', '| R [m] |'))
    for friction, duration in (('viscous', 150.0), ('coulomb', 90.0)):
        for radius in (0.0, 0.35, 0.7, 1.4):
            print(row(guided(friction, CORNER, duration, radius=radius),
                      f'{radius:g} ({friction})'))


if __name__ == '__main__':
    main(sys.argv[1] if len(sys.argv) > 1 else os.path.join(
        os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'docs', 'images'))
    sys.stdout.flush()
