"""
``snake-ros simulate --path``: the guided closed loop offline, as the node set runs it.

The run is :func:`snake_ros.core.guided_run.run_guided`: the same LOS guidance,
heading controller and gait as guidance_node and gait_node, sampled at the
node set's control rate. Parameters come from the config file the bringup uses
(``--config``, default ``config/snake_ros.yaml``: the robot, the gait,
``control_rate``, ``k_theta``, ``max_offset``, ``lookahead_distance``,
``acceptance_radius``) and the flags, so that with the same config the CM
trajectory is the lockstep run's (docs/guidance.md). Exact-sign Coulomb
friction takes the stick-slip method by default (``--method auto``), which
uses law (12) in continuous time: its numbers are not the node set's then.
"""

import math
import os

from ..core.config import default_config_path, load_parameters

SETTLE_THRESHOLD = 0.05  # [m]: |e| band of the settling time (a third of a link length)


class GuidedCliError(ValueError):
    """A bad ``--path`` or guidance argument (exit status 2)."""


def add_path_arguments(parser):
    """Add the ``--path`` group of ``snake-ros simulate`` to ``parser``."""
    g = parser.add_argument_group('path following (--path; docs/guidance.md)')
    g.add_argument('--path', metavar='"X1,Y1 X2,Y2 ..."|FILE.yaml',
                   help='follow this path with LOS guidance (metres, in the frame of the CM, '
                        'which starts at the origin heading +x) for --duration; the config '
                        'defaults to config/snake_ros.yaml, as for bringup')
    g.add_argument('--lookahead-distance', type=float, metavar='M',
                   help='LOS look-ahead distance Delta [m] [config, else 0.7]')
    g.add_argument('--acceptance-radius', type=float, metavar='M',
                   help='segment switching radius [m] [config, else 0.35]')
    g.add_argument('--settle-threshold', type=float, default=SETTLE_THRESHOLD, metavar='M',
                   help=f'|e| band of the settling time [m] [{SETTLE_THRESHOLD:g}]')


def guided_settings(args):
    """
    Return (path, GuidanceParams, k_theta, max_offset, dt, config) of a ``--path`` run.

    Raises
    ------
    GuidedCliError
        For a bad path or guidance value.

    """
    from ..core.guidance import GuidanceParams, path_from_argument, PathError
    from ..nodes.parameters import SPECS

    config = args.config or default_config_path()
    values = load_parameters(config) if config else {}
    try:
        path = path_from_argument(args.path)
    except PathError as exc:
        raise GuidedCliError(f'--path: {exc}') from None

    def pick(name, flag=None):
        value = getattr(args, flag, None) if flag else None
        value = values.get(name, SPECS[name].default) if value is None else value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise GuidedCliError(f'{name} must be a number, got {value!r}')
        return float(value)

    try:
        params = GuidanceParams(pick('lookahead_distance', 'lookahead_distance'),
                                pick('acceptance_radius', 'acceptance_radius'))
    except ValueError as exc:
        raise GuidedCliError(str(exc)) from None
    k_theta, max_offset, rate = pick('k_theta'), pick('max_offset'), pick('control_rate')
    threshold = args.settle_threshold
    if not (k_theta >= 0 and max_offset >= 0 and rate > 0 and math.isfinite(rate)):
        raise GuidedCliError(f'k_theta {k_theta:g}, max_offset {max_offset:g} must be >= 0 '
                             f'and control_rate {rate:g} > 0')
    if not (math.isfinite(threshold) and threshold > 0):
        raise GuidedCliError(f'--settle-threshold must be > 0, got {threshold!r}')
    return path, params, k_theta, max_offset, 1.0 / rate, config


def run_guided_simulate(args, build_parameters):
    """
    Run ``simulate --path``; return the report (dict, SI and radians) and the GuidedRun.

    ``build_parameters(args, model)`` is the CLI's (robot and gait from the
    config and the flags).
    """
    from ..core.guidance import path_to_text, settling
    from ..core.guided_run import run_guided

    if args.model != 'complex':
        raise GuidedCliError("--path runs the complex model (the node set's)")
    path, params, k_theta, max_offset, dt, config = guided_settings(args)
    if args.config is None and config:
        args.config = config
    snake, gait, gains, _, source = build_parameters(args, 'complex')
    method = {'auto': 'auto', 'adaptive': 'held', 'stick-slip': 'stick-slip'}[args.method]
    try:
        run = run_guided(path, snake, gait, gains, params, k_theta=k_theta,
                         max_offset=max_offset, duration=args.duration, dt=dt, method=method,
                         step=min(args.step, dt))
    except ValueError as exc:
        raise GuidedCliError(str(exc)) from None
    metrics = settling(run.t, run.cross_track_error, args.settle_threshold)
    p = run.p
    report = dict(
        model='complex', path=path_to_text(path), path_length=path.length,
        config=os.fspath(config) if config else None,
        guidance=dict(lookahead_distance=params.lookahead_distance,
                      acceptance_radius=params.acceptance_radius, k_theta=k_theta,
                      max_offset=max_offset, dt=dt),
        gait=dict(alpha=gait.alpha, omega=gait.omega, delta=gait.delta, delta_source=source),
        friction=snake.friction, n_links=snake.n_links, duration=float(run.t[-1]),
        solver=dict(run.meta, gait=None),
        final_cm=[float(v) for v in p[-1]],
        final_cross_track_error=float(run.cross_track_error[-1]),
        final_segment=int(run.segment[-1]), segments=path.n_segments,
        done=bool(run.done[-1]),
        done_at=float(run.t[run.done.argmax()]) if run.done.any() else None,
        max_path_distance_after_settling=None,
        settling=metrics, wall_time_s=run.wall_time,
        units=dict(length='m', time='s', angle='rad'))
    del report['solver']['gait']
    if metrics['settling_time'] is not None:
        after = run.t >= metrics['settling_time']
        report['max_path_distance_after_settling'] = float(path.distance(p[after]).max())
    return report, run


def summary_text(report):
    """Describe a guided run in a few lines, with units."""
    g, s = report['guidance'], report['settling']
    lines = [f'path {report["path"]} ({report["path_length"]:.4g} m, {report["segments"]} '
             f'segment(s)); {report["friction"]} friction, N = {report["n_links"]}, '
             f'T = {report["duration"]:g} s, {report["solver"]["method"]} at dt = {g["dt"]:g} s',
             f'guidance: Delta = {g["lookahead_distance"]:g} m, R = {g["acceptance_radius"]:g} '
             f'm; heading k_theta = {g["k_theta"]:g}, max_offset = '
             f'{math.degrees(g["max_offset"]):.4g} deg',
             f'final CM ({report["final_cm"][0]:.4f}, {report["final_cm"][1]:.4f}) m, segment '
             f'{report["final_segment"]}, e = {report["final_cross_track_error"]:+.4f} m, '
             + (f'done at t = {report["done_at"]:.4g} s' if report['done'] else 'not done')]
    if s['settling_time'] is None:
        lines.append(f'not settled: |e| is not below {s["threshold"]:g} m at the end')
    else:
        lines.append(f'settled (|e| < {s["threshold"]:g} m from then on) at t = '
                     f'{s["settling_time"]:.4g} s; after it RMS {s["rms"]:.3g} m, peak '
                     f'{s["peak"]:.3g} m (second half {s["late_peak"]:.3g} m)')
    lines.append(f'{report["wall_time_s"]:.3g} s wall')
    return '\n'.join(lines)


def run_path_simulate(args, build_parameters):
    """``snake-ros simulate --path``: print the summary (or JSON), optional figure; exit 0."""
    import json
    import sys

    from ..analysis.plotting import plot_guidance

    report, run = run_guided_simulate(args, build_parameters)
    if args.plot:
        title = (f'{report["friction"]} friction, Delta = '
                 f'{report["guidance"]["lookahead_distance"]:g} m, R = '
                 f'{report["guidance"]["acceptance_radius"]:g} m')
        try:
            plot_guidance(run.path, args.plot, run.t, run.cross_track_error, run.p,
                          threshold=args.settle_threshold, metrics=report['settling'],
                          segments=run.segment, title=title)
        except OSError as exc:
            raise GuidedCliError(f'cannot write the plot {args.plot!r}: '
                                 f'{exc.strerror or exc}') from None
        report['plot'] = args.plot
    if args.json:
        sys.stdout.write(json.dumps(report, indent=2, allow_nan=False) + '\n')
    else:
        sys.stdout.write(summary_text(report) + '\n')
        if args.plot:
            sys.stdout.write(f'plot written to {args.plot}\n')
    return 0
