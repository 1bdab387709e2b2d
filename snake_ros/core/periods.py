"""
Gait periods and the averages over them: one definition for the demo, the monitor, analyze.

* the **gait period** is P = 2 pi / omega [s] of the gait (9) (:func:`gait_period`);
* **the last k periods** of a record that ends at t_end are the window
  [t_end - k P, t_end] (:func:`last_periods`), whatever the record's start; a record
  shorter than k P has none;
* the **average over a window** [t_a, t_b] (:func:`window_average`) is the measured
  counterpart of the cycle averages (v_t, v_n, v_theta) of the averaged system (23)
  that (28a)-(28c) predict: the CM displacement p(t_b) - p(t_a) divided by t_b - t_a
  (the chord of (30) over the window, per second), split along and normal to the mean
  heading over the window, and the heading change divided by t_b - t_a;
* the **last-period average** (:func:`last_period_average`) is that average over the
  last period, the figure the demo prints, the monitor reports in its summary and
  ``snake-ros analyze`` gives as ``last_period``;
* :func:`period_averages` lists the consecutive whole periods from a start time (the
  monitor's ``monitor/period`` stream starts at its first pose, analyze's list after
  the controller's transient).

p and the heading at t_a and t_b are interpolated linearly between the samples, so the
averages do not depend on where the samples fall; the mean heading is the mean of the
samples inside the window. The same samples give the same figures to rounding, live or
from a log.

Pure Python and numpy, no ROS. Units: s, m, rad; v_n > 0 to the left of the heading,
turning rates counter-clockwise positive (REP 103).
"""

import math

import numpy as np
from numpy.typing import ArrayLike


def gait_period(omega: float) -> float:
    """
    Return the gait period P = 2 pi / omega [s] of the gait (9).

    Parameters
    ----------
    omega : float
        Angular frequency omega of (9) [rad/s], finite and > 0.

    Returns
    -------
    float
        P = 2 pi / omega [s], the time in which the phase omega t + (i - 1) delta of
        every joint advances by one cycle.

    Raises
    ------
    ValueError
        If ``omega`` is not finite or not > 0.

    """
    omega = float(omega)
    if not (math.isfinite(omega) and omega > 0.0):
        raise ValueError(f'omega must be a finite number > 0, got {omega!r}')
    return 2.0 * math.pi / omega


def last_periods(t_end: float, omega: float, count: int = 1) -> tuple[float, float]:
    """
    Return the window (start, end) [s] of the last ``count`` gait periods before ``t_end``.

    Parameters
    ----------
    t_end : float
        End of the record [s].
    omega : float
        Gait frequency omega of (9) [rad/s], > 0.
    count : int
        Number of whole periods k, >= 1.

    Returns
    -------
    tuple of float
        (t_end - k P, t_end) [s] with P = 2 pi / omega (:func:`gait_period`); the start
        may lie before the record's first sample (the caller checks).

    Raises
    ------
    ValueError
        If ``count`` < 1 or ``omega`` is not a finite number > 0.

    """
    if int(count) < 1:
        raise ValueError(f'count must be >= 1, got {count!r}')
    return float(t_end) - int(count) * gait_period(omega), float(t_end)


def window_average(t: ArrayLike, p: ArrayLike, heading: ArrayLike, start: float,
                   end: float) -> tuple[float, float, float]:
    """
    Return the average (v_t, v_n, turn_rate) over the window [start, end].

    The measured counterpart of the averaged velocities (v_t, v_n, v_theta) of (23)
    whose equilibrium (28a)-(28c) gives; its speed hypot(v_t, v_n) is the chord velocity
    (30) over the window.

    Parameters
    ----------
    t : ndarray, shape (k,)
        Sample times [s], increasing, with t[0] <= start < end <= t[-1].
    p : ndarray, shape (k, 2)
        CM positions [m].
    heading : ndarray, shape (k,)
        Heading [rad], unwrapped (no jumps of 2 pi between samples).
    start, end : float
        The window [s].

    Returns
    -------
    tuple of float
        v_t, v_n [m/s]: (p(end) - p(start)) / (end - start) projected on the mean heading
        over the window and on its left normal (v_n > 0 to the left); turn_rate [rad/s]:
        (heading(end) - heading(start)) / (end - start), counter-clockwise positive.

    Raises
    ------
    ValueError
        If the window is empty or not inside the samples.

    """
    t = np.asarray(t, dtype=float)
    start, end = float(start), float(end)
    if not end > start:
        raise ValueError(f'empty window [{start!r}, {end!r}]')
    if t.size < 2 or start < t[0] - 1e-9 or end > t[-1] + 1e-9:
        raise ValueError(f'window [{start:.6g}, {end:.6g}] s is not inside the samples '
                         f'[{t[0]:.6g}, {t[-1]:.6g}] s' if t.size else 'no samples')
    p = np.asarray(p, dtype=float)
    heading = np.asarray(heading, dtype=float)
    dx = np.interp(end, t, p[:, 0]) - np.interp(start, t, p[:, 0])
    dy = np.interp(end, t, p[:, 1]) - np.interp(start, t, p[:, 1])
    hs, he = np.interp(start, t, heading), np.interp(end, t, heading)
    sel = (t >= start) & (t <= end)
    hbar = float(np.mean(heading[sel])) if np.any(sel) else 0.5 * (hs + he)
    c, s = math.cos(hbar), math.sin(hbar)
    duration = end - start
    return (float(c * dx + s * dy) / duration, float(-s * dx + c * dy) / duration,
            float(he - hs) / duration)


def last_period_average(t: ArrayLike, p: ArrayLike, heading: ArrayLike, omega: float,
                        count: int = 1) -> dict | None:
    """
    Return the average over the last ``count`` gait periods of a record, or None.

    Parameters
    ----------
    t, p, heading : ndarray, shapes (k,), (k, 2), (k,)
        As in :func:`window_average` (times [s], CM positions [m], unwrapped heading
        [rad]); the record ends at t[-1].
    omega : float
        Gait frequency omega of (9) [rad/s], > 0.
    count : int
        Number of whole periods, >= 1.

    Returns
    -------
    dict or None
        ``t_start``, ``t_end`` [s] (:func:`last_periods` of t[-1]), ``v_t``, ``v_n``
        [m/s], ``turn_rate`` [rad/s] (:func:`window_average`); None when the record is
        shorter than ``count`` periods.

    """
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return None
    start, end = last_periods(t[-1], omega, count)
    if start < t[0] - 1e-9:
        return None
    v_t, v_n, turn = window_average(t, p, heading, start, end)
    return dict(t_start=start, t_end=end, v_t=v_t, v_n=v_n, turn_rate=turn)


def period_averages(t: ArrayLike, p: ArrayLike, heading: ArrayLike, omega: float,
                    after: float = 0.0) -> np.ndarray:
    """
    Averages over the consecutive whole gait periods 2 pi / omega from ``after``.

    Parameters
    ----------
    t : ndarray, shape (k,)
        Sample times [s], increasing.
    p : ndarray, shape (k, 2)
        CM positions [m].
    heading : ndarray, shape (k,)
        Heading [rad], counter-clockwise positive (unwrapped here).
    omega : float
        Gait frequency omega of (9) [rad/s], > 0.
    after : float
        Start of the first period [s].

    Returns
    -------
    ndarray, shape (m, 4)
        Rows (t_end [s], v_t [m/s], v_n [m/s], turn_rate [rad/s]) of
        :func:`window_average` for each complete period [after + j P, after + (j + 1) P]
        inside the samples (j >= 0; those that begin before t[0] are skipped); m = 0 rows
        when there is none.

    """
    period = gait_period(omega)
    t = np.asarray(t, dtype=float)
    heading = np.unwrap(np.asarray(heading, dtype=float))
    rows = []
    start = float(after)
    if t.size and start < t[0] - 1e-9:
        start += math.ceil((t[0] - 1e-9 - start) / period) * period
    while t.size >= 2 and start + period <= t[-1] + 1e-12:
        end = start + period
        rows.append((end,) + window_average(t, p, heading, start, end))
        start = end
    return np.array(rows).reshape(-1, 4)
