"""
What ``snake-ros reproduce`` runs: the sweeps of Section VI as a :class:`Plan` and its runs.

:class:`Plan` holds the numbers of links, friction models, grids and fixed gait
values (angles in degrees, omega in deg/s, as the paper's figures);
:func:`build_tasks` turns it into the unique runs, plain picklable dicts (SI and
radians) that :mod:`.runner` executes anywhere.
"""

import math

import numpy as np

from ..core.averaging import optimal_delta, phi0_threshold
from ..core.params import SimplifiedCoeffs

FIGURES = ('fig6', 'fig7', 'fig8', 'fig9', 'fig10')
EXTRAS = ('convergence', 'simplified')
FRICTIONS = ('viscous', 'coulomb')
DEFAULT_LINKS = (3, 5, 10, 20)
QUICK_LINKS = (5, 10)
MAX_LINKS = 100
FIG9_LINKS = 20
FIG9_DELTA_DEG = 20.0
# the maximisers of (26) quoted in the paper's text [deg]
PAPER_DELTA_DEG = {3: 90.0, 5: 50.4, 10: 24.1, 20: 11.5}
DURATION = 10.0
VISCOUS_TOL = 1e-3
VISCOUS_TOL_FINE = 1e-8
COULOMB_STEP = 5e-3
SIMPLIFIED_DURATION = 60.0
SIMPLIFIED_RTOL = 1e-5  # cycle averages agree with rtol 1e-8 to ~1e-9 (checked)
SIMPLIFIED_ATOL = 1e-8
N_SAMPLES = 101  # trajectory samples per complex run (path length, heading)
REL_TOL = 0.10  # 10 %: exponent band, departure from the linear fit
LOW_END_POINTS = 3


class Plan:
    """
    What to run: links, friction models, grids and fixed gait values.

    Attributes
    ----------
    quick : bool
    links : tuple of int
    frictions : tuple of str
    parts : tuple of str
        Figures and extras (``convergence``, ``simplified``) to produce.
    fig9 : bool
        Whether Fig. 9 (N = 20) is run.
    step : float
        Coulomb stick-slip step [s].

    """

    def __init__(self, quick=False, links=None, frictions=FRICTIONS, only=None,
                 step=COULOMB_STEP):
        self.quick = bool(quick)
        explicit_links = links is not None
        self.links = tuple(sorted(links if explicit_links
                                  else (QUICK_LINKS if quick else DEFAULT_LINKS)))
        self.frictions = tuple(f for f in FRICTIONS if f in frictions)
        self.parts = tuple(p for p in FIGURES + EXTRAS if only is None or p in only)
        self.fig9 = 'fig9' in self.parts and (FIG9_LINKS in self.links or not explicit_links)
        self.step = float(step)
        self.dstar = {n: optimal_delta(n)[0]
                      for n in set(self.links) | ({FIG9_LINKS} if self.fig9 else set())}

    # fixed values and grids, all in degrees (deg/s for omega)
    def alpha_fixed_deg(self, n):
        """Return the fixed alpha [deg] of the omega and delta sweeps: 30, or 20 for N > 10."""
        return 30.0 if n <= 10 else 20.0

    def alpha_max_deg(self, n):
        """
        Return the largest alpha [deg]: 60, or 40 for N > 10, the paper's Fig. 7 ranges.

        The paper cut the N = 20 range at 40 deg for head-tail collision; the reference
        shape of the N = 20 robot (delta = 11.7 deg) already crosses itself from 30 deg,
        which runs.csv marks (``self_intersecting``) rather than dropping the points.
        """
        return 60.0 if n <= 10 else 40.0

    omega_fixed_deg = 70.0
    # a second, small amplitude for the viscous delta sweep (cheap): Proposition 1 is a
    # small-amplitude result
    alpha_small_deg = 5.0

    def fig10_alphas_deg(self, friction, n):
        """Return the amplitudes [deg] of the Fig. 10 delta sweeps."""
        if friction == 'viscous':
            return (self.alpha_fixed_deg(n), self.alpha_small_deg)
        return (self.alpha_fixed_deg(n),)

    def alpha_grid_deg(self, n):
        """Return the alpha grid of Fig. 7 [deg]."""
        amax = self.alpha_max_deg(n)
        if self.quick:
            grid = [2.5, 5.0, 10.0, 20.0, 40.0, 60.0]
        else:
            grid = [2.5, 5.0, 7.5, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 50.0, 60.0]
        return np.array([a for a in grid if a <= amax + 1e-9] + ([] if amax in grid else [amax]))

    def omega_grid_deg(self):
        """Return the omega grid of Figs. 8 and 9 [deg/s]."""
        return np.arange(10.0, 301.0, 40.0 if self.quick else 15.0)

    def fig9_omega_grid_deg(self):
        """Return the omega grid of Fig. 9 [deg/s] (coarser in quick mode)."""
        return np.arange(10.0, 301.0, 56.0) if self.quick else self.omega_grid_deg()

    def delta_grid_deg(self, n):
        """Return the delta grid of Fig. 10 [deg]: 0..min(180, 2 delta*)."""
        top = min(180.0, 2.0 * math.degrees(self.dstar[n]))
        return np.linspace(0.0, top, 13 if self.quick else 25)

    def simplified_cases(self):
        """Return (N, alpha [m], omega [deg/s], phi0 [m]) of the (28) comparison."""
        def amp(n):
            return 0.05 if n <= 10 else 0.03
        ref = 10 if 10 in self.links else self.links[-1]
        phi0 = min(0.02, 0.25 * phi0_threshold(ref, SimplifiedCoeffs()))
        if self.quick:
            cases = [(self.links[0], amp(self.links[0]), 70.0, 0.0)]
        else:
            cases = [(n, amp(n), 70.0, 0.0) for n in self.links]
            cases.append((ref, amp(ref), 140.0, 0.0))
        cases.append((ref, amp(ref), 70.0, phi0))
        return cases

    def describe(self):
        """Return the sweep ranges and fixed values as text lines."""
        lines = [f'links N = {", ".join(map(str, self.links))}; friction: '
                 f'{", ".join(self.frictions)}; T = {DURATION:g} s from rest; kp = 20, kd = 5; '
                 'SnakeParams defaults (L = 0.14 m, m = 1 kg, J = 0.0016 kg m^2, '
                 'c_t = 0.5, c_n = 3, mu_t = 0.1, mu_n = 0.4)']
        for n in self.links:
            a = self.alpha_grid_deg(n)
            d = self.delta_grid_deg(n)
            lines.append(
                f'N = {n}: Fig. 7 alpha {a[0]:g}..{a[-1]:g} deg ({len(a)} points, omega '
                f'{self.omega_fixed_deg:g} deg/s, delta* = {math.degrees(self.dstar[n]):.2f} '
                f'deg); Figs. 8/10 fixed alpha {self.alpha_fixed_deg(n):g} deg; Fig. 10 delta '
                f'0..{d[-1]:.1f} deg ({len(d)} points, step {d[1] - d[0]:.2f} deg, omega '
                f'{self.omega_fixed_deg:g} deg/s)')
        w = self.omega_grid_deg()
        lines.append(f'Fig. 8 omega {w[0]:g}..{w[-1]:g} deg/s ({len(w)} points, step '
                     f'{w[1] - w[0]:g}), delta = delta*')
        if self.fig9:
            w9 = self.fig9_omega_grid_deg()
            lines.append(f'Fig. 9: N = {FIG9_LINKS}, alpha {self.alpha_fixed_deg(FIG9_LINKS):g} '
                         f'deg, omega {w9[0]:g}..{w9[-1]:g} deg/s ({len(w9)} points), delta = '
                         f'{FIG9_DELTA_DEG:g} deg and delta* = '
                         f'{math.degrees(self.dstar[FIG9_LINKS]):.2f} deg')
        lines.append(f'solvers: viscous adaptive Dormand-Prince rtol = atol = {VISCOUS_TOL:g}; '
                     f'Coulomb (exact sign) stick-slip time-stepping, step {self.step:g} s')
        return lines


def make_plan(args):
    """Return the :class:`Plan` of parsed ``args``."""
    return Plan(quick=args.quick, links=args.links, frictions=args.friction,
                only=getattr(args, 'only', None), step=args.step)


def _complex_task(plan, friction, n, alpha_deg, omega_deg, delta_rad, fine=False):
    task = dict(kind='complex', friction=friction, n_links=int(n),
                alpha=math.radians(float(alpha_deg)), omega=math.radians(float(omega_deg)),
                delta=float(delta_rad), phi0=0.0, duration=DURATION)
    if friction == 'viscous':
        tol = VISCOUS_TOL_FINE if fine else VISCOUS_TOL
        task.update(method='adaptive', rtol=tol, atol=tol, step=None)
    else:
        task.update(method='stick-slip', rtol=None, atol=None,
                    step=plan.step * (0.5 if fine else 1.0))
    return task


def _task_key(task):
    out = []
    for k in sorted(task):
        if k == 'figures':
            continue
        v = task[k]
        out.append((k, round(v, 12) if isinstance(v, float) else v))
    return tuple(out)


class _TaskList:
    def __init__(self):
        self.tasks = []
        self.index = {}

    def add(self, task, figure):
        key = _task_key(task)
        i = self.index.get(key)
        if i is None:
            i = self.index[key] = len(self.tasks)
            task = dict(task, figures=[])
            self.tasks.append(task)
        if figure not in self.tasks[i]['figures']:
            self.tasks[i]['figures'].append(figure)
        return i


def build_tasks(plan):
    """
    Return the unique runs of ``plan``: plain (picklable) dicts with their ``figures``.

    Parameters
    ----------
    plan : Plan
        What to run.

    Returns
    -------
    list of dict

    """
    tl = _TaskList()
    for fr in plan.frictions:
        for n in plan.links:
            ds = plan.dstar[n]
            if 'fig7' in plan.parts:
                for a in plan.alpha_grid_deg(n):
                    tl.add(_complex_task(plan, fr, n, a, plan.omega_fixed_deg, ds), 'fig7')
            if 'fig8' in plan.parts:
                for w in plan.omega_grid_deg():
                    tl.add(_complex_task(plan, fr, n, plan.alpha_fixed_deg(n), w, ds), 'fig8')
            if 'fig10' in plan.parts:
                for a in plan.fig10_alphas_deg(fr, n):
                    for d in plan.delta_grid_deg(n):
                        tl.add(_complex_task(plan, fr, n, a, plan.omega_fixed_deg,
                                             math.radians(d)), 'fig10')
            if 'convergence' in plan.parts:
                omegas = [plan.omega_fixed_deg]
                if not plan.quick:
                    omegas.append(plan.omega_grid_deg()[-1])
                for w in omegas:
                    for fine in (False, True):
                        tl.add(_complex_task(plan, fr, n, plan.alpha_fixed_deg(n), w, ds,
                                             fine=fine), 'convergence')
        if plan.fig9:
            n = FIG9_LINKS
            for d in (plan.dstar[n], math.radians(FIG9_DELTA_DEG)):
                for w in plan.fig9_omega_grid_deg():
                    tl.add(_complex_task(plan, fr, n, plan.alpha_fixed_deg(n), w, d), 'fig9')
    if 'simplified' in plan.parts:
        for n, a, w, p0 in plan.simplified_cases():
            tl.add(dict(kind='simplified', friction=None, n_links=int(n), alpha=float(a),
                        omega=math.radians(w), delta=optimal_delta(n)[0], phi0=float(p0),
                        duration=SIMPLIFIED_DURATION, method='solve_ivp-DOP853',
                        rtol=SIMPLIFIED_RTOL, atol=SIMPLIFIED_ATOL, step=None), 'simplified')
    for i, t in enumerate(tl.tasks):
        t['run_id'] = i
    return tl.tasks
