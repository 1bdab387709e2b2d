"""
Self-collision of the body: the smallest distance between non-adjacent links.

The model has no contact between links, so a gait whose body crosses itself runs as
if it could. This module measures how close the body comes to itself, with the links
as straight segments of length L (their centre lines), joint i joining links i and
i + 1 (link 1 the tail). Adjacent links share a joint, so only pairs (i, j) with
j >= i + 2 count.

* :func:`reference_clearance`: over a gait cycle of the reference shape, the joint
  angles of (9), phi_i = alpha sin(psi + (i - 1) delta) + phi0, for psi in [0, 2 pi).
  The distance depends only on the body's shape (not on where it is), so the shape is
  built from link 1 at the origin along +x. The minimum over psi is found by a
  certified branch and bound (:func:`_clearance_bound`), not by sampling alone: it is
  the global minimum to within max(``tol``, ``rtol`` distance) (defaults 1 micrometre
  and 0.1 %), and the bound it reaches is returned with it.
* :func:`run_clearance`: over the samples of a simulated run (link angles and CM
  positions over time); sampled, so it is the minimum over those samples.

A distance of 0 means two links touch or cross (``crosses``). With a body of width w
(each link a capsule of diameter w around its centre line) two links collide when
their centre lines come closer than w: ``collides`` = distance < ``body_width`` (or
the links cross, which with w = 0 is the only collision).

Default body width
------------------
The paper's robot has no width: its links are uniform rods (J = m L^2 / 12 exactly),
so it gives none. ``BODY_WIDTH`` = 0.051 m is the diameter of a physical snake robot
of the same build (a chain of identical one-joint modules), the CMU SEA Snake (5.1 cm
diameter, 6.4 cm module length; specification at
https://www.wevolver.com/specs/sea.snake). Set ``body_width`` for another robot; 0
makes a collision the same as a crossing.

Resolution in psi
-----------------
For links i < j, in the frame of link i a point of link j moves with the joints i ..
j - 1 only; |dphi_k / dpsi| <= alpha, so the point moves at most
L alpha (j - i)(j - i + 1) / 2 per radian of psi (a sum of lever arms at most L,
2L, ...). Their distance is therefore Lipschitz in psi with that constant
Lambda_ij, and on an interval of half width h around psi_m it is at least
d_ij(psi_m) - Lambda_ij h. The branch and bound starts from 64 intervals, halves every
interval whose bound can still beat the best distance found by more than the accuracy
and drops the others; so no sampling resolution has to be guessed. With phi0 = 0 the
shape at psi + pi is the mirror image of that at psi, so [0, pi) is searched. While
every |phi_k| <= pi/2 the links k and k + 2 are exactly L apart at every psi (both
open away from link k + 1); that flat minimum is taken exactly instead of searched.
"""

from dataclasses import dataclass
import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import minimize_scalar

if TYPE_CHECKING:  # the annotations only: importing simulate loads numba
    from .params import GaitParams, SnakeParams
    from .simulate import RunResult

BODY_WIDTH = 0.051
"""Default body width [m]: the CMU SEA Snake's diameter (see the module docstring)."""

CLEARANCE_TOL = 1e-6
"""Default absolute accuracy [m] of :func:`reference_clearance`'s minimum over psi."""

MAX_SHAPES = 200_000
"""Most shapes one search evaluates (about a second); beyond, the bound is returned as is."""

CLEARANCE_RTOL = 1e-3
"""Default relative accuracy of :func:`reference_clearance`'s minimum over psi."""


@dataclass(frozen=True)
class Clearance:
    """
    The smallest distance between non-adjacent links and where it occurs.

    Attributes
    ----------
    distance : float
        Smallest distance between the centre lines of two non-adjacent links [m].
    crosses : bool
        True if two non-adjacent links touch or cross (distance 0).
    collides : bool
        True if the links cross or ``distance < body_width``.
    body_width : float
        Body width used for ``collides`` [m].
    links : tuple of int
        The two links (1-based, tail = 1) at the smallest distance.
    at : float
        Where: the gait phase psi [rad] for the reference shape, the time [s] for a run.
    tol : float
        Accuracy of ``distance`` [m]: the true minimum is in [distance - tol, distance]
        (reference shape); 0 for a run (the minimum over its samples).

    """

    distance: float
    crosses: bool
    collides: bool
    body_width: float
    links: tuple[int, ...]
    at: float
    tol: float

    def to_dict(self) -> dict:
        """
        Return a JSON-friendly dict (SI units, radians or seconds for ``at``).

        Returns
        -------
        dict
            ``min_distance`` [m] (the field ``distance``), ``crosses``, ``collides``,
            ``body_width`` [m], ``links`` (a list), ``at`` (psi [rad] or t [s]) and
            ``tol`` [m]; infinite and NaN values are kept as they are.

        """
        return dict(min_distance=self.distance, crosses=self.crosses, collides=self.collides,
                    body_width=self.body_width, links=list(self.links), at=self.at,
                    tol=self.tol)


def check_body_width(body_width: float) -> float:
    """
    Return ``body_width`` as a float; raise ValueError unless finite and >= 0 [m].

    Parameters
    ----------
    body_width : float
        Body width w [m] (the diameter of the links' capsules).

    Returns
    -------
    float
        ``body_width`` as a float [m].

    Raises
    ------
    ValueError
        If it is negative, NaN or infinite.

    """
    w = float(body_width)
    if not (math.isfinite(w) and w >= 0.0):
        raise ValueError(f'body_width must be a finite number >= 0 [m], got {body_width!r}')
    return w


def nonadjacent_pairs(n_links: int) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the link pairs (i, j), 0-based, with j >= i + 2.

    Parameters
    ----------
    n_links : int
        Number of links N.

    Returns
    -------
    i, j : ndarray of int, shape ((N - 1)(N - 2) / 2,)
        The pairs in row-major order (i increasing, then j); empty for N < 3.

    """
    i, j = np.triu_indices(int(n_links), k=2)
    return i, j


def chain_points(phi: ArrayLike, link_length: float) -> np.ndarray:
    """
    Joint and end points of the body with joint angles ``phi``, link 1 from the origin.

    Parameters
    ----------
    phi : ndarray, shape (..., N - 1)
        Joint angles phi_i = theta_{i+1} - theta_i [rad] (counter-clockwise positive).
    link_length : float
        Full link length L [m].

    Returns
    -------
    ndarray, shape (..., N + 1, 2)
        Point k [m] is the start of link k + 1 (tail tip first, at the origin), point N
        the head tip; theta_1 = 0, so link 1 lies along +x.

    """
    phi = np.asarray(phi, float)
    theta = np.concatenate([np.zeros(phi.shape[:-1] + (1,)), np.cumsum(phi, axis=-1)], axis=-1)
    steps = link_length * np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    pts = np.zeros(phi.shape[:-1] + (phi.shape[-1] + 2, 2))
    pts[..., 1:, :] = np.cumsum(steps, axis=-2)
    return pts


def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


def _point_segment(px, py, ax, ay, bx, by):
    """Distance from points p to segments ab (broadcast); a == b allowed."""
    dx, dy = bx - ax, by - ay
    den = dx * dx + dy * dy
    with np.errstate(invalid='ignore', divide='ignore'):
        s = np.where(den > 0.0, ((px - ax) * dx + (py - ay) * dy) / den, 0.0)
    s = np.clip(s, 0.0, 1.0)
    return np.hypot(px - (ax + s * dx), py - (ay + s * dy))


def segment_distance(p0: ArrayLike, p1: ArrayLike, q0: ArrayLike,
                     q1: ArrayLike) -> np.ndarray:
    """
    Exact distance between the 2-D segments p0p1 and q0q1 (0 if they touch or cross).

    Parameters
    ----------
    p0, p1, q0, q1 : ndarray, shape (..., 2)
        End points [m]; broadcast against each other.

    Returns
    -------
    ndarray, shape (...)
        The distance [m]: 0 when the segments intersect (orientation test), else the
        smallest of the four end-point-to-segment distances (in 2-D the closest points
        of two disjoint segments include an end point).

    """
    p0, p1, q0, q1 = (np.asarray(a, float) for a in (p0, p1, q0, q1))
    ax, ay, bx, by = p0[..., 0], p0[..., 1], p1[..., 0], p1[..., 1]
    cx, cy, dx, dy = q0[..., 0], q0[..., 1], q1[..., 0], q1[..., 1]
    d1 = _cross(bx - ax, by - ay, cx - ax, cy - ay)
    d2 = _cross(bx - ax, by - ay, dx - ax, dy - ay)
    d3 = _cross(dx - cx, dy - cy, ax - cx, ay - cy)
    d4 = _cross(dx - cx, dy - cy, bx - cx, by - cy)
    proper = (d1 * d2 < 0.0) & (d3 * d4 < 0.0)
    dist = np.minimum(
        np.minimum(_point_segment(ax, ay, cx, cy, dx, dy), _point_segment(bx, by, cx, cy, dx, dy)),
        np.minimum(_point_segment(cx, cy, ax, ay, bx, by), _point_segment(dx, dy, ax, ay, bx, by)))
    return np.where(proper, 0.0, dist)


def pair_distances(points: np.ndarray,
                   pairs: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """
    Distances between the non-adjacent links of bodies given by their chain points.

    Parameters
    ----------
    points : ndarray, shape (..., N + 1, 2)
        Joint and end points (:func:`chain_points` or :func:`body_points`) [m].
    pairs : tuple of ndarray, optional
        (i, j) link pairs, 0-based, each of shape (P,); default
        :func:`nonadjacent_pairs` (P = (N - 1)(N - 2) / 2).

    Returns
    -------
    ndarray, shape (..., P)
        Distance of every pair between the links' centre lines [m]
        (:func:`segment_distance`).

    """
    n = points.shape[-2] - 1
    i, j = nonadjacent_pairs(n) if pairs is None else pairs
    return segment_distance(points[..., i, :], points[..., i + 1, :],
                            points[..., j, :], points[..., j + 1, :])


def reference_joint_angles(psi: ArrayLike, n_links: int, alpha: float, delta: float,
                           phi0: float = 0.0) -> np.ndarray:
    """
    Return the joint references (9) at the gait phases ``psi``.

    Parameters
    ----------
    psi : float or ndarray, shape (k,)
        Gait phases psi = omega t [rad].
    n_links : int
        Number of links N.
    alpha, delta, phi0 : float
        Amplitude, phase shift and offset of (9) [rad].

    Returns
    -------
    ndarray, shape (k, N - 1)
        phi_ref,i = alpha sin(psi + (i - 1) delta) + phi0 [rad], i = 1 .. N - 1 (k = 1
        for a scalar ``psi``).

    """
    off = np.arange(int(n_links) - 1) * float(delta)
    return float(alpha) * np.sin(np.add.outer(np.atleast_1d(np.asarray(psi, float)), off)) \
        + float(phi0)


def _clearance_bound(n_links, link_length, alpha, delta, phi0, tol, rtol, width):
    """
    Branch and bound for min over psi of the smallest non-adjacent link distance.

    An interval of half width h around psi_m has the bound min_ij d_ij(psi_m) -
    Lambda_ij h; it is halved while that bound is below best - max(tol, rtol best)
    (best: the smallest distance evaluated so far) and dropped otherwise. With
    ``width`` >= 0 only whether the minimum is below ``width`` is decided: intervals
    whose bound is at least ``width`` are dropped too, and the search stops at the first
    distance below ``width``. It always stops at 0, as nothing is smaller.

    Returns
    -------
    tuple
        (distance, its psi, its links (i, j) 1-based, lower bound of the minimum,
        shapes evaluated).

    """
    i, j = nonadjacent_pairs(n_links)
    best, best_psi, best_pair, shapes = math.inf, 0.0, (1, 3), 0
    if abs(alpha) + abs(phi0) <= 0.5 * math.pi:
        # every |phi_k| <= pi/2: links k and k + 2 open away from link k + 1 at both of
        # its joints, so their distance is the length of link k + 1, L, at every psi
        # (a flat minimum that bisection could never drop): taken exactly, not searched
        best = float(link_length)
        sel = j - i > 2
        i, j = i[sel], j[sel]
        if not sel.any():
            return best, best_psi, best_pair, best, shapes
    gap = (j - i).astype(float)
    lip = link_length * abs(alpha) * gap * (gap + 1.0) / 2.0  # Lambda_ij [m/rad]
    span = math.pi if phi0 == 0.0 else 2.0 * math.pi
    m0 = 64
    h = 0.5 * span / m0  # half width of the intervals
    centres = (np.arange(m0) + 0.5) * (span / m0)
    bound = math.inf  # smallest lower bound of the intervals dropped
    while centres.size:
        if shapes + centres.size > MAX_SHAPES:
            # a body that is no gait (an amplitude of many radians): give up refining; the
            # bound of what is left says how little is known
            lower = (pair_distances(chain_points(reference_joint_angles(
                centres, n_links, alpha, delta, phi0), link_length), (i, j)) - lip * h)
            bound = min(bound, float(lower.min()))
            break
        pts = chain_points(reference_joint_angles(centres, n_links, alpha, delta, phi0),
                           link_length)
        d = pair_distances(pts, (i, j))  # (k, P)
        shapes += centres.size
        k = int(np.argmin(d.min(axis=1)))
        p = int(np.argmin(d[k]))
        if d[k, p] < best:
            best, best_psi, best_pair = float(d[k, p]), float(centres[k]), (
                int(i[p]) + 1, int(j[p]) + 1)
        lower = (d - lip * h).min(axis=1)
        if best == 0.0 or best < width:
            bound = min(bound, float(lower.min()))
            break
        keep = lower < best - max(tol, rtol * best)
        if width >= 0.0:
            keep &= lower < width
        if not keep.all():
            bound = min(bound, float(lower[~keep].min()))
        h *= 0.5
        c = centres[keep]
        centres = np.concatenate([c - h, c + h])
    if width < 0.0 and 0.0 < best < math.inf and shapes:
        # polish the value (the bound stays): Brent on the smallest distance near best_psi
        def smallest(psi):
            pts = chain_points(reference_joint_angles(psi, n_links, alpha, delta, phi0),
                               link_length)
            return float(pair_distances(pts, (i, j)).min())
        res = minimize_scalar(smallest, bounds=(best_psi - 4.0 * h, best_psi + 4.0 * h),
                              method='bounded', options=dict(xatol=1e-12))
        if res.fun < best:
            d = pair_distances(chain_points(reference_joint_angles(
                res.x, n_links, alpha, delta, phi0), link_length), (i, j))[0]
            p = int(np.argmin(d))
            best, best_psi, best_pair = float(d[p]), float(res.x), (int(i[p]) + 1,
                                                                    int(j[p]) + 1)
    return best, best_psi, best_pair, min(max(bound, 0.0), best), shapes


def reference_clearance(n_links: int, link_length: float, alpha: float, delta: float,
                        phi0: float = 0.0, body_width: float = BODY_WIDTH,
                        tol: float = CLEARANCE_TOL, rtol: float = CLEARANCE_RTOL,
                        decide_only: bool = False) -> Clearance:
    """
    Smallest distance between non-adjacent links over a gait cycle of the reference shape.

    The shape is that of the joint references (9) (:func:`reference_joint_angles`) for
    psi in [0, 2 pi); see the module docstring for the branch and bound.

    Parameters
    ----------
    n_links : int
        Number of links N.
    link_length : float
        Full link length L [m].
    alpha, delta, phi0 : float
        Gait amplitude, phase shift and offset of (9) [rad].
    body_width : float
        Body width w [m] for ``collides``; default :data:`BODY_WIDTH`.
    tol, rtol : float
        Absolute [m] (> 0) and relative (>= 0) accuracy: intervals of psi are refined
        until none can hold a distance more than max(tol, rtol distance) below the
        smallest one found.
    decide_only : bool
        Only decide ``collides``: intervals that cannot come closer than ``body_width``
        are not refined, and the search stops at the first distance below it. Then
        ``distance`` is only an upper bound of the minimum (``tol`` says how loose).

    Returns
    -------
    Clearance
        ``at`` is the gait phase psi [rad] of the smallest distance; the true minimum
        over the cycle is in [distance - tol, distance] (``tol`` as computed by the
        branch and bound, 0 when the links cross). For N < 3 (no non-adjacent pair)
        ``distance`` is inf and ``links`` ().

    Raises
    ------
    ValueError
        If ``body_width``, ``tol`` or ``rtol`` is out of range, or ``link_length``,
        ``alpha``, ``delta`` or ``phi0`` is not finite.

    """
    n = int(n_links)
    w = check_body_width(body_width)
    if not (math.isfinite(tol) and tol > 0.0):
        raise ValueError(f'tol must be a finite number > 0, got {tol!r}')
    if not (math.isfinite(rtol) and rtol >= 0.0):
        raise ValueError(f'rtol must be a finite number >= 0, got {rtol!r}')
    for name, v in (('link_length', link_length), ('alpha', alpha), ('delta', delta),
                    ('phi0', phi0)):
        if not math.isfinite(v):
            raise ValueError(f'{name} must be finite, got {v!r}')
    if n < 3:  # no non-adjacent pair
        return Clearance(math.inf, False, False, w, (), 0.0, 0.0)
    d, psi, links, lower, _ = _clearance_bound(n, float(link_length), float(alpha),
                                               float(delta), float(phi0), float(tol),
                                               float(rtol), w if decide_only else -1.0)
    return Clearance(distance=d, crosses=d == 0.0, collides=d == 0.0 or d < w, body_width=w,
                     links=links, at=psi, tol=d - lower)


def gait_clearance(snake: 'SnakeParams', gait: 'GaitParams', body_width: float = BODY_WIDTH,
                   decide_only: bool = False) -> Clearance:
    """
    Return :func:`reference_clearance` of a :class:`SnakeParams` and a :class:`GaitParams`.

    Parameters
    ----------
    snake : SnakeParams
        The robot: N (``n_links``) and L (``link_length``) [m].
    gait : GaitParams
        The gait (9): ``alpha``, ``delta``, ``phi0`` [rad] (omega does not change the
        shape).
    body_width : float
        Body width w [m] for ``collides``.
    decide_only : bool
        As in :func:`reference_clearance`.

    Returns
    -------
    Clearance
        ``at`` is the gait phase psi [rad] of the smallest distance.

    """
    return reference_clearance(snake.n_links, snake.link_length, gait.alpha, gait.delta,
                               gait.phi0, body_width=body_width, decide_only=decide_only)


def body_points(theta: ArrayLike, p: ArrayLike, link_length: float) -> np.ndarray:
    """
    Joint and end points of simulated bodies from link angles and CM positions.

    Parameters
    ----------
    theta : ndarray, shape (k, N)
        Absolute link angles theta_i to the x axis [rad], counter-clockwise positive.
    p : ndarray, shape (k, 2)
        CM (p_x, p_y) of the whole robot [m].
    link_length : float
        Full link length L [m].

    Returns
    -------
    ndarray, shape (k, N + 1, 2)
        Point j [m] is the start of link j + 1 (tail tip first), point N the head tip;
        placed so that the mean of the link centres is p (links of equal mass), as in
        the kinematics of (4).

    """
    theta = np.atleast_2d(np.asarray(theta, float))
    p = np.atleast_2d(np.asarray(p, float))
    steps = link_length * np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    pts = np.zeros((theta.shape[0], theta.shape[1] + 1, 2))
    pts[:, 1:, :] = np.cumsum(steps, axis=1)
    # shift so that the mean of the link CMs is p (all links have the same mass)
    cms = 0.5 * (pts[:, :-1, :] + pts[:, 1:, :])
    return pts + (p - cms.mean(axis=1))[:, None, :]


def run_clearance(result: 'RunResult', body_width: float = BODY_WIDTH,
                  after: float = 0.0) -> Clearance:
    """
    Smallest distance between non-adjacent links over the samples of a simulated run.

    Parameters
    ----------
    result : RunResult
        A complex-model run (:func:`snake_ros.core.simulate.run_complex`).
    body_width : float
        Body width w [m] for ``collides``.
    after : float
        Only samples with t >= ``after`` [s].

    Returns
    -------
    Clearance
        ``at`` is the time [s] of the smallest distance; ``tol`` 0 (sampled). For N < 3
        or no sample after ``after``: ``distance`` inf, ``at`` NaN.

    """
    w = check_body_width(body_width)
    sel = result.t >= after
    if result.n < 3 or not sel.any():
        return Clearance(math.inf, False, False, w, (), float('nan'), 0.0)
    return trajectory_clearance(result.t[sel], result.theta[sel], result.p[sel],
                                result.snake.link_length, w)


def trajectory_clearance(t: ArrayLike, theta: ArrayLike, p: ArrayLike, link_length: float,
                         body_width: float = BODY_WIDTH) -> Clearance:
    """
    Return :func:`run_clearance` from arrays: times (k,), link angles (k, N), CM (k, 2).

    Parameters
    ----------
    t : ndarray, shape (k,)
        Sample times [s].
    theta : ndarray, shape (k, N)
        Absolute link angles [rad] (as in :func:`body_points`).
    p : ndarray, shape (k, 2)
        CM of the robot [m].
    link_length : float
        Full link length L [m].
    body_width : float
        Body width w [m] for ``collides``.

    Returns
    -------
    Clearance
        The smallest distance over the samples; ``at`` its time [s], ``tol`` 0. For
        N < 3: ``distance`` inf, ``at`` NaN.

    """
    w = check_body_width(body_width)
    pts = body_points(theta, p, link_length)
    n = pts.shape[1] - 1
    if n < 3:
        return Clearance(math.inf, False, False, w, (), float('nan'), 0.0)
    d = pair_distances(pts)
    k = int(np.argmin(d.min(axis=1)))
    q = int(np.argmin(d[k]))
    i, j = nonadjacent_pairs(n)
    dist = float(d[k, q])
    return Clearance(distance=dist, crosses=dist == 0.0, collides=dist == 0.0 or dist < w,
                     body_width=w, links=(int(i[q]) + 1, int(j[q]) + 1),
                     at=float(np.asarray(t)[k]), tol=0.0)


def gait_verdict(n_links: int, link_length: float, alpha: float, delta: float,
                 phi0: float = 0.0, body_width: float = BODY_WIDTH) -> dict:
    """
    Decide whether the reference shape collides and whether it crosses itself (fast).

    Both are decided by :func:`reference_clearance` with ``decide_only`` and no relative
    slack, so a gait is called collision-free only when no phase of its cycle comes
    closer than ``body_width`` (to 1 micrometre), and crossing only when two links are
    found to intersect. Fast enough for a parameter callback (a few milliseconds for
    N = 10).

    Parameters
    ----------
    n_links : int
        Number of links N.
    link_length : float
        Full link length L [m].
    alpha, delta, phi0 : float
        Gait amplitude, phase shift and offset of (9) [rad].
    body_width : float
        Body width w [m]; 0 makes ``collides`` the same as ``crosses``.

    Returns
    -------
    dict
        ``collides``, ``crosses`` (bool), ``body_width`` [m], ``links`` (1-based pair
        of the closest or crossing links found; () for N < 3) and ``at`` (its gait
        phase [rad]).

    """
    w = check_body_width(body_width)
    args = (int(n_links), float(link_length), float(alpha), float(delta), float(phi0))
    c = reference_clearance(*args, body_width=w, rtol=0.0, decide_only=True)
    collides = bool(c.collides or c.distance - c.tol < w)
    crosses = c.crosses
    if collides and not crosses:
        d = reference_clearance(*args, body_width=0.0, rtol=0.0, decide_only=True)
        crosses = d.crosses
        if crosses:
            c = d
    return dict(collides=collides, crosses=bool(crosses), body_width=w, links=list(c.links),
                at=float(c.at))


def crosses_itself(n_links: int, link_length: float, alpha: float, delta: float,
                   phi0: float = 0.0) -> bool:
    """
    Whether the reference shape of the gait crosses itself in its cycle (decided).

    Parameters
    ----------
    n_links : int
        Number of links N.
    link_length : float
        Full link length L [m].
    alpha, delta, phi0 : float
        Gait amplitude, phase shift and offset of (9) [rad].

    Returns
    -------
    bool
        ``crosses`` of :func:`gait_verdict` with ``body_width`` 0.

    """
    return gait_verdict(n_links, link_length, alpha, delta, phi0, body_width=0.0)['crosses']


def run_summary(result: 'RunResult', body_width: float = BODY_WIDTH) -> dict:
    """
    Self-collision of a complex-model run: its gait's reference shape and its bodies.

    Parameters
    ----------
    result : RunResult
        From :func:`snake_ros.core.simulate.run_complex`.
    body_width : float
        Body width w [m] for ``collides``.

    Returns
    -------
    dict
        ``reference``: :meth:`Clearance.to_dict` over the gait cycle (``at``: psi
        [rad]); ``simulated``: over the run's samples (``at``: t [s]). Infinite
        distances (N < 3) as None.

    """
    ref = gait_clearance(result.snake, result.gait, body_width=body_width).to_dict()
    sim = run_clearance(result, body_width=body_width).to_dict()
    for d in (ref, sim):
        if not math.isfinite(d['min_distance']):
            d['min_distance'] = None
        if not math.isfinite(d['at']):
            d['at'] = None
    return dict(reference=ref, simulated=sim)
