"""
The main job, ``snake-ros demo``: the paper's robot crawling under the node set.

The four nodes (sim, gait, controller, monitor) run in lockstep in one process
on the default config (the paper's N = 10 robot, viscous friction, alpha 30
deg, omega 70 deg/s, delta 24.1 deg), the monitor records every topic to MCAP,
and the demo then prints measured against predicted velocity, checks the
node set against the offline zero-order-hold run, and draws the analysis
plots from the log. Its "last gait period" is the monitor's summary's, the window
[T - P, T] of :mod:`snake_ros.core.periods`, which ``snake-ros analyze`` finds in
the log too (the demo says so if the two differ); beside (28) it prints the range
where (28) holds for this robot and whether the gait is inside it.
"""

import datetime
import math
import os
import sys

from .args import positive_float
from ..core.averaging import k_delta, optimal_delta
from ..core.config import default_config_path, load_parameters, params_from_mapping
from ..core.periods import gait_period
from ..core.simulate import run_complex, run_held


def add_demo_arguments(parser):
    """Add the arguments of ``snake-ros demo`` to ``parser``."""
    parser.add_argument('--duration', type=positive_float, default=10.0, metavar='S',
                        help="simulated time [s] [default 10, the paper's T]")
    parser.add_argument('--out', default='demo_output', metavar='DIR',
                        help='directory for the MCAP log and the plots [default demo_output]')
    parser.add_argument('--config', default=None,
                        help='params-file YAML [default config/snake_ros.yaml]')
    parser.add_argument('--offline', action='store_true',
                        help='only the offline simulation, without the ROS 2 node set')


def _line(label, value):
    return f'  {label:<44} {value}'


def run_demo(args):
    """
    Run ``snake-ros demo``; return the exit code.

    Parameters
    ----------
    args : argparse.Namespace
        ``duration`` [s], ``out`` (directory), ``config`` (path or None) and
        ``offline`` (bool).

    """
    config = args.config or default_config_path()
    snake, gait, gains, _ = params_from_mapping(load_parameters(config) if config else {})
    print(f'snake_ros demo: N = {snake.n_links} links, {snake.friction} friction, gait alpha '
          f'{math.degrees(gait.alpha):.4g} deg, omega {math.degrees(gait.omega):.4g} deg/s, '
          f'delta {math.degrees(gait.delta):.4g} deg, phi0 {math.degrees(gait.phi0):.4g} deg, '
          f'T = {args.duration:g} s')
    if args.offline:
        return _offline(snake, gait, gains, args.duration)
    # the node set and the plots are imported here: --offline needs neither (rclpy and
    # matplotlib cost 1.1 s of CPU time to import)
    from .bringup import run_in_process
    from ..analysis import analyze_file, load_log, write_plots
    from ..analysis.command import last_period_text

    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
    run_dir = os.path.join(args.out, f'demo-{stamp}')
    k = 1
    while os.path.exists(run_dir):
        run_dir = os.path.join(args.out, f'demo-{stamp}-{k}')
        k += 1
    os.makedirs(run_dir)
    log = os.path.join(run_dir, 'run.mcap')
    print('running sim_node, gait_node, controller_node and monitor_node in lockstep at '
          f'100 Hz (one process), recording to {log} ...', flush=True)
    summary = run_in_process(config, args.duration,
                             node_params={'monitor_node': {'record': True, 'record_path': log}})
    sim = summary.get('sim', {})
    if not sim.get('finished'):
        print('snake-ros: error: the simulation did not finish '
              f'(diverged: {sim.get("diverged")})', file=sys.stderr)
        return 1
    held = run_held(snake, gait, gains, duration=args.duration, dt=0.01)
    n = snake.n_links
    gap = math.hypot(sim['cm'][0] - held.x[-1, n], sim['cm'][1] - held.x[-1, n + 1])
    result = analyze_file(log)
    plots = write_plots(load_log(log), result, run_dir)
    last = summary.get('last_period') or {}
    print('results:')
    print(_line('average velocity (30), monitor (live)', f'{summary["average_velocity"]:.6g} m/s'))
    print(_line('average velocity (30), from the MCAP log',
                f'{result["average_velocity"]:.6g} m/s'))
    print(_line('offline run, same zero-order hold', f'{held.average_velocity():.6g} m/s '
                f'(final CM {gap:.1e} m apart)'))
    if last:
        print('  ' + last_period_text(last))
        logged_last = result.get('last_period') or {}
        if not all(math.isclose(last[k], logged_last.get(k, math.nan), rel_tol=1e-9,
                                abs_tol=1e-12) for k in ('t_start', 't_end', 'v_t')):
            print(f'  (the log gives another last period: {logged_last or "none"})')
    else:
        print(_line('last gait period', f'none: the run is shorter than one period '
                    f'({gait_period(gait.omega):.4g} s)'))
    if summary.get('prediction_valid'):
        print(_line(f'prediction (28), {summary["coefficients_source"]} c1..c4',
                    f'v_t {summary["predicted_v_t"]:.4g} m/s'))
    else:
        print(_line('prediction (28)', 'none (beyond the stability threshold)'))
    rng = summary.get('prediction_range')
    if rng and summary.get('prediction_valid'):
        print(f'  where (28) holds: {rng["text"]}')
    print(_line('real-time factor (lockstep, in-process)', f'{summary["real_time_factor"]:.3g}x'))
    print('wrote: ' + ', '.join([log] + plots))
    print(f'next: snake-ros analyze {log} --plots DIR | snake-ros render {log} -o snake.gif | '
          'snake-ros replay FILE | snake-ros reproduce')
    return 0


def _offline(snake, gait, gains, duration):
    r = run_complex(snake, gait, gains, duration=duration)
    print(_line('average velocity (30), offline continuous law',
                f'{r.average_velocity():.6g} m/s ({r.meta["method"]}, '
                f'{r.wall_time * 1e3:.3g} ms)'))
    kd = k_delta(gait.delta, snake.n_links)
    d_opt, k_max = optimal_delta(snake.n_links)
    print(_line('Proposition 1: vbar ~ beta k_delta', f'beta = alpha^2 omega = {gait.beta:.4g} '
                f'rad^2/s, k_delta = {kd:.4g} (max {k_max:.4g} at {math.degrees(d_opt):.2f} deg)'))
    return 0
