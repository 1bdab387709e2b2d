"""
``runs.csv`` of ``snake-ros reproduce``: one row per run, parameters in SI and degrees.

``self_intersecting`` and ``self_colliding`` are 1 or 0 for a complex-model run
(:func:`~.runner.self_collision`: its gait's reference shape crosses itself; comes
closer than the body width 0.051 m or crosses) and empty for the simplified model.
"""

import csv
import math

CSV_COLUMNS = (
    'run_id', 'figures', 'model', 'friction', 'n_links',
    'alpha_rad', 'alpha_deg', 'alpha_m', 'omega_rad_s', 'omega_deg_s', 'delta_rad',
    'delta_deg', 'phi0_rad', 'phi0_deg', 'phi0_m', 'kp', 'kd', 'duration_s', 'method',
    'rtol', 'atol', 'step_s', 'average_velocity_m_s', 'cycle_v_t_m_s', 'cycle_v_n_m_s',
    'cycle_v_theta_rad_s', 'pred_v_t_m_s', 'pred_v_n_m_s', 'pred_v_theta_rad_s',
    'path_velocity_m_s', 'final_heading_deg', 'wall_time_s', 'rhs_evaluations', 'steps',
    'rejected_steps', 'newton_iterations',
    'status', 'self_intersecting', 'self_colliding')


def _num(v):
    return '' if v is None else repr(float(v)) if isinstance(v, float) else str(v)


def _flag(v):
    return None if v is None else int(bool(v))


def csv_rows(tasks, results):
    """Return the rows of ``runs.csv`` (dicts keyed by :data:`CSV_COLUMNS`)."""
    rows = []
    for t, r in zip(tasks, results):
        cx = t['kind'] == 'complex'
        row = dict(run_id=t['run_id'], figures=';'.join(t['figures']), model=t['kind'],
                   friction=t['friction'] or '', n_links=t['n_links'],
                   alpha_rad=t['alpha'] if cx else None,
                   alpha_deg=math.degrees(t['alpha']) if cx else None,
                   alpha_m=None if cx else t['alpha'], omega_rad_s=t['omega'],
                   omega_deg_s=math.degrees(t['omega']), delta_rad=t['delta'],
                   delta_deg=math.degrees(t['delta']), phi0_rad=t['phi0'] if cx else None,
                   phi0_deg=math.degrees(t['phi0']) if cx else None,
                   phi0_m=None if cx else t['phi0'], kp=20.0, kd=5.0,
                   duration_s=t['duration'], method=t['method'], rtol=t['rtol'],
                   atol=t['atol'], step_s=r.get('step') if cx else None,
                   average_velocity_m_s=r['average_velocity'],
                   wall_time_s=r['wall_time_s'], rhs_evaluations=r['rhs_evaluations'],
                   steps=r['steps'], rejected_steps=r['rejected_steps'],
                   newton_iterations=r['newton_iterations'], status=r['status'],
                   path_velocity_m_s=r['path_velocity'],
                   final_heading_deg=math.degrees(r['final_heading']),
                   self_intersecting=_flag(r.get('self_intersecting')),
                   self_colliding=_flag(r.get('self_colliding')))
        cyc = r.get('cycle') or (None, None, None)
        pred = r.get('pred') or (None, None, None)
        row.update(cycle_v_t_m_s=cyc[0], cycle_v_n_m_s=cyc[1], cycle_v_theta_rad_s=cyc[2],
                   pred_v_t_m_s=pred[0], pred_v_n_m_s=pred[1], pred_v_theta_rad_s=pred[2])
        rows.append({k: _num(row[k]) for k in CSV_COLUMNS})
    return rows


def write_csv(path, tasks, results):
    """Write ``runs.csv``."""
    with open(path, 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=CSV_COLUMNS)
        w.writeheader()
        w.writerows(csv_rows(tasks, results))
