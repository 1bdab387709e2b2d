"""
``snake-ros analyze FILE``: the measurements of a recorded run as text or JSON, and plots.

The summary is that of :func:`snake_ros.analysis.metrics.analyze_file`;
``--plots DIR`` writes PNGs: the CM path with body snapshots, the velocities
against time with the prediction, and the joints against their references.
Bad input gives one line on stderr and exit status 2.
"""

import argparse
import json
import math
import sys

import numpy as np

from .logs import AnalysisError, load_log
from .metrics import analyze_data
from ..cli.args import positive_float, print_error
from ..recording.errors import BagError


def _finite(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a number: {text!r}') from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'must be finite, got {text!r}')
    return value


def add_analyze_arguments(parser):
    """Arguments of ``snake-ros analyze``."""
    parser.add_argument('file', metavar='FILE', help='recorded log (.mcap, rosbag2 layout)')
    parser.add_argument('--json', action='store_true', help='print the result as JSON')
    parser.add_argument('--plots', metavar='DIR',
                        help='write path.png, velocity.png and joints.png into DIR')
    parser.add_argument('--namespace', metavar='NS',
                        help='the robot namespace (e.g. /snake1) when several are recorded')
    parser.add_argument('--settle-threshold', type=positive_float, default=0.05, metavar='M',
                        help='with guidance topics: |e| band of the settling time [m] [0.05]')
    parser.add_argument('--after', type=_finite, metavar='S',
                        help='start [s, sim time] of the per-period averages and the tracking '
                             'error [default: first stamp + settling time of law (12), 2 s '
                             'with kp = 20, kd = 5, at most half the log]')


def _fmt(x, spec='.6g'):
    return 'n/a' if x is None else format(x, spec)


def last_period_text(last):
    """
    One line of the last gait period's averages (the demo's and analyze's wording).

    Parameters
    ----------
    last : dict
        ``t_start``, ``t_end`` [s], ``v_t``, ``v_n`` [m/s], ``turn_rate`` [rad/s] of
        :func:`snake_ros.core.periods.last_period_average`.

    """
    return (f'last gait period, t = {last["t_start"]:.4g} .. {last["t_end"]:.4g} s: v_t '
            f'{last["v_t"]:.6g} m/s, v_n {last["v_n"]:.6g} m/s, turn {last["turn_rate"]:.6g} '
            'rad/s')


def summary_text(result):
    """Return the human-readable summary of an analysis result (several lines)."""
    lines = [f'file: {result.get("file", "?")}'
             + ('  (recovered: no summary)' if result['recovered'] else '')]
    lines.append(f'samples: {result["samples"]} CM poses, t = {result["t_start"]:.4g} .. '
                 f'{result["t_end"]:.4g} s ({result["duration"]:.4g} s), N = '
                 f'{result["n_links"] if result["n_links"] is not None else "?"}')
    g = result.get('gait')
    if g:
        lines.append(f'gait ({g["source"]}): alpha {math.degrees(g["alpha"]):.4g} deg, omega '
                     f'{math.degrees(g["omega"]):.4g} deg/s, delta '
                     f'{math.degrees(g["delta"]):.4g} deg, phi0 {math.degrees(g["phi0"]):.4g} '
                     'deg')
    lines.append(f'average velocity (30): {result["average_velocity"]:.6g} m/s over '
                 f'{result["duration"]:.4g} s')
    pm = result.get('period_mean')
    if pm:
        lines.append(f'per-period averages after t = {result["after"]:.4g} s '
                     f'({len(result["periods"])} period(s)): v_t {pm["v_t"]:.6g} m/s, v_n '
                     f'{pm["v_n"]:.6g} m/s, turning rate {pm["turn_rate"]:.6g} rad/s')
        for r in result['periods']:
            lines.append(f'  period ending {r["t_end"]:8.4f} s: v_t {r["v_t"]:+.6f}  v_n '
                         f'{r["v_n"]:+.6f} m/s  turn {r["turn_rate"]:+.6f} rad/s')
    last = result.get('last_period')
    if last:
        lines.append(last_period_text(last))
    te = result.get('tracking_error')
    if te:
        lines.append(f'tracking error after t = {result["after"]:.4g} s: max '
                     f'{te["max"]:.4g} rad ({math.degrees(te["max"]):.4g} deg), RMS '
                     f'{te["rms"]:.4g} rad over {te["samples"]} matched samples')
    pred = result['prediction']
    if pred.get('stable'):
        lines.append(f'prediction (28), {pred["coefficients_source"]}: v_t {pred["v_t"]:.6g} '
                     f'm/s, v_n {pred["v_n"]:.6g} m/s, v_theta {pred["v_theta"]:.6g} rad/s')
        if last:
            lines.append(f'  measured (last period) / predicted v_t: {last["v_t"]:.6g} / '
                         f'{pred["v_t"]:.6g} m/s')
        elif pm:
            lines.append(f'  measured / predicted v_t: {pm["v_t"]:.6g} / {pred["v_t"]:.6g} m/s')
        if pred.get('range'):
            lines.append(f'  where (28) holds: {pred["range"]["text"]}')
    else:
        lines.append(f'no prediction: {pred.get("reason")} ({pred["coefficients_source"]})')
    mon = result.get('monitor_last')
    if mon and mon.get('average_velocity') is not None:
        lines.append(f'monitor (live) average velocity, last: {mon["average_velocity"]:.6g} '
                     'm/s')
    gd = result.get('guidance')
    if gd:
        st = gd['settling']
        lines.append(f'guidance: {gd["samples"]} status samples, final segment '
                     f'{gd["final_segment"]}, e = {gd["final_cross_track_error"]:+.4f} m, '
                     f'max |e| {gd["max_abs_cross_track_error"]:.4g} m'
                     + (', done' if gd['done'] else ''))
        if st['settling_time'] is None:
            lines.append(f'  not settled: |e| is not below {st["threshold"]:g} m at the end')
        else:
            lines.append(f'  settled (|e| < {st["threshold"]:g} m from then on) at t = '
                         f'{st["settling_time"]:.4g} s; then RMS {st["rms"]:.3g} m, peak '
                         f'{st["peak"]:.3g} m (second half {st["late_peak"]:.3g} m)')
    for p in result.get('plots', []):
        lines.append(f'plot: {p}')
    for note in result['notes']:
        lines.append(f'note: {note}')
    return '\n'.join(lines)


def json_safe(obj):
    """Return ``obj`` with non-finite floats as None and numpy scalars as Python ones."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.generic):
        return json_safe(obj.item())
    return obj


def run_analyze(args):
    """``snake-ros analyze``: print the summary (or JSON); exit status 0, or 2 on bad input."""
    try:
        data = load_log(args.file, namespace=args.namespace, need_links=bool(args.plots))
        result = analyze_data(data, args.after, getattr(args, 'settle_threshold', 0.05))
        result['file'] = args.file
        if args.plots:
            # matplotlib only for --plots: importing it costs 0.85 s of CPU time
            from .plotting import write_plots
            result['plots'] = write_plots(data, result, args.plots)
            result['notes'] = list(data.notes)
    except (BagError, AnalysisError) as exc:
        print_error(exc)
        return 2
    if args.json:
        sys.stdout.write(json.dumps(json_safe(result), indent=2, allow_nan=False) + '\n')
    else:
        sys.stdout.write(summary_text(result) + '\n')
    return 0
