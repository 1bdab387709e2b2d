"""
The measured verdicts: exponents, ranges, departures and peaks of the sweeps (:func:`analyse`).

Velocities are the average velocity (30) [m/s]; swept values in degrees
(deg/s for omega), as in the paper's figures. The gaits whose reference shape
meets itself (:func:`~.runner.self_collision`) are collected by
:func:`self_collision_rows`; the fits and verdicts keep them (the model has no
contact between links, so their runs are as valid as the others, of a body that
passes through itself).
"""

import math

import numpy as np

from .plan import DURATION, FIG9_DELTA_DEG, FIG9_LINKS, LOW_END_POINTS, PAPER_DELTA_DEG, REL_TOL
from ..core.averaging import optimal_delta


def loglog_slope(x, v):
    """Least-squares slope of log v against log x (points with x, v > 0)."""
    x, v = np.asarray(x, float), np.asarray(v, float)
    ok = (x > 0) & (v > 0)
    if ok.sum() < 2:
        return float('nan')
    return float(np.polyfit(np.log(x[ok]), np.log(v[ok]), 1)[0])


def local_exponents(x, v):
    """Return d log v / d log x between neighbouring grid points (length len(x) - 1)."""
    x, v = np.asarray(x, float), np.asarray(v, float)
    with np.errstate(divide='ignore', invalid='ignore'):
        return np.diff(np.log(v)) / np.diff(np.log(x))


def exponent_range(x, v, nominal, tol=REL_TOL):
    """
    Return the range [x_0, x_k] from the low end over which the local exponent is nominal.

    Returns
    -------
    tuple of float or None
        (x_0, x_k), k the number of leading neighbour exponents within
        ``tol * nominal`` of ``nominal``; None if already the first is not.

    """
    e = local_exponents(x, v)
    ok = np.abs(e - nominal) <= tol * nominal
    k = int(np.argmin(ok)) if not ok.all() else len(ok)
    if k == 0:
        return None
    return float(x[0]), float(x[k])


def proportional_fit(x, v, power, k=LOW_END_POINTS):
    """Return c of v = c x^power, least squares on the first ``k`` points."""
    xp = np.asarray(x[:k], float) ** power
    return float(np.dot(xp, v[:k]) / np.dot(xp, xp))


def linear_departure(x, v, k=LOW_END_POINTS, tol=REL_TOL):
    """
    Where v departs from the low-end fit v = a x by more than ``tol``.

    Returns
    -------
    a : float
        Slope fitted through the origin on the first ``k`` points.
    x_dep : float or None
        First x beyond the fit points with |v / (a x) - 1| > tol; None if none.

    """
    a = proportional_fit(x, v, 1.0, k)
    rel = np.asarray(v, float) / (a * np.asarray(x, float)) - 1.0
    for i in range(k, len(x)):
        if abs(rel[i]) > tol:
            return a, float(x[i])
    return a, None


def first_maximum(x, v, drop=0.02):
    """
    Find the first grid point after which v decreases by more than ``drop`` (relative).

    Returns
    -------
    tuple or None
        (x_max, v_max, relative dip to the lowest later value before v recovers), or
        None if v never decreases by more than ``drop`` from one point to the next.

    """
    v = np.asarray(v, float)
    for i in range(len(v) - 1):
        if v[i + 1] < (1.0 - drop) * v[i]:
            j = i + 1
            while j + 1 < len(v) and v[j + 1] <= v[j]:
                j += 1
            return float(x[i]), float(v[i]), float(1.0 - v[j] / v[i])
    return None


def peak_delta(d, v):
    """Grid argmax of v(delta) and a parabolic refinement through its neighbours."""
    d, v = np.asarray(d, float), np.asarray(v, float)
    i = int(np.argmax(v))
    best = float(d[i])
    if 0 < i < len(v) - 1:
        y0, y1, y2 = v[i - 1], v[i], v[i + 1]
        den = y0 - 2.0 * y1 + y2
        h = d[i + 1] - d[i]
        refined = float(d[i] + 0.5 * h * (y0 - y2) / den) if den < 0 else best
    else:
        refined = best
    return best, refined


def series(tasks, results, figure, friction, n, var, with_results=False, **fixed):
    """(x, v) of the runs tagged ``figure`` for (friction, N), sorted by ``var`` [deg]."""
    pts = []
    for t, r in zip(tasks, results):
        if figure not in t['figures'] or t['kind'] != 'complex':
            continue
        if t['friction'] != friction or t['n_links'] != n:
            continue
        if any(abs(t[k] - val) > 1e-12 for k, val in fixed.items()):
            continue
        if figure == 'convergence':
            continue
        pts.append((math.degrees(t[var]), r['average_velocity'], r['run_id'], r))
    pts.sort(key=lambda p: p[:3])
    x, v = np.array([p[0] for p in pts]), np.array([p[1] for p in pts])
    if with_results:
        return x, v, [p[3] for p in pts]
    return x, v


class Analysis:
    """Measured verdicts of every figure (filled by :func:`analyse`)."""

    def __init__(self):
        self.fig6 = []
        self.alpha = []
        self.omega = []
        self.fig9 = []
        self.delta = []
        self.simplified = []
        self.convergence = []
        self.gaits = 0
        self.self_collision = []


def analyse(plan, tasks, results):
    """
    Compute the verdicts of the report from the runs.

    Returns
    -------
    Analysis

    """
    an = Analysis()
    for n in sorted(PAPER_DELTA_DEG):
        d, k = optimal_delta(n)
        an.fig6.append((n, math.degrees(d), k, PAPER_DELTA_DEG[n]))
    for fr in plan.frictions:
        for n in plan.links:
            ds = plan.dstar[n]
            if 'fig7' in plan.parts:
                x, v, res = series(tasks, results, 'fig7', fr, n, 'alpha', delta=ds,
                                   with_results=True)
                low = loglog_slope(x[:LOW_END_POINTS], v[:LOW_END_POINTS])
                high = loglog_slope(x[-LOW_END_POINTS:], v[-LOW_END_POINTS:])
                rng = exponent_range(x, v, 2.0)
                imax = int(np.argmax(v))
                an.alpha.append(dict(friction=fr, n=n, low=low, high=high, range=rng,
                                     x=(x[0], x[-1]), x_max=float(x[imax]),
                                     heading_end=math.degrees(res[-1]['final_heading']),
                                     path_end=res[-1]['path_velocity'], v_end=float(v[-1]),
                                     verdict='v ~ alpha^2 at small alpha'
                                     if abs(low - 2.0) <= REL_TOL * 2.0 else
                                     'not alpha^2 at small alpha'))
            if 'fig8' in plan.parts:
                x, v = series(tasks, results, 'fig8', fr, n, 'omega', delta=ds)
                an.omega.append(_omega_row(fr, n, x, v))
        if plan.fig9:
            n = FIG9_LINKS
            rows = []
            for d in (plan.dstar[n], math.radians(FIG9_DELTA_DEG)):
                x, v = series(tasks, results, 'fig9', fr, n, 'omega', delta=d)
                row = _omega_row(fr, n, x, v)
                row['delta'] = math.degrees(d)
                rows.append(row)
            lin = [r['departure'] if r['departure'] is not None else math.inf for r in rows]
            wider = lin[1] > lin[0]
            an.fig9.append(dict(friction=fr, rows=rows, wider=wider))
    for fr in plan.frictions:
        for n in plan.links:
            if 'fig10' not in plan.parts:
                continue
            for alpha in plan.fig10_alphas_deg(fr, n):
                x, v = series(tasks, results, 'fig10', fr, n, 'delta',
                              alpha=math.radians(alpha))
                an.delta.append(_delta_row(plan, fr, n, alpha, x, v))
    for t, r in zip(tasks, results):
        if t['kind'] == 'simplified':
            an.simplified.append((t, r))
    if 'convergence' in plan.parts:
        an.convergence = _convergence_rows(tasks, results)
    an.gaits = len({_gait_key(t) for t in tasks if t['kind'] == 'complex'})
    an.self_collision = self_collision_rows(tasks, results)
    return an


def _gait_key(task):
    """(N, alpha, delta, phi0) of a complex-model task, angles in degrees (rounded)."""
    return (task['n_links'],) + tuple(round(math.degrees(task[k]), 6)
                                      for k in ('alpha', 'delta', 'phi0'))


def self_collision_rows(tasks, results):
    """
    Return the gaits whose reference shape collides (closer than the body width or crosses).

    Parameters
    ----------
    tasks, results : list of dict
        The runs and :func:`~.runner.run_task`'s results (``self_intersecting``,
        ``self_colliding`` for the complex model).

    Returns
    -------
    list of dict
        One per gait, sorted by (N, alpha, delta, phi0): ``n``, ``alpha``, ``delta``,
        ``phi0`` [deg], ``crosses`` (bool), ``runs`` (how many), ``figures`` and
        ``frictions`` (the tags and friction models of those runs, in order of
        appearance).

    """
    rows = {}
    for t, r in zip(tasks, results):
        if t['kind'] != 'complex' or not r.get('self_colliding'):
            continue
        key = _gait_key(t)
        row = rows.setdefault(key, dict(n=key[0], alpha=key[1], delta=key[2], phi0=key[3],
                                        crosses=bool(r.get('self_intersecting')), runs=0,
                                        figures=[], frictions=[]))
        row['runs'] += 1
        row['figures'] += [f for f in t['figures'] if f not in row['figures']]
        if t['friction'] not in row['frictions']:
            row['frictions'].append(t['friction'])
    return [rows[k] for k in sorted(rows)]


def _delta_row(plan, fr, n, alpha, x, v):
    best, refined = peak_delta(x, v)
    dsd = math.degrees(plan.dstar[n])
    step = float(x[1] - x[0])
    within = abs(best - dsd) <= step + 1e-9
    return dict(friction=fr, n=n, alpha=alpha, best=best, refined=refined, dstar=dsd,
                step=step, within=within, vmax=float(v.max()),
                verdict='within one grid step' if within else 'NOT within one grid step')


def full_periods(x_deg, v):
    """Keep the frequencies [deg/s] with at least one whole gait period in T."""
    keep = np.asarray(x_deg) * DURATION >= 360.0 - 1e-9
    return np.asarray(x_deg)[keep], np.asarray(v)[keep]


def _omega_row(fr, n, x, v):
    # below one gait period in T, (30) is no cycle average
    x, v = full_periods(x, v)
    low = loglog_slope(x[:LOW_END_POINTS], v[:LOW_END_POINTS])
    rng = exponent_range(x, v, 1.0)
    a, dep = linear_departure(x, v)
    fmax = first_maximum(x, v)
    k = min(LOW_END_POINTS, len(v)) - 1
    increasing = bool(k > 0 and v[k] > v[0] and low > 0)
    return dict(friction=fr, n=n, low=low, range=rng, slope=a, departure=dep,
                first_max=fmax, increasing=increasing, x=(x[0], x[-1]))


def _convergence_rows(tasks, results):
    """Pairs (sweep setting, refined setting) of the convergence runs."""
    groups = {}
    for t, r in zip(tasks, results):
        if 'convergence' in t['figures']:
            key = (t['friction'], t['n_links'], round(t['omega'], 12))
            groups.setdefault(key, []).append((t, r))
    rows = []
    for key, pair in sorted(groups.items()):
        if len(pair) != 2:
            continue
        # the coarser of each pair is the setting of the sweeps
        pair.sort(key=lambda tr: -_setting(tr[0]))
        (tc, rc), (tf, rf) = pair
        vc, vf = rc['average_velocity'], rf['average_velocity']
        rows.append(dict(friction=key[0], n=key[1], omega=math.degrees(tc['omega']),
                         alpha=math.degrees(tc['alpha']), method=tc['method'],
                         coarse=_setting(tc), fine=_setting(tf), v_coarse=vc, v_fine=vf,
                         rel=abs(vc - vf) / abs(vf), wall_coarse=rc['wall_time_s'],
                         wall_fine=rf['wall_time_s']))
    return rows


def _setting(task):
    return task['rtol'] if task['method'] == 'adaptive' else task['step']
