"""
``report.md`` of ``snake-ros reproduce``: each claim of Section VI with its measured verdict.

The text is the template ``report_template.md`` (package data), one
:class:`string.Template` per section; this module only chooses the sections and
formats the numbers of the :class:`~.statistics.Analysis`. Velocities in m/s,
angles in degrees, omega in deg/s, tolerances relative.
"""

import functools
import importlib.resources
import math
from string import Template

import numpy as np

from .plan import (DURATION, FIG9_DELTA_DEG, FIG9_LINKS, LOW_END_POINTS, N_SAMPLES, REL_TOL,
                   SIMPLIFIED_ATOL, SIMPLIFIED_DURATION, SIMPLIFIED_RTOL, VISCOUS_TOL,
                   VISCOUS_TOL_FINE)
from ..core.collision import BODY_WIDTH
from ..core.params import SnakeParams

TEMPLATE = 'report_template.md'


@functools.lru_cache(maxsize=None)
def sections():
    """Return the sections of ``report_template.md``: name -> :class:`string.Template`."""
    text = importlib.resources.files(__package__).joinpath(TEMPLATE).read_text('utf-8')
    out = {}
    for part in text.removesuffix('\n').split('\n@@ '):
        name, _, body = part.removeprefix('@@ ').partition('\n')
        out[name] = Template(body)
    return out


def fill(name, **values):
    """
    Return the lines of section ``name`` with ``values`` substituted.

    A line that is only ``$key`` with a list as value becomes that list's lines.
    """
    out = []
    for line in sections()[name].template.split('\n'):
        key = line[1:]
        if line.startswith('$') and isinstance(values.get(key), list):
            out += values[key]
        else:
            out.append(Template(line).substitute(values))
    return out


def text(name, **values):
    """Return the one-line section ``name`` with ``values`` substituted."""
    (line,) = fill(name, **values)
    return line


def report_text(plan, an, n_runs, jobs_text, runs_time, cpu_time, total_time):
    """
    Return the text of ``report.md``.

    Parameters
    ----------
    plan : Plan
        The sweep plan.
    an : Analysis
        The measured values (:func:`~.statistics.analyse`).
    n_runs : int
        Number of runs.
    jobs_text : str
        Where they ran (``'2 worker processes'``, ``'in-process'``, ...).
    runs_time, cpu_time, total_time : float
        Wall time of the runs, their summed integration time and the wall time
        until the report [s].

    """
    tol = int(REL_TOL * 100)
    out = fill('head', quick=' --quick' if plan.quick else '',
               setup=[f'- {line}' for line in plan.describe()], n_runs=n_runs,
               jobs_text=jobs_text, runs_time=f'{runs_time:.1f}',
               rate=f'{n_runs / runs_time:.1f}', cpu_time=f'{cpu_time:.1f}',
               total_time=f'{total_time:.1f}',
               verdicts=[f'- {line}' for line in short_verdicts(plan, an)])
    if 'fig6' in plan.parts:
        out += fill('fig6', rows=[_fig6_row(*row) for row in an.fig6 if row[3] is not None])
    if an.alpha:
        visc = [r for r in an.alpha if r['friction'] == 'viscous']
        out += fill('fig7', low_end=LOW_END_POINTS, tol=tol, n_samples=N_SAMPLES,
                    rows=[_fig7_row(r) for r in an.alpha],
                    viscous=fill('fig7_viscous', measured='; '.join(
                        text('fig7_viscous_case', n=r['n'],
                             answer='yes' if r['high'] < r['low'] else 'no',
                             peak='' if r['x_max'] >= r['x'][1] else
                             text('fig7_peak', x_max=f'{r["x_max"]:g}'))
                        for r in visc)) if visc else [])
    if an.omega:
        out += fill('fig8', omega_min=f'{360.0 / DURATION:g}', low_end=LOW_END_POINTS, tol=tol,
                    rows=[_omega_row(r) for r in an.omega],
                    viscous=_fig8_viscous(an.omega), coulomb=_fig8_coulomb(an.omega))
    if an.fig9:
        out += fill('fig9', n=FIG9_LINKS, delta=f'{FIG9_DELTA_DEG:g}', tol=tol,
                    rows=[_omega_row(r, key=f'{r["delta"]:.1f}')
                          for f9 in an.fig9 for r in f9['rows']],
                    notes=[_fig9_note(f9, tol) for f9 in an.fig9])
    if 'fig9' in plan.parts and not plan.fig9:
        out += fill('fig9_not_run', n=FIG9_LINKS)
    if an.delta:
        out += fill('fig10', omega=f'{plan.omega_fixed_deg:g}',
                    alpha_small=f'{plan.alpha_small_deg:g}',
                    rows=[_fig10_row(r) for r in an.delta], coulomb_n3=_fig10_coulomb_n3(an))
    if an.gaits:
        out += _self_intersecting(an)
    if an.simplified:
        out += fill('simplified', duration=f'{SIMPLIFIED_DURATION:g}',
                    rtol=f'{SIMPLIFIED_RTOL:g}', atol=f'{SIMPLIFIED_ATOL:g}',
                    rows=[_simplified_row(t, r) for t, r in an.simplified],
                    worst=f'{100 * _worst_simplified(an):.2f}',
                    turning=text('simplified_turning' if any(t['phi0'] for t, _ in an.simplified)
                                 else 'simplified_straight'))
    if an.convergence:
        out += fill('convergence', tol_sweep=f'{VISCOUS_TOL:g}', tol_fine=f'{VISCOUS_TOL_FINE:g}',
                    step=f'{plan.step:g}', rows=[_convergence_row(r) for r in an.convergence],
                    notes=_convergence_notes(plan, an))
    return '\n'.join(out) + '\n'


def write_report(path, *args):
    """Write :func:`report_text` of ``args`` to ``path``."""
    with open(path, 'w') as f:
        f.write(report_text(*args))


def short_verdicts(plan, an):
    """
    Return one line per claim of Proposition 1 and Section VI with its measured verdict.

    Parameters
    ----------
    plan : Plan
        The sweep plan.
    an : Analysis
        The measured values.

    Returns
    -------
    list of str

    """
    tol = int(REL_TOL * 100)
    out = []
    if 'fig6' in plan.parts:
        values = '; '.join(text('verdict_fig6_value', n=n, paper=f'{p:g}', ours=f'{d:.2f}')
                           for n, d, _, p in an.fig6 if p)
        off = [text('verdict_fig6_off', paper=f'{p:g}', n=n, diff=f'{d - p:+.2f}')
               for n, d, _, p in an.fig6 if p and abs(d - p) >= 0.05]
        out.append(text('verdict_fig6', values=values,
                        differ=text('verdict_fig6_differ', values=', '.join(off)) if off else ''))
    for fr in plan.frictions:
        rows = [r for r in an.alpha if r['friction'] == fr]
        if rows:
            out.append(text('verdict_alpha', friction=fr, tol=tol,
                            exponents=_per_n(rows, lambda r: f'{r["low"]:.2f}'),
                            ranges=_per_n(rows, lambda r: _range_text(r['range'], 'deg'))))
    for fr in plan.frictions:
        rows = [r for r in an.omega if r['friction'] == fr]
        if rows:
            out.append(text('verdict_omega', friction=fr, tol=tol,
                            exponents=_per_n(rows, lambda r: f'{r["low"]:.2f}'),
                            linear=_per_n(rows, _dep_text),
                            decreasing=_per_n(rows, lambda r: f'{r["first_max"][0]:g} deg/s'
                                              if r['first_max'] else text('verdict_omega_never'))))
    for f9 in an.fig9:
        a, b = f9['rows']
        out.append(text('verdict_fig9', friction=f9['friction'], n=FIG9_LINKS,
                        delta=f'{FIG9_DELTA_DEG:g}',
                        verdict=text('verdict_fig9_widens' if f9['wider']
                                     else 'verdict_fig9_not_widens'),
                        at_dstar=_dep_text(a), at_delta=_dep_text(b)))
    for fr in plan.frictions:
        rows = [r for r in an.delta if r['friction'] == fr]
        if rows:
            out.append(text('verdict_delta', friction=fr, cases='; '.join(
                text('verdict_delta_case', n=r['n'], alpha=f'{r["alpha"]:g}',
                     best=f'{r["best"]:.1f}', dstar=f'{r["dstar"]:.1f}', verdict=r['verdict'])
                for r in rows)))
    if an.gaits:
        crossing = [r for r in an.self_collision if r['crosses']]
        which = text('verdict_self_intersecting_which', runs=sum(r['runs'] for r in crossing),
                     ns=', '.join(f'N = {n}' for n in sorted({r['n'] for r in crossing})))
        out.append(text('verdict_self_intersecting', crossing=len(crossing), gaits=an.gaits,
                        which=which if crossing else ''))
    if an.simplified:
        out.append(text('verdict_simplified', worst=f'{100 * _worst_simplified(an):.2f}',
                        count=len(an.simplified)))
    for fr in plan.frictions:
        rows = [r for r in an.convergence if r['friction'] == fr]
        if rows:
            worst = max(rows, key=lambda r: r['rel'])
            out.append(text('verdict_solver', friction=fr, worst=f'{100 * worst["rel"]:.2f}',
                            n=worst['n'], omega=f'{worst["omega"]:g}',
                            median=f'{100 * float(np.median([r["rel"] for r in rows])):.2f}'))
    return out


# ---------------------------------------------------------------- pieces

def _per_n(rows, value):
    return ', '.join(text('n_value', n=r['n'], value=value(r)) for r in rows)


def _range_text(rng, unit):
    if rng is None:
        return text('range_none')
    return text('range', start=f'{rng[0]:g}', end=f'{rng[1]:g}', unit=unit)


def _dep_text(r):
    if r['departure'] is None:
        return text('departure_beyond', x_end=f'{r["x"][1]:g}')
    return text('departure_up_to', departure=f'{r["departure"]:g}')


def _fig6_row(n, d, k, paper):
    diff = d - paper
    verdict = (text('fig6_agrees') if abs(diff) < 0.05 else
               text('fig6_differs', diff=f'{diff:+.1f}'))
    return text('fig6_row', n=n, paper=f'{paper:g}', ours=f'{d:.2f}', diff=f'{diff:+.2f}',
                k_max=f'{k:.4g}', verdict=verdict)


def _fig7_row(r):
    return text('fig7_row', friction=r['friction'], n=r['n'], grid_start=f'{r["x"][0]:g}',
                grid_end=f'{r["x"][1]:g}', low=f'{r["low"]:.3f}', high=f'{r["high"]:.3f}',
                range=_range_text(r['range'], 'deg'), x_max=f'{r["x_max"]:g}',
                v_end=f'{r["v_end"]:.3g}', path_end=f'{r["path_end"]:.3g}',
                heading_end=f'{r["heading_end"]:.0f}', verdict=r['verdict'])


def _omega_row(r, key=None):
    fmax = r['first_max']
    first_max = '-' if fmax is None else text('omega_row_first_max', omega=f'{fmax[0]:g}',
                                              dip=f'{100 * fmax[2]:.0f}')
    departure = (text('omega_row_departure_none', x_end=f'{r["x"][1]:g}')
                 if r['departure'] is None else f'{r["departure"]:g}')
    return text('omega_row', friction=r['friction'], key=r['n'] if key is None else key,
                low=f'{r["low"]:.3f}', range=_range_text(r['range'], 'deg/s'),
                departure=departure, first_max=first_max,
                increasing='yes' if r['increasing'] else 'no')


def _fig8_viscous(rows):
    visc = [r for r in rows if r['friction'] == 'viscous']
    if not visc:
        return []
    return fill('fig8_viscous', measured='; '.join(
        text('n_value', n=r['n'], value=text('fig8_viscous_linear') if r['departure'] is None
             else text('fig8_viscous_departs', departure=f'{r["departure"]:g}'))
        for r in visc))


def _fig8_coulomb(rows):
    coul = [r for r in rows if r['friction'] == 'coulomb']
    if not coul:
        return []
    cases = []
    for r in coul:
        linear = (text('fig8_coulomb_linear') if r['departure'] is None else
                  text('fig8_coulomb_departs', departure=f'{r["departure"]:g}'))
        fmax = r['first_max']
        after = (text('fig8_coulomb_decreases', omega=f'{fmax[0]:g}', dip=f'{100 * fmax[2]:.0f}')
                 if fmax else text('fig8_coulomb_no_decrease'))
        cases.append(text('n_value', n=r['n'], value=linear + after))
    return fill('fig8_coulomb', measured='; '.join(cases))


def _fig9_note(f9, tol):
    a, b = f9['rows']
    return text('fig9_note', friction=f9['friction'], tol=tol, at_dstar=_dep_text(a),
                at_delta=_dep_text(b), delta=f'{FIG9_DELTA_DEG:g}',
                verdict=text('fig9_widens' if f9['wider'] else 'fig9_not_widens'),
                claim=text('fig9_claim') if f9['friction'] == 'coulomb' else '')


def _fig10_row(r):
    return text('fig10_row', friction=r['friction'], n=r['n'], alpha=f'{r["alpha"]:g}',
                step=f'{r["step"]:.2f}', best=f'{r["best"]:.1f}', refined=f'{r["refined"]:.1f}',
                dstar=f'{r["dstar"]:.2f}', vmax=f'{r["vmax"]:.4g}', verdict=r['verdict'])


def _fig10_coulomb_n3(an):
    n3 = [r for r in an.delta if r['n'] == 3 and r['friction'] == 'coulomb']
    if not n3:
        return []
    r = n3[0]
    return fill('fig10_coulomb_n3', best=f'{r["best"]:.1f}', refined=f'{r["refined"]:.1f}',
                dstar=f'{r["dstar"]:.1f}', vmax=f'{r["vmax"]:.3g}',
                verdict=text('fig10_n3_not_confirmed' if r['within']
                             else 'fig10_n3_confirmed'))


def _self_intersecting(an):
    crossing = [r for r in an.self_collision if r['crosses']]
    near = [r for r in an.self_collision if not r['crosses']]
    table = fill('self_intersecting_table', rows=[
        text('self_intersecting_row', n=r['n'], alpha=f'{r["alpha"]:g}',
             delta=f'{r["delta"]:.2f}', runs=r['runs'], figures=', '.join(r['figures']),
             frictions=', '.join(r['frictions'])) for r in crossing]) if crossing else []
    width = f'{100 * BODY_WIDTH:g}'
    colliding = (fill('self_colliding', width=width, count=len(near), which='; '.join(
        text('self_colliding_gait', n=r['n'], alpha=f'{r["alpha"]:g}', delta=f'{r["delta"]:.2f}',
             figures=', '.join(r['figures'])) for r in near))
        if near else fill('self_colliding_none', width=width))
    return fill('self_intersecting', link_length=f'{SnakeParams().link_length:g}',
                crossing=len(crossing), gaits=an.gaits, table=table, colliding=colliding)


def _worst_simplified(an):
    return max(abs(r['cycle'][0] - r['pred'][0]) / abs(r['pred'][0]) for _, r in an.simplified)


def _simplified_row(t, r):
    c, p = r['cycle'], r['pred']
    err = abs(c[0] - p[0]) / abs(p[0])
    return text('simplified_row', n=t['n_links'], alpha=f'{t["alpha"]:g}',
                omega=f'{math.degrees(t["omega"]):g}', phi0=f'{t["phi0"]:g}',
                v_t=f'{c[0]:.5g}', pred_v_t=f'{p[0]:.5g}', v_n=f'{c[1]:.3g}',
                pred_v_n=f'{p[1]:.3g}', v_theta=f'{c[2]:.3g}', pred_v_theta=f'{p[2]:.3g}',
                error=f'{100 * err:.2f}')


def _convergence_row(r):
    return text('convergence_row', friction=r['friction'], n=r['n'], alpha=f'{r["alpha"]:g}',
                omega=f'{r["omega"]:g}', coarse=f'{r["coarse"]:g}', fine=f'{r["fine"]:g}',
                v_coarse=f'{r["v_coarse"]:.6g}', v_fine=f'{r["v_fine"]:.6g}',
                rel=f'{100 * r["rel"]:.3f}')


def _convergence_notes(plan, an):
    notes = []
    for fr in plan.frictions:
        rs = [r for r in an.convergence if r['friction'] == fr]
        if rs:
            worst = f'{100 * max(r["rel"] for r in rs):.2g}'
            notes.append(text('convergence_viscous', tol_sweep=f'{VISCOUS_TOL:g}',
                              tol_fine=f'{VISCOUS_TOL_FINE:g}', worst=worst)
                         if fr == 'viscous' else
                         text('convergence_coulomb', step=f'{plan.step:g}',
                              half_step=f'{plan.step / 2:g}', worst=worst))
    return notes
