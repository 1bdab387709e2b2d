"""
What a recorded run measured: the average velocity (30), per-period averages, tracking error.

:func:`analyze_file` reads a log and reports

* the average velocity (30) vbar = |p(T) - p(0)| / T from ``cm_pose``;
* per gait period (2 pi / omega, consecutive from the end of the transient) the
  forward and normal velocity v_t, v_n and the turning rate
  (:func:`snake_ros.core.periods.period_averages`), and the same over **the last
  period** [t_end - P, t_end] of the log (:func:`snake_ros.core.periods.last_period_average`,
  the figure the demo prints and the live monitor's summary holds);
* the joint tracking error (max and RMS over all joints after the transient),
  ``joint_states`` matched with ``joint_references`` by header stamp;
* the prediction (28) (:func:`snake_ros.core.averaging.predict`) beside the
  measurement, with c1..c4 from the log's config metadata when it holds them,
  else the default :class:`~snake_ros.core.params.SimplifiedCoeffs` (the output
  says which), or no prediction and the reason beyond the stability threshold; and
  the range where (28) holds for the robot, from the fit report the monitor stored
  in the log (:func:`snake_ros.core.averaging.validity_statement`), or that it is not
  known.

Units: SI and radians.
"""

import json
import math
import os

import numpy as np

from .logs import AnalysisError, config_number, load_log, NS
from ..core.averaging import phi0_threshold, predict, UnstablePrediction, validity_statement
from ..core.guidance import settling
from ..core.params import SimplifiedCoeffs
from ..core.periods import gait_period, last_period_average, period_averages


def _finite_or_none(x):
    x = float(x)
    return x if math.isfinite(x) else None


def tracking_error(t_joints, phi, t_refs, refs, after):
    """
    Max and RMS of phi_ref - phi over samples matched by stamp at t >= ``after``.

    Parameters
    ----------
    t_joints, t_refs : ndarray
        Stamps [s] (matched exactly, to the nanosecond).
    phi : ndarray, shape (k, N-1)
        Joint angles [rad] at the stamps ``t_joints``.
    refs : ndarray, shape (m, 3, N-1) or (m, N-1)
        References at the stamps ``t_refs``: (phi_ref, phidot_ref, phiddot_ref)
        or phi_ref alone [rad]; only phi_ref is used.
    after : float
        Start of the evaluation window [s].

    Returns
    -------
    dict or None
        ``max``, ``rms`` [rad], ``per_joint_max`` (list), ``samples`` (matched
        stamps used); None when nothing matches.

    """
    ref_pos = refs[:, 0, :] if refs.ndim == 3 else refs
    if phi.shape[1] != ref_pos.shape[1]:
        return None
    kj = np.round(np.asarray(t_joints) * NS).astype(np.int64)
    kr = np.round(np.asarray(t_refs) * NS).astype(np.int64)
    common, ij, ir = np.intersect1d(kj, kr, assume_unique=False, return_indices=True)
    sel = common >= int(round(after * NS)) - 1
    if not np.any(sel):
        return None
    err = ref_pos[ir[sel]] - phi[ij[sel]]
    return dict(max=float(np.max(np.abs(err))), rms=float(np.sqrt(np.mean(err ** 2))),
                per_joint_max=[float(v) for v in np.max(np.abs(err), axis=0)],
                samples=int(sel.sum()), matched=int(common.size))


def _coefficients(config):
    used = config.get('coefficients')
    if isinstance(used, dict):
        # the c1..c4 the live monitor used (fitted to the complex model, or as given)
        try:
            coeffs = SimplifiedCoeffs.from_dict({k: float(used[k]) for k in
                                                 ('c1', 'c2', 'c3', 'c4')})
            fitted = config.get('coefficient_fit') not in (None, 'null')
            how = 'fitted to the complex model' if fitted else 'as given'
            return coeffs, f"the live monitor's (c1..c4 from the log metadata, {how})"
        except (KeyError, TypeError, ValueError):
            pass
    given = {k: config_number(config, k) for k in ('c1', 'c2', 'c3', 'c4')}
    given = {k: v for k, v in given.items() if v is not None}
    try:
        coeffs = SimplifiedCoeffs.from_dict(given) if given else SimplifiedCoeffs()
    except ValueError as exc:
        return SimplifiedCoeffs(), f'default SimplifiedCoeffs (config c1..c4 invalid: {exc})'
    if not given:
        return coeffs, 'default SimplifiedCoeffs (none in the log config)'
    src = str(config.get('coefficients_source') or 'log config')
    missing = sorted(set(('c1', 'c2', 'c3', 'c4')) - set(given))
    extra = f'; {", ".join(missing)} default' if missing else ''
    return coeffs, f'{src} (c1..c4 from the log config metadata{extra})'


def _fit_validity(config):
    """Return the validity range of the monitor's fit report in the log metadata, or None."""
    used, fit = config.get('coefficients'), config.get('coefficient_fit')
    if isinstance(fit, str):
        try:
            fit = json.loads(fit)
        except ValueError:
            return None
    if not isinstance(used, dict) or not isinstance(fit, dict):
        return None
    v = fit.get('validity')
    if not isinstance(v, dict):
        return None
    try:  # YAML read the JSON text: numbers such as 1e-05 may have come back as strings
        out = dict(kind=str(v['kind']), tolerance=float(v['tolerance']),
                   alpha_min_run=float(v['alpha_min_run']),
                   alpha_max_run=float(v['alpha_max_run']),
                   alpha_max=None if v.get('alpha_max') is None else float(v['alpha_max']))
        for key in ('omega', 'delta'):
            out[key] = None if v.get(key) is None else float(v[key])
    except (KeyError, TypeError, ValueError):
        return None
    if out['kind'] not in ('measured', 'at_least', 'none') or (
            out['alpha_max'] is None) != (out['kind'] == 'none'):
        return None
    return out


def _prediction(data):
    coeffs, source = _coefficients(data.config)
    out = dict(coefficients=coeffs.to_dict(), coefficients_source=source)
    if data.gait is None or data.n_links is None:
        out.update(stable=False, reason='gait or number of links unknown')
        return out
    mass = config_number(data.config, 'mass') or 1.0
    out['phi0_threshold'] = phi0_threshold(data.n_links, coeffs)
    try:
        pred = predict(data.n_links, data.gait, coeffs, mass)
    except UnstablePrediction as exc:
        out.update(stable=False, reason=str(exc))
        return out
    out.update(pred.to_dict())
    out['reason'] = None
    validity = _fit_validity(data.config)
    if validity is not None:
        why = ''
    elif data.config.get('coefficient_fit') not in (None, 'null'):
        why = "the log's fit report has no range (recorded before the monitor measured it)"
    else:
        why = f'c1..c4 not fitted to this robot: {source}'
    out['range'] = validity_statement(validity, data.gait, why)
    out['note'] = ('(28) is derived for the simplified model; alpha and phi0 [rad] are used as '
                   'given, so for the complex model it is as good as c1..c4')
    return out


def _transient(values):
    """Settling time 5 / (slowest decay rate) of the tracking-error dynamics of law (12)."""
    kp = config_number(values, 'kp') or 20.0
    kd = config_number(values, 'kd') or 5.0
    disc = kd * kd - 4.0 * kp
    rate = 0.5 * kd if disc < 0.0 else 0.5 * (kd - math.sqrt(disc))
    return 5.0 / rate if rate > 0.0 else 0.0


def default_after(data):
    """
    Start of the analysis window [s]: first stamp + settling time of law (12).

    The settling time is 5 / (slowest decay rate of e'' + kd e' + kp e = 0)
    with kp, kd from the config (default 20, 5: 2 s), at most half the log.
    """
    t0, t1 = float(data.t_pose[0]), float(data.t_pose[-1])
    return t0 + min(_transient(data.config), 0.5 * (t1 - t0))


def guidance_metrics(guidance, threshold):
    """Settling time and residual oscillation of the logged cross-track error (SI)."""
    g = guidance
    out = dict(samples=int(g['t'].size), t_start=float(g['t'][0]), t_end=float(g['t'][-1]),
               final_cross_track_error=float(g['e'][-1]), final_segment=int(g['segment'][-1]),
               done=bool(g['done'][-1]), waypoints=g['waypoints'],
               max_abs_cross_track_error=float(np.abs(g['e']).max()))
    out['settling'] = settling(g['t'], g['e'], threshold)
    return out


def analyze_data(data, after=None, settle_threshold=0.05):
    """Run the analysis of :func:`analyze_file` on already loaded :class:`LogData`."""
    t, p, heading = data.t_pose, data.p, data.heading
    if t.size < 2 or not t[-1] > t[0]:
        raise AnalysisError(f'{t.size} CM sample(s): at least two with different stamps are '
                            'needed')
    if after is None:
        after = default_after(data)
    after = float(after)
    duration = float(t[-1] - t[0])
    out = dict(recovered=bool(data.recovered), topics=dict(data.topics), n_links=data.n_links,
               t_start=float(t[0]), t_end=float(t[-1]), duration=duration,
               samples=int(t.size), after=after)
    out['average_velocity'] = float(np.linalg.norm(p[-1] - p[0]) / duration)
    out['displacement'] = [float(v) for v in p[-1] - p[0]]
    out['final_cm'] = [float(v) for v in p[-1]]
    out['final_heading'] = float(heading[-1])
    if data.gait is not None:
        g = data.gait
        out['gait'] = dict(alpha=g.alpha, omega=g.omega, delta=g.delta, phi0=g.phi0,
                           source=data.gait_source)
        rows = period_averages(t, p, heading, g.omega, after)
        out['periods'] = [dict(t_end=float(r[0]), v_t=float(r[1]), v_n=float(r[2]),
                               turn_rate=float(r[3])) for r in rows]
        if rows.size:
            m = rows[:, 1:].mean(axis=0)
            out['period_mean'] = dict(v_t=float(m[0]), v_n=float(m[1]), turn_rate=float(m[2]))
        else:
            out['period_mean'] = None
            data.notes.append(f'no complete gait period ({gait_period(g.omega):.4g} s) '
                              f'between t = {after:.4g} s and the end ({t[-1]:.4g} s)')
        out['last_period'] = last_period_average(t, p, heading, g.omega)
        last = out['last_period']
        if last is not None and last['t_start'] < after - 1e-9:
            data.notes.append(f'the last gait period begins at t = {last["t_start"]:.4g} s, '
                              f"inside the controller's transient (before {after:.4g} s)")
    else:
        out['gait'] = None
        out['periods'] = []
        out['period_mean'] = None
        out['last_period'] = None
    if data.phi is None:
        data.notes.append('no joint_states: tracking error skipped')
        out['tracking_error'] = None
    elif data.refs is None:
        data.notes.append('no joint_references: tracking error skipped')
        out['tracking_error'] = None
    else:
        te = tracking_error(data.t_joints, data.phi, data.t_refs, data.refs, after)
        if te is None:
            data.notes.append('joint_states and joint_references share no stamp after '
                              f't = {after:.4g} s: tracking error skipped')
        out['tracking_error'] = te
    out['prediction'] = _prediction(data)
    if data.monitor:
        mon = {}
        if 'monitor_average_velocity' in data.monitor:
            mon['average_velocity'] = data.monitor['monitor_average_velocity']
        if 'monitor_prediction' in data.monitor:
            vals = data.monitor['monitor_prediction']
            mon['prediction'] = [_finite_or_none(v) for v in vals]
        out['monitor_last'] = mon
    out['link_length'] = dict(value=data.link_length, source=data.link_length_source)
    if data.guidance is not None:
        out['guidance'] = guidance_metrics(data.guidance, settle_threshold)
    out['notes'] = list(data.notes)
    out['units'] = dict(time='s', average_velocity='m/s', v_t='m/s', v_n='m/s',
                        turn_rate='rad/s', tracking_error='rad', alpha='rad', omega='rad/s',
                        delta='rad', phi0='rad', length='m')
    return out


def analyze_file(path, after=None, namespace=None):
    """
    Analyse a recorded run.

    Parameters
    ----------
    path : str
        The .mcap log.
    after : float, optional
        Start [s] (sim time) of the window of the per-period averages and the
        tracking error; default :func:`default_after`.
    namespace : str, optional
        The robot's namespace when several are recorded.

    Returns
    -------
    dict
        ``average_velocity`` (30) [m/s], ``periods`` (list of t_end, v_t, v_n,
        turn_rate), ``period_mean``, ``last_period`` (t_start, t_end, v_t, v_n,
        turn_rate over [t_end - P, t_end], or None), ``tracking_error`` (max, rms,
        ...) or None, ``prediction`` ((28) with ``coefficients_source`` and ``range``,
        the statement of where (28) holds, or ``stable`` false and ``reason``),
        ``gait`` (with ``source``), ``notes``, ``recovered`` and the times, all SI and
        radians.

    Raises
    ------
    BagError, AnalysisError
        The file cannot be read or lacks the CM topics; one-line messages.

    """
    data = load_log(path, namespace=namespace)
    out = analyze_data(data, after)
    out['file'] = os.fspath(path)
    return out
