"""
The figures of ``snake-ros reproduce``: Figs. 6-10 of the paper, rerun, as PNG bytes.

:func:`render_figure` runs in a worker (process pool or dask), so only bytes
travel back and the workers need no shared file system. Each figure has its
own Agg canvas (:func:`_figure`; no pyplot state, no global backend switch), as
in :mod:`snake_ros.analysis.plotting`. Runs whose gait's reference shape crosses
itself (``self_intersecting``, :func:`~.runner.self_collision`) are drawn hollow.
"""

import io
import math

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
import numpy as np

from .plan import FIG9_DELTA_DEG, FIG9_LINKS, PAPER_DELTA_DEG
from .statistics import full_periods, proportional_fit, series
from ..core.averaging import k_delta, optimal_delta

DPI = 100
HOLLOW_LABEL = 'body crosses itself'


def _figure(width, height):
    """Return a Figure of ``width`` x ``height`` [inch] with its Agg canvas."""
    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    return fig


def _grid(nrows, ncols, title):
    fig = _figure(max(8.0, 3.4 * ncols), max(6.0, 3.0 * nrows))
    axes = fig.subplots(nrows, ncols, squeeze=False)
    fig.suptitle(title)
    return fig, axes


def _save(fig, path):
    # fixed margins in inches (tight_layout costs ~0.5 s per figure)
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=0.75 / w, right=1.0 - 0.15 / w, bottom=0.55 / h,
                        top=1.0 - 0.85 / h, wspace=0.32, hspace=0.6)
    fig.savefig(path, dpi=DPI, format='png')
    return fig


def _hollow(ax, x, v, res, color):
    """Draw the points of ``res`` whose reference shape crosses itself as hollow markers."""
    mask = np.array([bool(r.get('self_intersecting')) for r in res], bool)
    if mask.any():
        labels = ax.get_legend_handles_labels()[1]
        ax.plot(np.asarray(x)[mask], np.asarray(v)[mask], 'o', ms=6, mfc='white',
                mec=color, mew=1.2, zorder=3,
                label='_' + HOLLOW_LABEL if HOLLOW_LABEL in labels else HOLLOW_LABEL)


def render_figure(name, plan, tasks, results):
    """
    Draw figure ``name`` (``fig6`` ... ``fig10``) and return its PNG bytes.

    Runs in a worker (process pool or dask), so only bytes travel back and the
    workers need no shared file system.

    Parameters
    ----------
    name : str
        ``fig6`` ... ``fig10``.
    plan : Plan
        The sweep plan.
    tasks, results : list of dict
        The runs (at least those tagged ``name``) and their results.

    Returns
    -------
    tuple
        (``name``, PNG bytes).

    """
    buf = io.BytesIO()
    if name == 'fig6':
        plot_fig6(buf)
    elif name == 'fig9':
        plot_fig9(buf, plan, tasks, results)
    else:
        plot_sweep(buf, plan, tasks, results, name)
    return name, buf.getvalue()


def plot_fig6(path):
    """Fig. 6: max k_delta and the maximising delta against N = 2..30; return the Figure."""
    ns = np.arange(2, 31)
    dstar = np.full(len(ns), np.nan)
    kmax = np.zeros(len(ns))
    for i, n in enumerate(ns):
        if n >= 3:  # N = 2: k_delta is identically 0, no maximiser
            d, k = optimal_delta(int(n))
            dstar[i], kmax[i] = math.degrees(d), k
    fig = _figure(11.0, 6.0)
    a1, a2 = fig.subplots(1, 2)
    fig.suptitle('Fig. 6: the phase shift maximising k_delta (26)')
    a1.plot(ns, dstar, 'o-', ms=4, label='maximiser of (26), computed')
    pn = sorted(PAPER_DELTA_DEG)
    a1.plot(pn, [PAPER_DELTA_DEG[n] for n in pn], 'rx', ms=10, mew=2,
            label="paper's quoted values")
    for n in pn:
        ours = dstar[n - 2]
        a1.annotate(f'N={n}: paper {PAPER_DELTA_DEG[n]:g}, ours {ours:.1f}',
                    (n, PAPER_DELTA_DEG[n]), xytext=(8, 6), textcoords='offset points',
                    fontsize=8)
    a1.set_xlabel('N (links)')
    a1.set_ylabel('delta* [deg]')
    a1.set_title('maximising delta (N = 2: k_delta = 0, none)')
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    a2.plot(ns, kmax, 'o-', ms=4)
    a2.set_xlabel('N (links)')
    a2.set_ylabel('max k_delta')
    a2.set_title('maximum of k_delta')
    a2.grid(alpha=0.3)
    return _save(fig, path)


def _panel_title(fr, n, **vals):
    parts = [f'{k} = {v}' for k, v in vals.items()]
    return f'{fr}, N = {n}\n' + ', '.join(parts)


def plot_sweep(path, plan, tasks, results, figure):
    """Figs. 7, 8 and 10: one panel per (friction, N); return the Figure."""
    frs, links = plan.frictions, plan.links
    var = dict(fig7='alpha', fig8='omega', fig10='delta')[figure]
    title = {'fig7': 'Fig. 7: average velocity (30) against alpha',
             'fig8': 'Fig. 8: average velocity (30) against omega',
             'fig10': 'Fig. 10: average velocity (30) against delta'}[figure]
    fig, axes = _grid(len(frs), len(links), title)
    for i, fr in enumerate(frs):
        for j, n in enumerate(links):
            ax = axes[i, j]
            ds = plan.dstar[n]
            dsd = math.degrees(ds)
            if figure == 'fig7':
                x, v, res = series(tasks, results, figure, fr, n, var, True, delta=ds)
                c = proportional_fit(x, v, 2.0)
                xs = np.linspace(0, x[-1], 100)
                ax.plot(xs, c * xs ** 2, 'k--', lw=1, label='c alpha^2 (low end)')
                ax.set_title(_panel_title(fr, n, omega=f'{plan.omega_fixed_deg:g} deg/s',
                                          delta=f'{dsd:.1f} deg'), fontsize=9)
                ax.set_xlabel('alpha [deg]')
            elif figure == 'fig8':
                x, v, res = series(tasks, results, figure, fr, n, var, True, delta=ds)
                c = proportional_fit(*full_periods(x, v), 1.0)
                xs = np.linspace(0, x[-1], 100)
                ax.plot(xs, c * xs, 'k--', lw=1, label='c omega (low end)')
                ax.set_title(_panel_title(fr, n, alpha=f'{plan.alpha_fixed_deg(n):g} deg',
                                          delta=f'{dsd:.1f} deg'), fontsize=9)
                ax.set_xlabel('omega [deg/s]')
            else:
                x, v, res = series(tasks, results, figure, fr, n, var, True,
                                   alpha=math.radians(plan.alpha_fixed_deg(n)))
                if fr == 'viscous':
                    xs5, v5, res5 = series(tasks, results, figure, fr, n, var, True,
                                           alpha=math.radians(plan.alpha_small_deg))
                    if len(v5):
                        ax.plot(xs5, v5 * v.max() / v5.max(), '^-', ms=2, lw=0.8,
                                color='C2', label=f'alpha = {plan.alpha_small_deg:g} deg, '
                                'scaled to the same peak')
                        _hollow(ax, xs5, v5 * v.max() / v5.max(), res5, 'C2')
                ax.axvline(dsd, color='k', ls='--', lw=1, label=f'k_delta max {dsd:.1f}')
                xs = np.linspace(0, x[-1], 200)
                kd = k_delta(np.radians(xs), n)
                kmax = k_delta(ds, n)
                ax.plot(xs, v.max() * kd / kmax, 'k:', lw=1, label='v_max k_delta / k_max')
                ax.set_title(_panel_title(fr, n, alpha=f'{plan.alpha_fixed_deg(n):g} deg',
                                          omega=f'{plan.omega_fixed_deg:g} deg/s'),
                             fontsize=9)
                ax.set_xlabel('delta [deg]')
            color = 'C0' if fr == 'viscous' else 'C3'
            ax.plot(x, v, 'o-', ms=3, color=color, label='(30)')
            _hollow(ax, x, v, res, color)
            ax.set_ylabel('vbar [m/s]')
            ax.grid(alpha=0.3)
            # the low-end scaling may leave the frame: that is the departure
            ax.set_ylim(min(0.0, float(np.min(v))), 1.25 * float(np.max(v)))
            ax.legend(fontsize=7)
    return _save(fig, path)


def plot_fig9(path, plan, tasks, results):
    """Fig. 9: N = 20 omega sweep with delta = 20 deg beside delta*; return the Figure."""
    n = FIG9_LINKS
    fig, axes = _grid(1, len(plan.frictions),
                      f'Fig. 9: N = {n}, omega sweep with delta = {FIG9_DELTA_DEG:g} deg '
                      'beside delta*')
    for j, fr in enumerate(plan.frictions):
        ax = axes[0, j]
        for d, style in ((plan.dstar[n], 'o-'), (math.radians(FIG9_DELTA_DEG), 's-')):
            x, v, res = series(tasks, results, 'fig9', fr, n, 'omega', True, delta=d)
            line, = ax.plot(x, v, style, ms=3, label=f'delta = {math.degrees(d):.1f} deg')
            _hollow(ax, x, v, res, line.get_color())
            c = proportional_fit(*full_periods(x, v), 1.0)
            ax.plot([0, x[-1]], [0, c * x[-1]], '--', lw=1, color=line.get_color(),
                    label='low-end linear fit')
        ax.set_title(_panel_title(fr, n, alpha=f'{plan.alpha_fixed_deg(n):g} deg'),
                     fontsize=9)
        ax.set_xlabel('omega [deg/s]')
        ax.set_ylabel('vbar [m/s]')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return _save(fig, path)
