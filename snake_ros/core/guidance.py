"""
Path following: a polyline path and line-of-sight (LOS) guidance for the heading.

After Liljeback, Haugstuen, Pettersen, "Path following control of planar snake
robots using a cascaded approach", IEEE TCST 20(1), 2012, extended from one
straight line to a polyline (``docs/guidance.md`` says what is the paper's and
what is changed). On the active segment k from waypoint a_k to a_k+1, with unit
tangent t_k (angle gamma_k) and left normal n_k = (-t_k,y, t_k,x):

    s = t_k . (p - a_k)                  along-track position on the segment [m]
    e = n_k . (p - a_k)                  signed cross-track error [m], > 0 left of the path
    theta_ref = gamma_k - atan(e / Delta)                 the LOS law, look-ahead Delta [m]

theta_ref is the direction from the CM p to the point Delta ahead of p's
projection on the segment's line. The active segment advances when the CM
comes within the acceptance radius R of the segment's end or passes the normal
through it (s >= the segment's length); the path is done when that happens on
the last segment, after which the law keeps steering along the last segment's
line. The heading controller of the gait node, phi0 = clip(k_theta wrap(theta_ref
- theta_bar), +-max_offset), is :func:`heading_offset`; :func:`run_guided` is the
sampled closed loop the node set runs in lockstep (guidance, gait, controller,
plant), offline.

Sign conventions: REP 103 (x forward, angles counter-clockwise), SI units and
radians; paths are in the frame of the CM pose.
"""

from dataclasses import dataclass, field
import math
import os
import time
from typing import Optional, Sequence, Tuple, TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:  # the annotations only: importing control loads numba
    from .control import PDGains
    from .params import ControllerGains, GaitParams, SnakeParams

MIN_SEGMENT_LENGTH = 1e-6  # [m]: a segment shorter than this has no direction


class PathError(ValueError):
    """A path that cannot be followed; the message is the one-line reason."""


@dataclass(frozen=True, eq=False)
class Path:
    """
    A polyline of k >= 2 waypoints with no zero-length segment.

    Build it with :meth:`from_points` (which validates); the arrays are read-only.

    Attributes
    ----------
    points : ndarray, shape (k, 2)
        Waypoints [m].
    tangents : ndarray, shape (k-1, 2)
        Unit tangent of each segment.
    lengths : ndarray, shape (k-1,)
        Segment lengths [m].
    angles : ndarray, shape (k-1,)
        Segment angles gamma_k = atan2(t_y, t_x) [rad], in (-pi, pi].
    starts : ndarray, shape (k-1,)
        Path length before each segment [m] (0 for the first).

    """

    points: np.ndarray
    tangents: np.ndarray = field(repr=False)
    lengths: np.ndarray = field(repr=False)
    angles: np.ndarray = field(repr=False)
    starts: np.ndarray = field(repr=False)

    @classmethod
    def from_points(cls, points: ArrayLike) -> 'Path':
        """
        Validate waypoints and build the path.

        Parameters
        ----------
        points : array_like, shape (k, 2)
            Waypoints (x, y) [m], k >= 2, finite, consecutive ones apart by at
            least :data:`MIN_SEGMENT_LENGTH`.

        Returns
        -------
        Path
            With read-only arrays.

        Raises
        ------
        PathError
            Naming the first problem: shape, count, a non-finite point, a
            zero-length segment.

        """
        try:
            pts = np.array(points, dtype=float)
        except (TypeError, ValueError):
            raise PathError('path points must be numbers (x, y) [m]') from None
        if pts.ndim != 2 or pts.shape[1:] != (2,):
            if pts.size == 0:
                raise PathError('a path needs at least 2 points, got 0')
            raise PathError(f'path points must have shape (k, 2), got {pts.shape}')
        if len(pts) < 2:
            raise PathError(f'a path needs at least 2 points, got {len(pts)}')
        for i, (x, y) in enumerate(pts.tolist()):
            if not (math.isfinite(x) and math.isfinite(y)):
                raise PathError(f'path point {i} ({x!r}, {y!r}) is not finite')
        d = np.diff(pts, axis=0)
        lengths = np.hypot(d[:, 0], d[:, 1])
        for i, length in enumerate(lengths):
            if not length >= MIN_SEGMENT_LENGTH:
                raise PathError(
                    f'path segment {i} (points {i} and {i + 1}, both at '
                    f'({pts[i, 0]:g}, {pts[i, 1]:g})) has zero length '
                    f'({length:.3g} m < {MIN_SEGMENT_LENGTH:g} m)')
        tangents = d / lengths[:, None]
        angles = np.arctan2(tangents[:, 1], tangents[:, 0])
        starts = np.concatenate(([0.0], np.cumsum(lengths)[:-1]))
        for a in (pts, tangents, lengths, angles, starts):
            a.setflags(write=False)
        return cls(pts, tangents, lengths, angles, starts)

    @property
    def n_segments(self) -> int:
        """Number of segments k - 1."""
        return len(self.lengths)

    @property
    def length(self) -> float:
        """Total length [m]."""
        return float(self.starts[-1] + self.lengths[-1])

    def distance(self, p: ArrayLike) -> np.ndarray:
        """
        Return the distance from the points ``p`` to the polyline (its nearest segment).

        Parameters
        ----------
        p : array_like, shape (..., 2)
            Points (x, y) [m].

        Returns
        -------
        numpy.ndarray, shape (...)
            Distances [m], >= 0.

        """
        p = np.asarray(p, float)
        d = p[..., None, :] - self.points[:-1]
        s = np.clip(np.einsum('...kj,kj->...k', d, self.tangents), 0.0, self.lengths)
        gap = d - s[..., None] * self.tangents
        return np.sqrt(np.einsum('...kj,...kj->...k', gap, gap)).min(axis=-1)

    def errors(self, segment: int, p: Sequence[float]) -> Tuple[float, float]:
        """
        Return (s, e) of the point ``p`` on segment ``segment``.

        Parameters
        ----------
        segment : int
            Segment k (0-based), from waypoint k to k + 1.
        p : sequence of 2 float
            The point (x, y) [m], usually the CM.

        Returns
        -------
        s, e : float
            s [m], the along-track position t_k . (p - a_k) from the segment's start
            (negative before it, beyond its length after it); e [m], the signed
            cross-track error n_k . (p - a_k), positive when p is left of the segment
            (seen along it).

        """
        ax, ay = self.points[segment].tolist()
        tx, ty = self.tangents[segment].tolist()
        dx, dy = float(p[0]) - ax, float(p[1]) - ay
        return tx * dx + ty * dy, tx * dy - ty * dx


def parse_waypoints(text: str) -> Path:
    """
    Parse ``'X1,Y1 X2,Y2 ...'`` (metres; pairs separated by blanks or ';') into a Path.

    Parameters
    ----------
    text : str
        The waypoints (x, y) [m], in order.

    Returns
    -------
    Path

    Raises
    ------
    PathError
        If a pair is not two numbers or the path is invalid (:meth:`Path.from_points`).

    """
    pairs = str(text).replace(';', ' ').split()
    points = []
    for i, pair in enumerate(pairs):
        parts = pair.split(',')
        try:
            if len(parts) != 2:
                raise ValueError
            points.append((float(parts[0]), float(parts[1])))
        except ValueError:
            raise PathError(f'waypoint {i} {pair!r} is not X,Y (two numbers, metres)') from None
    return Path.from_points(points)


def load_path_file(filename: str) -> Path:
    """
    Read a path from a YAML file: a list of [x, y] pairs, or a mapping with ``waypoints``.

    Parameters
    ----------
    filename : str or path-like
        The YAML file; ``waypoints`` may also be a string as :func:`parse_waypoints`
        takes. Coordinates in metres.

    Returns
    -------
    Path

    Raises
    ------
    PathError
        If the file cannot be read, is not YAML of that form, or the path is invalid.

    """
    import yaml

    try:
        with open(filename, encoding='utf-8') as fh:
            doc = yaml.safe_load(fh)
    except OSError as exc:
        raise PathError(f'cannot read path file {filename!r}: {exc.strerror or exc}') from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark is not None else ''
        raise PathError(f'path file {filename!r} is not valid YAML{where}') from None
    if isinstance(doc, dict):
        if 'waypoints' not in doc:
            raise PathError(f'path file {filename!r}: no waypoints key')
        doc = doc['waypoints']
    if isinstance(doc, str):
        return parse_waypoints(doc)
    if not isinstance(doc, list) or not all(
            isinstance(p, (list, tuple)) and len(p) == 2 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in p)
            for p in doc):
        raise PathError(f'path file {filename!r}: waypoints must be a list of [x, y] '
                        'pairs of numbers (metres)')
    try:
        return Path.from_points(doc)
    except PathError as exc:
        raise PathError(f'path file {filename!r}: {exc}') from None


def path_from_argument(text: str) -> Path:
    """
    Return the Path of a ``--path`` argument: a YAML file if one is named so, else pairs.

    Parameters
    ----------
    text : str
        A file name ending in ``.yaml``/``.yml`` or naming an existing file
        (:func:`load_path_file`), else waypoints (:func:`parse_waypoints`) [m].

    Returns
    -------
    Path

    Raises
    ------
    PathError
        As :func:`load_path_file` or :func:`parse_waypoints`.

    """
    text = str(text).strip()
    if text.lower().endswith(('.yaml', '.yml')) or os.path.isfile(text):
        return load_path_file(text)
    return parse_waypoints(text)


def path_to_text(path: Path) -> str:
    """
    Return the ``'X1,Y1 X2,Y2 ...'`` form of a path (exact: repr of the doubles).

    Parameters
    ----------
    path : Path
        Any path.

    Returns
    -------
    str
        What :func:`parse_waypoints` reads back to the same waypoints [m].

    """
    return ' '.join(f'{float(x)!r},{float(y)!r}' for x, y in path.points)


@dataclass(frozen=True)
class GuidanceParams:
    """
    LOS guidance parameters.

    Parameters
    ----------
    lookahead_distance : float
        Delta [m] > 0 of the LOS law. Default 0.7 m, half the paper's robot's
        length N L: the cross-track loop's time constant Delta / v is then some
        5 to 7 times the heading loop's (docs/guidance.md, with the measured
        settling, overshoot and residual against Delta).
    acceptance_radius : float
        R [m] >= 0: the next segment becomes active when the CM is within R of
        the active segment's end (or past the normal through it). Default 0.35 m
        (2.5 links), about the robot's turning radius at the offsets the heading
        controller commands near a path (0.3 m viscous, 0.46 m Coulomb at phi0 =
        10 deg): the turn starts about one radius before the corner.

    """

    lookahead_distance: float = 0.7
    acceptance_radius: float = 0.35

    def __post_init__(self):
        if not (math.isfinite(self.lookahead_distance) and self.lookahead_distance > 0.0):
            raise ValueError('lookahead_distance must be a finite number > 0 [m], got '
                             f'{self.lookahead_distance!r}')
        if not (math.isfinite(self.acceptance_radius) and self.acceptance_radius >= 0.0):
            raise ValueError('acceptance_radius must be a finite number >= 0 [m], got '
                             f'{self.acceptance_radius!r}')


@dataclass(frozen=True)
class GuidanceOutput:
    """
    One LOS update.

    Attributes
    ----------
    heading_ref : float
        theta_ref = gamma_k - atan(e / Delta) [rad].
    cross_track_error : float
        e [m] on the active segment (> 0 left of it).
    segment : int
        Active segment k (0-based).
    along_track : float
        s [m] on the active segment, from its start.
    progress : float
        Path length covered [m]: the length before segment k plus s clipped to
        [0, length of k].
    done : bool
        The end of the last segment was reached (acceptance radius or its normal).

    """

    heading_ref: float
    cross_track_error: float
    segment: int
    along_track: float
    progress: float
    done: bool


class LOSGuidance:
    """
    The LOS guidance of a path: the active segment and the law; see the module docstring.

    Parameters
    ----------
    path : Path
        The path, in the frame of the CM pose [m].
    params : GuidanceParams, optional
        Look-ahead distance Delta and acceptance radius R; default ``GuidanceParams()``.

    Attributes
    ----------
    segment : int
        Active segment (0 at the start).
    done : bool
        Set once the end of the last segment is reached; stays set.

    """

    def __init__(self, path: Path, params: Optional[GuidanceParams] = None) -> None:
        self.path = path
        self.params = params or GuidanceParams()
        self.segment = 0
        self.done = False

    def _reached(self, k, p, s):
        """Whether the CM at ``p`` (along-track ``s``) reached the end of segment ``k``."""
        ex, ey = self.path.points[k + 1].tolist()
        return (s >= float(self.path.lengths[k]) or math.hypot(float(p[0]) - ex, float(p[1]) - ey)
                <= self.params.acceptance_radius)

    def update(self, p: Sequence[float]) -> GuidanceOutput:
        """
        Advance the active segment for the CM position ``p``; return the LOS output.

        Parameters
        ----------
        p : sequence of 2 float
            The CM position (x, y) [m] in the path's frame.

        Returns
        -------
        GuidanceOutput
            theta_ref [rad] (counter-clockwise from x), e [m] (> 0 left of the
            path), the active segment, s [m], progress [m], done.

        Raises
        ------
        ValueError
            If ``p`` is not finite.

        """
        if not (math.isfinite(p[0]) and math.isfinite(p[1])):
            raise ValueError(f'CM position ({p[0]!r}, {p[1]!r}) is not finite')
        path = self.path
        last = path.n_segments - 1
        s, e = path.errors(self.segment, p)
        while self.segment < last and self._reached(self.segment, p, s):
            self.segment += 1
            s, e = path.errors(self.segment, p)
        if not self.done and self.segment == last and self._reached(last, p, s):
            self.done = True
        k = self.segment
        theta_ref = float(path.angles[k]) - math.atan(e / self.params.lookahead_distance)
        progress = float(path.starts[k]) + min(max(s, 0.0), float(path.lengths[k]))
        return GuidanceOutput(theta_ref, e, k, s, progress, self.done)


def wrap_angle(a: float) -> float:
    """
    Wrap an angle to [-pi, pi) (as :func:`snake_ros.transport.convert.wrap_angle`).

    Parameters
    ----------
    a : float
        Angle [rad].

    Returns
    -------
    float
        ``a`` plus a multiple of 2 pi, in [-pi, pi) [rad].

    """
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def heading_offset(heading_ref: float, heading: float, k_theta: float, max_offset: float
                   ) -> float:
    """
    Return the gait's heading control phi0 = clip(k_theta wrap(theta_ref - theta_bar), +-bound).

    Parameters
    ----------
    heading_ref, heading : float
        theta_ref and the measured mean link angle theta_bar [rad].
    k_theta : float
        Gain [rad/rad].
    max_offset : float
        Largest |phi0| [rad].

    Returns
    -------
    float
        The joint offset phi0 [rad] of (9); > 0 turns counter-clockwise.

    """
    err = wrap_angle(heading_ref - heading)
    return max(-max_offset, min(max_offset, k_theta * err))


@dataclass
class GuidedRun:
    """
    A guided closed-loop run: trajectory, the guidance's outputs per tick, summary.

    Attributes
    ----------
    snake : SnakeParams
        The robot.
    path : Path
        The path followed.
    params : GuidanceParams
        Look-ahead distance and acceptance radius.
    t : ndarray, shape (K+1,)
        Tick times t_k = k dt [s].
    x : ndarray, shape (K+1, 2N + 4)
        Plant states at t_k.
    cross_track_error, heading_ref, phi0 : ndarray, shape (K+1,)
        e [m], theta_ref [rad] and the commanded phi0 [rad] at each tick (the
        last tick's as if one more period followed).
    segment : ndarray of int, shape (K+1,)
        Active segment at each tick.
    done : ndarray of bool, shape (K+1,)
        The path's end reached at or before each tick.
    wall_time : float
        Wall time of the loop [s].
    meta : dict
        How it was run: method, dt [s], k_theta, max_offset [rad], the gait, and
        the law and tolerances (or the stick-slip step [s]).

    """

    snake: object
    path: Path
    params: GuidanceParams
    t: np.ndarray
    x: np.ndarray
    cross_track_error: np.ndarray
    heading_ref: np.ndarray
    phi0: np.ndarray
    segment: np.ndarray
    done: np.ndarray
    wall_time: float
    meta: dict = field(default_factory=dict)

    @property
    def p(self) -> np.ndarray:
        """CM positions, shape (K+1, 2) [m]."""
        n = self.snake.n_links
        return self.x[:, n:n + 2]


GUIDED_METHODS = ('auto', 'held', 'stick-slip')


def resolve_guided_method(snake: 'SnakeParams', method: str = 'auto') -> str:
    """
    Return the plant method of :func:`run_guided`: 'auto' is stick-slip for exact Coulomb.

    Parameters
    ----------
    snake : SnakeParams
        The robot (its friction model and ``coulomb_eps``).
    method : {'auto', 'held', 'stick-slip'}
        The method asked for.

    Returns
    -------
    str
        ``'held'`` or ``'stick-slip'``.

    Raises
    ------
    ValueError
        For an unknown ``method``.

    """
    if method not in GUIDED_METHODS:
        raise ValueError(f'method must be one of {GUIDED_METHODS}, got {method!r}')
    if method != 'auto':
        return method
    if snake.friction == 'coulomb' and snake.coulomb_eps == 0.0:
        return 'stick-slip'
    return 'held'


def run_guided(path: Path, snake: Optional['SnakeParams'] = None,
               gait: Optional['GaitParams'] = None, gains: Optional['ControllerGains'] = None,
               params: Optional[GuidanceParams] = None, k_theta: float = 0.5,
               max_offset: float = math.radians(30.0), duration: float = 60.0,
               dt: float = 0.01, law: str = 'linearizing', rtol: float = 1e-8,
               atol: float = 1e-10, pd_gains: Optional['PDGains'] = None, method: str = 'held',
               step: float = 2e-3) -> GuidedRun:
    """
    Run the guided closed loop offline, sampled as the node set runs it in lockstep.

    At each t_k = k dt: the LOS guidance of the CM p(t_k) gives theta_ref, the
    heading controller (:func:`heading_offset`) of theta_ref and the mean link
    angle theta_bar(t_k) gives phi0, the gait (9)-(11) at phase omega t_k with
    that phi0 gives the references of [t_k, t_k+1).

    Parameters
    ----------
    path : Path
        The path, in the frame of the CM (the robot starts at rest at the
        origin, straight along +x).
    snake, gait, gains : SnakeParams, GaitParams, ControllerGains, optional
        Defaults: the paper's robot and gait; the gait's phi0 is replaced by the
        heading controller's.
    params : GuidanceParams, optional
        Look-ahead distance and acceptance radius.
    k_theta, max_offset : float
        The heading controller's gain [rad/rad] and bound [rad] (the gait node's
        ``k_theta`` and ``max_offset``; the defaults are ``config/snake_ros.yaml``'s).
    duration, dt : float
        Simulated time [s] (``round(duration / dt)`` periods) and control period [s].
    law : str
        Joint control law of the 'held' method (:class:`snake_ros.core.control.Law`).
    rtol, atol : float
        Tolerances of the 'held' plant integrator within one period (sim_node's defaults).
    pd_gains : PDGains, optional
        Gains of the 'pd' law.
    method : str
        ``'held'``: ``law``'s input at t_k held over the period while the
        complex model is integrated, exactly as sim_node and controller_node
        run in lockstep (:func:`snake_ros.core.simulate.run_held`); ``'stick-slip'``
        (Coulomb friction): law (12) with the partial feedback linearisation in
        continuous time, the joints in closed form over each period, the
        unactuated coordinates by stick-slip time-stepping with exact sticking
        at ``step`` (as ``run_complex(method='stick-slip')``, restarted at every
        t_k with the new phi0); ``'auto'``: :func:`resolve_guided_method`.
    step : float
        Time step h [s] of the stick-slip method (rounded down to dt / an integer).

    Returns
    -------
    GuidedRun

    Raises
    ------
    ValueError
        For a ``dt``, ``duration`` or ``step`` that is not finite and positive, or
        the stick-slip method without Coulomb friction.
    FloatingPointError
        If a stick-slip period fails.

    """
    from . import kernels
    from .params import ControllerGains, GaitParams, SnakeParams

    snake = snake or SnakeParams()
    gait = gait or GaitParams()
    gains = gains or ControllerGains()
    params = params or GuidanceParams()
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f'dt must be a finite number > 0, got {dt!r}')
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f'duration must be a finite number > 0, got {duration!r}')
    method = resolve_guided_method(snake, method)
    if method == 'stick-slip' and snake.friction != 'coulomb':
        raise ValueError('the stick-slip method is for Coulomb friction only')
    if method == 'stick-slip' and not (math.isfinite(step) and 0 < step <= dt):
        raise ValueError(f'step must be in (0, dt], got {step!r}')
    guidance = LOSGuidance(path, params)
    steps = int(round(float(duration) / float(dt)))
    n = snake.n_links
    ts = np.arange(steps + 1) * float(dt)
    xs = np.empty((steps + 1, 2 * n + 4))
    out = np.empty((steps + 1, 3))
    segments = np.empty(steps + 1, dtype=int)
    done = np.empty(steps + 1, dtype=bool)
    if method == 'held':
        advance = _held_stepper(snake, gait, gains, law, rtol, atol, pd_gains, dt, xs[0])
    else:
        advance = _stick_slip_stepper(snake, gait, gains, dt, step, xs[0])
    t0 = time.perf_counter()
    for k in range(steps + 1):
        x = xs[k]
        g = guidance.update((x[n], x[n + 1]))
        phi0 = heading_offset(g.heading_ref, kernels.mean_heading(x, n), k_theta, max_offset)
        out[k] = g.cross_track_error, g.heading_ref, phi0
        segments[k] = g.segment
        done[k] = g.done
        if k < steps:
            xs[k + 1] = advance(k, ts[k], x, phi0)
    wall = time.perf_counter() - t0
    meta = dict(method=method, dt=float(dt), k_theta=float(k_theta), max_offset=float(max_offset),
                gait=gait.to_dict())
    if method == 'held':
        meta.update(law=law, rtol=float(rtol), atol=float(atol))
    else:
        meta.update(law='linearizing, continuous', step=float(dt) / math.ceil(dt / step - 1e-9))
    return GuidedRun(snake, path, params, ts, xs, out[:, 0].copy(), out[:, 1].copy(),
                     out[:, 2].copy(), segments, done, wall, meta=meta)


def _held_stepper(snake, gait, gains, law, rtol, atol, pd_gains, dt, x0):
    """Prepare the 'held' method (x0 := initial state); return advance(k, t, x, phi0)."""
    from .control import Law
    from .gait import references
    from .plant import Plant

    plant = Plant(snake, rtol=rtol, atol=atol)
    evaluate = Law(law, snake, gains=gains, pd_gains=pd_gains)
    x0[:] = plant.initial_state()
    n = snake.n_links

    def advance(k, t, x, phi0):
        u = evaluate(x, references(gait.omega * t, n, gait.replace(phi0=phi0)))
        return plant.step(x, u, dt, t=t)
    return advance


def _stick_slip_stepper(snake, gait, gains, dt, step, x0):
    """Prepare the 'stick-slip' method (:func:`run_guided`); return advance(k, t, x, phi0)."""
    from . import kernels
    from .gait import joint_offsets
    from .matrices import matrices

    n = snake.n_links
    data = kernels.reduced_data(snake, gait, gains)
    par, vec = data[0], data[4]
    off = joint_offsets(n, gait.delta)
    dbar = matrices(n).Dbar
    joints = np.zeros((3, n - 1))  # phi, phi', phi'' at t_k (at rest, straight)
    y = np.zeros(6)               # theta_bar, p_x, p_y and their rates
    no_samples = np.empty(0)
    x0[:] = 0.0

    def advance(k, t, x, phi0):
        phi, phid, phidd = joints
        par[kernels.P_PHI0] = phi0
        vec[0] = gait.omega * t + off  # the gait's phase at t_k: tau = 0 of this period
        vec[1] = gait.alpha * np.sin(vec[0]) + phi0 - phi   # e(t_k) = phi_ref - phi
        vec[2] = gait.alpha * gait.omega * np.cos(vec[0]) - phid
        y[:], _, stats = kernels.stick_slip_integrate(0.0, y, float(dt), float(step),
                                                      no_samples, data, 1e-10)
        if stats[3] != 0 or not np.all(np.isfinite(y)):
            raise FloatingPointError(f'stick-slip step failed at t = {t:.6g} s')
        kernels.closed_loop_joint_state(float(dt), par, vec[0], vec[1], vec[2], phi, phid,
                                        phidd)
        x_next = np.empty(2 * n + 4)
        x_next[:n] = y[0] - dbar @ phi
        x_next[n:n + 2] = y[1:3]
        x_next[n + 2:2 * n + 2] = y[3] - dbar @ phid
        x_next[2 * n + 2:] = y[4:6]
        return x_next
    return advance


def settling(t: ArrayLike, e: ArrayLike, threshold: float) -> dict:
    """
    Settling time and residual oscillation of a cross-track error signal.

    Parameters
    ----------
    t, e : array_like, shape (k,)
        Times [s] and cross-track errors [m].
    threshold : float
        |e| bound [m].

    Returns
    -------
    dict
        ``settling_time`` [s]: the first sample time after which |e| stays
        below ``threshold`` to the end (None if the last sample is not below
        it); ``rms`` and ``peak`` [m]: RMS and largest |e| from then on;
        ``late_peak`` [m]: the largest |e| over the second half of that
        window (the residual oscillation without the tail of the approach);
        None without settling; ``threshold`` [m].

    """
    t = np.asarray(t, float)
    e = np.abs(np.asarray(e, float))
    above = np.nonzero(~(e < threshold))[0]
    if len(e) == 0 or (len(above) and above[-1] == len(e) - 1):
        return dict(threshold=float(threshold), settling_time=None, rms=None, peak=None,
                    late_peak=None)
    first = 0 if len(above) == 0 else int(above[-1]) + 1
    tail = e[first:]
    return dict(threshold=float(threshold), settling_time=float(t[first]),
                rms=float(np.sqrt(np.mean(tail * tail))), peak=float(tail.max()),
                late_peak=float(tail[len(tail) // 2:].max()))
