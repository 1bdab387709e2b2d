"""Benchmark of ``snake-ros render``: the current path against the previous one, side by side.

The previous path (kept here as the baseline, :func:`old_frames` and
:func:`old_write_gif`) drew every frame in full, constrained layout included,
and let Pillow quantize every frame of the GIF to its own palette. The current
one (:class:`snake_ros.analysis.render.AnimationFrames`,
:func:`~snake_ros.analysis.render.write_gif`) lays the figure out once, draws
the static part once and only the moving artists per frame (the fixed camera),
and quantizes every frame with one palette. Both run in this process on the
same log, in interleaved rounds; each phase is timed in CPU seconds
(``time.process_time``, what the machine's other jobs disturb least) and wall
seconds, and ``render_file`` (what ``snake-ros render`` runs after its imports,
the log loaded again) as a whole. The pictures are compared too: frame count
and size, the largest difference of the drawn frames, and of each GIF's
decoded frames from the frames it was made from.

Usage::

    .venv/bin/python benchmarks/bench_render.py [--log run.mcap] [--repeat 3]
        [--cameras fixed follow] [--json FILE]

Without ``--log`` it first runs ``snake-ros demo`` (the paper's robot, 10 s) into a
temporary directory and uses its log.
"""

import argparse
import glob
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import imageio.v3 as iio
import numpy as np
from PIL import Image

from snake_ros.analysis import (AnimationFrames, body_frames, frame_times, link_segments,
                                load_log, new_figure, render_file, write_gif)


def old_frames(data, t, xy, yaw, idx, camera, size):
    """The previous ``render`` drawing, verbatim: a full draw, layout included, per frame."""
    fig, ax = new_figure(size=size)
    length = data.link_length
    pts = link_segments(xy, yaw, length).reshape(xy.shape[0], -1, 2)
    reach = 0.5 * xy.shape[1] * length + length
    lo, hi = pts.reshape(-1, 2).min(axis=0), pts.reshape(-1, 2).max(axis=0)
    centre, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) + 0.5 * length
    ax.set_aspect('equal')
    ax.grid(True, alpha=0.3)
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    trail, = ax.plot([], [], '-', color='0.4', lw=1.0, label='CM trail')
    body = [ax.plot([], [], '-', color='C0', lw=3.0, solid_capstyle='round')[0]
            for _ in range(xy.shape[1])]
    head, = ax.plot([], [], 'o', color='C3', ms=4)
    cmark, = ax.plot([], [], 'k+', ms=8)
    title = ax.set_title('')
    ax.legend(loc='upper left', fontsize='x-small')
    cm_t, cm_p = data.t_pose, data.p
    frames = []
    for k in idx:
        seg = link_segments(xy[k], yaw[k], length)
        for line, s in zip(body, seg):
            line.set_data(s[:, 0], s[:, 1])
        head.set_data([seg[-1, 1, 0]], [seg[-1, 1, 1]])
        upto = cm_t <= t[k] + 1e-9
        trail.set_data(cm_p[upto, 0], cm_p[upto, 1])
        c = xy[k].mean(axis=0)
        cmark.set_data([c[0]], [c[1]])
        if camera == 'follow':
            ax.set_xlim(c[0] - reach, c[0] + reach)
            ax.set_ylim(c[1] - reach, c[1] + reach)
        else:
            ax.set_xlim(centre[0] - half, centre[0] + half)
            ax.set_ylim(centre[1] - half, centre[1] + half)
        title.set_text(f't = {t[k]:.2f} s')
        fig.canvas.draw()
        frames.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
    return np.stack(frames)


def old_write_gif(path, frames, fps):
    """The previous GIF writing: imageio, Pillow quantizing every RGB frame."""
    iio.imwrite(path, frames, extension='.gif', duration=1000.0 / fps, loop=0)


def _clock():
    return time.process_time(), time.perf_counter()


def _since(start):
    cpu, wall = _clock()
    return cpu - start[0], wall - start[1]


def _gif_error(path, frames):
    """Largest and mean |decoded GIF - frames| [levels of 255], and the frame count."""
    worst, total = 0, 0.0
    with Image.open(path) as im:
        count = im.n_frames
        for k in range(min(count, len(frames))):
            im.seek(k)
            d = np.abs(np.asarray(im.convert('RGB'), int) - frames[k][..., :3])
            worst, total = max(worst, int(d.max())), total + float(d.mean())
    return worst, total / max(count, 1), count


def one_round(log, camera, fps, out_dir, compare):
    """Time the previous and the current path once; return the phase times and checks."""
    times = {}
    start = _clock()
    data = load_log(log, need_links=True)
    t, xy, yaw, _ = body_frames(data)
    idx, _ = frame_times(t, fps, 1.0)
    times['load'] = _since(start)

    start = _clock()
    old = old_frames(data, t, xy, yaw, idx, camera, (5.0, 5.0))
    times['old draw'] = _since(start)
    start = _clock()
    old_gif = os.path.join(out_dir, f'old_{camera}.gif')
    old_write_gif(old_gif, old, fps)
    times['old GIF'] = _since(start)

    start = _clock()
    frames = AnimationFrames(data, t, xy, yaw, idx, camera, (5.0, 5.0), 100)
    times['new layout'] = _since(start)
    start = _clock()
    rgba = [frames[f].copy() for f in range(len(frames))]
    times['new draw'] = _since(start)
    start = _clock()
    new_gif = os.path.join(out_dir, f'new_{camera}.gif')
    write_gif(new_gif, rgba, fps)
    times['new GIF'] = _since(start)
    start = _clock()
    render_file(log, os.path.join(out_dir, f'render_{camera}.gif'), fps=fps, camera=camera)
    times['render_file'] = _since(start)
    checks = {}
    if compare:
        new = np.stack([f[..., :3] for f in rgba])
        diff = np.abs(old.astype(int) - new).reshape(len(old), -1).max(axis=1)
        checks = dict(frames=(len(old), len(new)), size=(old.shape[1:3], new.shape[1:3]),
                      identical_frames=int((diff == 0).sum()),
                      max_diff_from_frame_10=int(diff[10:].max()),
                      max_diff_first_10=int(diff[:10].max()),
                      old_gif_error=_gif_error(old_gif, old),
                      new_gif_error=_gif_error(new_gif, new))
    return times, checks


def _spread(values):
    return f'{statistics.median(values):6.2f} ({min(values):.2f}-{max(values):.2f})'


def report(camera, rounds):
    """Print the phases, median (min-max) over the rounds, and the ratio old/new."""
    rows = []
    for kind, pos in (('CPU', 0), ('wall', 1)):
        old = [r['load'][pos] + r['old draw'][pos] + r['old GIF'][pos] for r in rounds]
        new = [r['load'][pos] + r['new layout'][pos] + r['new draw'][pos] + r['new GIF'][pos]
               for r in rounds]
        print(f'camera {camera}, {kind} seconds, median (min-max) of {len(rounds)} rounds:')
        for phase in ('load', 'old draw', 'old GIF', 'new layout', 'new draw', 'new GIF',
                      'render_file'):
            print(f'  {phase:<12}{_spread([r[phase][pos] for r in rounds])}')
        ratios = [o / n for o, n in zip(old, new)]
        print(f'  {"old total":<12}{_spread(old)}\n  {"new total":<12}{_spread(new)}\n'
              f'  {"old / new":<12}{_spread(ratios)}x')
        rows.append(dict(camera=camera, clock=kind, old=old, new=new, ratio=ratios,
                         phases={p: [r[p][pos] for r in rounds] for p in rounds[0]}))
    return rows


def _demo_log(directory):
    subprocess.run([sys.executable, '-c', 'import sys; from snake_ros.cli import main; '
                    'sys.exit(main())', 'demo', '--out', directory], check=True)
    return sorted(glob.glob(os.path.join(directory, 'demo-*', 'run.mcap')))[-1]


def main():
    """Run the rounds and print the table; exit status 0."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--log', help="the demo's MCAP log [run the demo first]")
    parser.add_argument('--repeat', type=int, default=3, help='interleaved rounds [3]')
    parser.add_argument('--cameras', nargs='+', choices=('fixed', 'follow'),
                        default=['fixed'], help='cameras to time [fixed]')
    parser.add_argument('--fps', type=float, default=20.0, help='frames per second [20]')
    parser.add_argument('--json', help='also write the figures to this JSON file')
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        log = args.log or _demo_log(tmp)
        for camera in args.cameras:
            rounds = []
            for r in range(args.repeat):
                times, checks = one_round(log, camera, args.fps, tmp, compare=r == 0)
                rounds.append(times)
                if checks:
                    print(f'camera {camera}, the pictures: {checks}', flush=True)
            rows += report(camera, rounds)
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as f:
            json.dump(rows, f, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
