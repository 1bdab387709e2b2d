"""
Animations of recorded runs: links as segments and the CM trail, as GIF or MP4.

``snake-ros render FILE -o snake.gif`` (:func:`add_render_arguments`,
:func:`run_render`) animates the robot. GIF always works (Pillow); MP4 needs an
ffmpeg writer for imageio (``imageio-ffmpeg`` or ``av``).
"""

import argparse
import math
import os
import sys

import imageio.v3 as iio
from matplotlib.transforms import Bbox
import numpy as np
from PIL import Image

from .bodies import body_frames, link_segments
from .logs import AnalysisError, load_log
from .plotting import new_figure
from ..cli.args import print_error
from ..recording.errors import BagError

MAX_FRAMES = 300


def _mp4_writer_available():
    for module in ('imageio_ffmpeg', 'av'):
        try:
            __import__(module)
            return True
        except ImportError:
            continue
    return False


def frame_times(t, fps, speed, max_frames=MAX_FRAMES):
    """
    Return the indices into ``t`` of the animation frames, and the speed actually used.

    One frame every ``speed / fps`` seconds of sim time (the nearest earlier
    sample); with more than ``max_frames`` frames the speed is raised until
    they fit.
    """
    t = np.asarray(t, float)
    span = float(t[-1] - t[0])
    step = speed / fps
    if span / step + 1 > max_frames:
        step = span / (max_frames - 1)
    targets = t[0] + step * np.arange(int(math.floor(span / step + 1e-9)) + 1)
    idx = np.clip(np.searchsorted(t, targets + 1e-9, side='right') - 1, 0, t.size - 1)
    return np.unique(idx), step * fps


def render_file(path, output, fps=20.0, speed=1.0, camera='fixed', namespace=None,
                max_frames=MAX_FRAMES, size=(5.0, 5.0), dpi=100):
    """
    Animate a recorded run (links as segments, CM trail) into a GIF or MP4.

    Parameters
    ----------
    path : str
        The .mcap log.
    output : str
        ``.gif`` (Pillow) or ``.mp4`` (needs imageio-ffmpeg or av).
    fps : float
        Frames per second of the animation.
    speed : float
        Sim seconds per wall second; raised when the frames would exceed
        ``max_frames``.
    camera : {'fixed', 'follow'}
        Fixed bounds around the whole run, or a window following the CM.
    namespace : str, optional
        The robot's namespace (e.g. ``/snake1``) when several are recorded.
    max_frames : int
        Largest number of frames; ``speed`` is raised to stay within it.
    size : tuple of float
        Frame size (width, height) [inch].
    dpi : int
        Resolution [dots per inch].

    Returns
    -------
    dict
        ``output``, ``frames``, ``fps``, ``speed`` (used), ``source`` and ``notes``.

    Raises
    ------
    BagError, AnalysisError

    """
    ext = os.path.splitext(output)[1].lower()
    if ext not in ('.gif', '.mp4'):
        raise AnalysisError(f'output {output!r}: use a .gif or .mp4 file name')
    if ext == '.mp4' and not _mp4_writer_available():
        raise AnalysisError('MP4 needs an ffmpeg writer for imageio (pip install '
                            'imageio-ffmpeg, or av); write a .gif instead (-o snake.gif)')
    if not (math.isfinite(fps) and fps > 0 and math.isfinite(speed) and speed > 0):
        raise AnalysisError('--fps and --speed must be finite numbers > 0')
    data = load_log(path, namespace=namespace, need_links=True)
    t, xy, yaw, source = body_frames(data)
    if t is None:
        raise AnalysisError(f'{path}: no link_poses, and no joint_states with cm_pose to draw '
                            'the body from')
    if t.size < 2:
        raise AnalysisError(f'{path}: only {t.size} body sample(s); nothing to animate')
    idx, used_speed = frame_times(t, fps, speed, max_frames)
    notes = data.notes
    if used_speed > speed * (1 + 1e-9):
        notes.append(f'speed raised from {speed:g} to {used_speed:.3g} to keep <= {max_frames} '
                     'frames')
    frames = AnimationFrames(data, t, xy, yaw, idx, camera, size, dpi)
    try:
        count = (write_gif if ext == '.gif' else write_mp4)(output, frames, fps)
    except OSError as exc:
        raise AnalysisError(f'cannot write {output}: {exc.strerror or exc}') from None
    return dict(output=os.fspath(output), frames=count, fps=fps, speed=used_speed,
                source=source, link_length=data.link_length,
                link_length_source=data.link_length_source, notes=notes)


class AnimationFrames:
    """
    The frames of a recorded run's animation, drawn on one figure.

    ``frames[f]`` draws frame ``f`` (body ``idx[f]``) and returns the canvas,
    shape (H, W, 4) RGBA uint8 with H, W = size * dpi (a view: valid until the
    next frame is drawn). The figure and its artists are made once; a frame
    only moves their data. The constrained layout (room for the title and the
    tick labels) is computed once and then kept. With the fixed camera
    nothing else changes, so the static part (axes, grid, ticks, labels) is
    drawn once, and a frame restores it and draws the moving artists over it
    in the order of a full draw (the spines and the legend, above them, again
    on top): the same pixels as a full draw of the frame. The follow camera
    moves the ticks and the grid, so each of its frames is a full draw
    (without the layout).

    Parameters
    ----------
    data : LogData
        The log (``link_length``, the CM samples ``t_pose``, ``p`` for the trail).
    t, xy, yaw : ndarray
        Body samples from :func:`~snake_ros.analysis.bodies.body_frames`:
        times (K,) [s], link CMs (K, N, 2) [m], link angles (K, N) [rad].
    idx : ndarray of int
        The samples to draw, one per frame (:func:`frame_times`).
    camera : {'fixed', 'follow'}
        Fixed bounds around the whole run, or a window following the CM.
    size : tuple of float
        Frame size (width, height) [inch].
    dpi : int
        Resolution [dots per inch].
    full_draw : bool
        Draw every frame in full (the reference the fixed camera's frames match).

    """

    def __init__(self, data, t, xy, yaw, idx, camera='fixed', size=(5.0, 5.0), dpi=100,
                 full_draw=False):
        self._t, self._xy, self._yaw, self._idx = t, xy, yaw, np.asarray(idx)
        self._length = length = data.link_length
        self._cm_p = data.p
        # samples of the CM trail up to each frame's time (cm_t is increasing)
        self._upto = np.searchsorted(data.t_pose, t[self._idx] + 1e-9, side='right')
        self._follow = camera == 'follow'
        self._reach = 0.5 * xy.shape[1] * length + length
        self.fig, ax = new_figure(size=size)
        self.fig.set_dpi(dpi)
        self._ax = ax
        pts = link_segments(xy, yaw, length).reshape(xy.shape[0], -1, 2)
        lo, hi = pts.reshape(-1, 2).min(axis=0), pts.reshape(-1, 2).max(axis=0)
        centre, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) + 0.5 * length
        ax.set_aspect('equal')
        ax.grid(True, alpha=0.3)
        ax.set_xlabel('x [m]')
        ax.set_ylabel('y [m]')
        self._trail, = ax.plot([], [], '-', color='0.4', lw=1.0, label='CM trail')
        self._body = [ax.plot([], [], '-', color='C0', lw=3.0, solid_capstyle='round')[0]
                      for _ in range(xy.shape[1])]
        self._head, = ax.plot([], [], 'o', color='C3', ms=4)
        self._cmark, = ax.plot([], [], 'k+', ms=8)
        self._title = ax.set_title('')
        legend = ax.legend(loc='upper left', fontsize='x-small')
        if not self._follow:
            ax.set_xlim(centre[0] - half, centre[0] + half)
            ax.set_ylim(centre[1] - half, centre[1] + half)
        self._set(_widest_ticks(ax, xy[self._idx].mean(axis=1), self._reach)
                  if self._follow else 0)
        _settle_layout(self.fig, ax)
        self._background = None
        if not (self._follow or full_draw):
            moving = [self._trail, *self._body, self._head, self._cmark, self._title]
            self._background = _StaticBackground(self.fig, ax, moving, legend)

    def __len__(self):
        return len(self._idx)

    @property
    def shape(self):
        """(H, W) of a frame [pixels]."""
        w, h = self.fig.canvas.get_width_height()
        return h, w

    def _set(self, f):
        k = self._idx[f]
        seg = link_segments(self._xy[k], self._yaw[k], self._length)
        for line, s in zip(self._body, seg):
            line.set_data(s[:, 0], s[:, 1])
        self._head.set_data([seg[-1, 1, 0]], [seg[-1, 1, 1]])
        n = self._upto[f]
        self._trail.set_data(self._cm_p[:n, 0], self._cm_p[:n, 1])
        c = self._xy[k].mean(axis=0)
        self._cmark.set_data([c[0]], [c[1]])
        if self._follow:
            self._ax.set_xlim(c[0] - self._reach, c[0] + self._reach)
            self._ax.set_ylim(c[1] - self._reach, c[1] + self._reach)
        self._title.set_text(f't = {self._t[k]:.2f} s')

    def __getitem__(self, f):
        if not -len(self) <= f < len(self):
            raise IndexError(f'frame {f} of {len(self)}')
        self._set(f % len(self))
        canvas = self.fig.canvas
        if self._background is None:
            canvas.draw()
        else:
            self._background.draw()
        return np.asarray(canvas.buffer_rgba())


def _widest_ticks(ax, centres, reach):
    """
    Index of the follow camera's frame with the longest y tick labels.

    The layout is computed once, on that frame, so that every frame's tick
    labels fit (the x tick labels' height does not depend on their text).
    """
    axis = ax.yaxis
    lengths = []
    for c in centres:
        lo, hi = c[1] - reach, c[1] + reach
        locs = [v for v in axis.get_major_locator().tick_values(lo, hi) if lo <= v <= hi]
        labels = axis.get_major_formatter().format_ticks(locs) if locs else ['']
        lengths.append(max(len(s) for s in labels))
    return int(np.argmax(lengths))


def _settle_layout(fig, ax, tol=0.005, least=4, draws=20):
    """
    Draw ``fig`` until its constrained layout stops moving ``ax``, then keep that layout.

    The layout of a draw starts from the positions of the draws before: the
    axes stay put for the first draws, then move by a few pixels, by a quarter
    of the remaining distance per draw (when every frame was laid out anew,
    the axes moved down 5 px over the first 10 frames). Stops after at least
    ``least`` draws when the last two moved no edge more than ``tol`` pixels,
    after at most ``draws`` draws.
    """
    scale = max(fig.canvas.get_width_height())
    before, moves = None, []
    for k in range(draws):
        fig.draw_without_rendering()  # lays out and places the title, draws nothing
        now = np.array(ax.get_position().bounds)
        if before is not None:
            moves.append(float(np.max(np.abs(now - before))) * scale)
        before = now
        if k + 1 >= least and max(moves[-2:]) < tol:
            break
    fig.set_layout_engine('none')


class _StaticBackground:
    """
    The fixed camera's static part, and the artists drawn over it each frame.

    ``draw()`` restores the canvas drawn without the ``moving`` artists and
    the ones above them, then draws those in the order of
    :meth:`matplotlib.axes.Axes.draw` (by zorder, stable): the moving ones and
    every other child of ``ax`` at or above their lowest zorder (the spines,
    the legend). The legend, drawn last, is pasted from a saved copy instead
    when the pixels under it are those of a frame where nothing moved there
    (the static part and the spines): the same pixels, without its text layout.
    """

    def __init__(self, fig, ax, moving, legend):
        self._canvas, self._ax, self._legend = fig.canvas, ax, legend
        lowest = min(a.get_zorder() for a in moving)
        on_top = [a for a in ax.get_children()
                  if a is not ax.patch and a.get_visible()
                  and (a in moving or a is legend or a.get_zorder() >= lowest)]
        on_top.sort(key=lambda a: a.get_zorder())
        for artist in on_top:
            artist.set_animated(True)
        canvas = self._canvas
        canvas.draw()
        self._region = canvas.copy_from_bbox(fig.bbox)
        self._paste = None
        if on_top[-1] is legend:
            on_top.pop()
            for artist in on_top:  # what a frame has under the legend when nothing moved there
                if artist not in moving:
                    ax.draw_artist(artist)
            under = np.array(canvas.buffer_rgba())
            ax.draw_artist(legend)
            over = np.asarray(canvas.buffer_rgba())
            h, w = under.shape[:2]
            # the legend's box, 2 px more for antialiasing, and every pixel it changed
            box = legend.get_window_extent()
            r0, r1 = int(h - box.y1) - 2, int(math.ceil(h - box.y0)) + 2
            c0, c1 = int(box.x0) - 2, int(math.ceil(box.x1)) + 2
            rows, cols = np.nonzero((over != under).any(axis=-1))
            if rows.size:
                r0, r1 = min(r0, rows.min()), max(r1, rows.max() + 1)
                c0, c1 = min(c0, cols.min()), max(c1, cols.max() + 1)
            r0, r1, c0, c1 = max(r0, 0), min(r1, h), max(c0, 0), min(c1, w)
            self._window = (slice(r0, r1), slice(c0, c1))
            self._under = under[self._window].copy()
            self._paste = canvas.copy_from_bbox(Bbox([[c0, h - r1], [c1, h - r0]]))
        self._on_top = on_top

    def draw(self):
        """Draw the current frame on the canvas."""
        canvas = self._canvas
        canvas.restore_region(self._region)
        for artist in self._on_top:
            self._ax.draw_artist(artist)
        if self._paste is not None:
            now = np.asarray(canvas.buffer_rgba())[self._window]
            if np.array_equal(now, self._under):
                canvas.restore_region(self._paste)
            else:
                self._ax.draw_artist(self._legend)


# ---------------------------------------------------------------- writers

GIF_EXACT_COLOURS = 64


def _rgb_keys(rgba):
    """Colours of an (H, W, 4) uint8 RGBA image as (H, W) integers r + g 2**8 + b 2**16."""
    return np.ascontiguousarray(rgba).view('<u4')[..., 0] & 0xFFFFFF


def _key_rgb(keys):
    keys = np.asarray(keys, np.int64)
    return np.stack([keys & 255, (keys >> 8) & 255, (keys >> 16) & 255], axis=-1)


class _GifPalette:
    """
    One palette of at most 256 colours for every frame, and the lookup into it.

    From a few frames: all their colours if they have at most 256, else their
    ``GIF_EXACT_COLOURS`` most frequent colours exactly (the background, the
    links, the text) and the rest from Pillow's maximum-coverage quantizer.
    :meth:`indices` maps a colour of the palette to itself and any other to
    the nearest palette colour (Euclidean in RGB), remembered per colour.
    """

    def __init__(self, samples):
        keys, counts = np.unique(np.concatenate([_rgb_keys(s).ravel() for s in samples]),
                                 return_counts=True)
        if keys.size > 256:
            top = keys[np.argsort(-counts, kind='stable')[:GIF_EXACT_COLOURS]]
            mosaic = Image.fromarray(np.concatenate([s[..., :3] for s in samples], axis=0))
            quant = mosaic.quantize(256 - top.size, method=Image.Quantize.MAXCOVERAGE,
                                    dither=Image.Dither.NONE)
            used = sorted(i for _, i in quant.getcolors(256))
            rgb = np.array(quant.getpalette(), np.int64).reshape(-1, 3)[used]
            rest = rgb[:, 0] | (rgb[:, 1] << 8) | (rgb[:, 2] << 16)
            keys = np.concatenate([top, np.setdiff1d(rest, top)])
        self.rgb = _key_rgb(keys)
        self._lut = np.full(1 << 24, -1, np.int16)
        self._lut[keys] = np.arange(keys.size)

    def indices(self, rgba):
        """Palette indices, shape (H, W) uint8, of an (H, W, 4) RGBA image."""
        keys = _rgb_keys(rgba)
        ix = self._lut[keys]
        missing = ix < 0
        if missing.any():
            new = np.unique(keys[missing])
            dist = ((_key_rgb(new)[:, None, :] - self.rgb[None]) ** 2).sum(axis=-1)
            self._lut[new] = dist.argmin(axis=1)
            ix = self._lut[keys]
        return ix.astype(np.uint8)


def write_gif(output, frames, fps, samples=8):
    """
    Write ``frames`` as a looping GIF at ``fps`` frames per second; return the frame count.

    ``frames`` is a sequence of (H, W, 4) RGBA uint8 images (e.g.
    :class:`AnimationFrames`; alpha ignored). One palette for all frames
    (:class:`_GifPalette`, from ``samples`` frames spread over the animation)
    instead of Pillow quantizing every frame; Pillow then stores each frame as
    the rectangle that changed from the frame before.
    """
    count = len(frames)
    picks = np.unique(np.linspace(0, count - 1, min(samples, count)).round().astype(int))
    palette = _GifPalette([np.array(frames[int(f)]) for f in picks])
    colours = palette.rgb.astype(np.uint8).tobytes()
    images = []
    for f in range(count):
        image = Image.fromarray(palette.indices(frames[f]))
        image.putpalette(colours)
        images.append(image)
    images[0].save(output, format='GIF', save_all=True, append_images=images[1:],
                   duration=1000.0 / fps, loop=0)
    return count


def write_mp4(output, frames, fps):
    """Write ``frames`` ((H, W, 4) RGBA uint8 each) as an MP4 via imageio; return the count."""
    first = frames[0]
    video = np.empty((len(frames),) + first.shape[:2] + (3,), np.uint8)
    for f in range(len(frames)):
        video[f] = frames[f][..., :3]
    iio.imwrite(output, video, extension='.mp4', fps=fps)
    return len(video)


# ---------------------------------------------------------------- command line

def _positive(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a number: {text!r}') from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f'must be a finite number > 0, got {text!r}')
    return value


def add_render_arguments(parser):
    """Arguments of ``snake-ros render``."""
    parser.add_argument('file', metavar='FILE', help='recorded log (.mcap, rosbag2 layout)')
    parser.add_argument('-o', '--output', default='snake.gif', metavar='OUT',
                        help='animation file: .gif, or .mp4 with imageio-ffmpeg [snake.gif]')
    parser.add_argument('--fps', type=_positive, default=20.0, help='frames per second [20]')
    parser.add_argument('--speed', type=_positive, default=1.0,
                        help=f'sim seconds per second [1]; raised to keep <= {MAX_FRAMES} '
                             'frames')
    parser.add_argument('--camera', choices=('fixed', 'follow'), default='fixed',
                        help='fixed bounds around the whole run, or follow the CM [fixed]')
    parser.add_argument('--namespace', metavar='NS',
                        help='the robot namespace when several are recorded')


def run_render(args):
    """``snake-ros render``: write the animation; exit status 0, or 2 on bad input."""
    try:
        info = render_file(args.file, args.output, fps=args.fps, speed=args.speed,
                           camera=args.camera, namespace=args.namespace)
    except (BagError, AnalysisError) as exc:
        print_error(exc)
        return 2
    sys.stdout.write(f'wrote {info["output"]}: {info["frames"]} frames at {info["fps"]:g} fps, '
                     f'speed {info["speed"]:.3g}x, bodies from {info["source"]}, link length '
                     f'{info["link_length"]:.4g} m ({info["link_length_source"]})\n')
    for note in info['notes']:
        sys.stdout.write(f'note: {note}\n')
    return 0
