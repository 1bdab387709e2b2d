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
- theta_bar), +-max_offset), is :func:`heading_offset`;
:func:`snake_ros.core.guided_run.run_guided` is the sampled closed loop the node set
runs in lockstep (guidance, gait, controller, plant), offline, and :func:`settling`
measures how its cross-track error settles.

Sign conventions: REP 103 (x forward, angles counter-clockwise), SI units and
radians; paths are in the frame of the CM pose.
"""

from dataclasses import dataclass, field
import math
import os
from typing import Optional, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike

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
    Wrap an angle to [-pi, pi) (``snake_ros.transport.convert.wrap_angle`` is this one).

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
