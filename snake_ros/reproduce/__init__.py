"""
``snake-ros reproduce``: the paper's Section VI (Figs. 6-10) rerun and checked.

Reruns the simulation study of Liljebaeck et al. (IROS 2010, Section VI) on the
complex model (4) with the paper's parameters (``SnakeParams`` defaults, T =
10 s from rest, kp = 20, kd = 5) and writes into ``--out`` (default
``./reproduction``):

``fig6.png``
    max k_delta (26) and its maximiser against N = 2..30, with the paper's four
    quoted maximisers beside the computed ones.
``fig7.png`` ... ``fig10.png``
    the average velocity (30) against alpha, omega, omega with delta = 20 deg
    (N = 20) and delta, one panel per friction model and N, with Proposition 1's
    scaling (fitted on the small-parameter end) dashed; the runs whose gait's
    reference shape crosses itself hollow.
``runs.csv``
    every run: parameters (SI and degrees), solver settings, (30), solver stats,
    and whether the gait's reference shape crosses itself (``self_intersecting``)
    or comes closer than the body width (``self_colliding``).
``report.md``
    each claim of Proposition 1 and Section VI with the measured verdict, the
    self-intersecting gaits, the simplified model (7) against (28), and the
    solver convergence checks.

The runs are spread over a ``concurrent.futures`` executor: a
``ProcessPoolExecutor`` (``--jobs``, default ``os.cpu_count()``) or, with
``--dask ADDRESS``, ``dask.distributed``'s ``Client.get_executor()``, so the
same sweep can be handed to a cluster. ``--jobs 1`` runs in-process.

The modules: :mod:`.plan` (what to run), :mod:`.runner` (running it),
:mod:`.statistics` (the verdicts), :mod:`.figures`, :mod:`.runs_csv`,
:mod:`.report` (``report.md`` from ``report_template.md``), :mod:`.command`
(the arguments and :func:`run`).
"""

from .command import add_arguments, run
from .plan import build_tasks, make_plan, Plan
from .runner import execute, run_task
from .runs_csv import CSV_COLUMNS
from .statistics import (analyse, exponent_range, first_maximum, linear_departure,
                         loglog_slope, peak_delta)

__all__ = ['add_arguments', 'run', 'make_plan', 'build_tasks', 'run_task', 'execute',
           'CSV_COLUMNS', 'Plan', 'analyse', 'exponent_range', 'first_maximum',
           'linear_departure', 'loglog_slope', 'peak_delta']
