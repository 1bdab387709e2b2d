"""
Running the tasks of :func:`~.plan.build_tasks` on a ``concurrent.futures`` executor.

A ``ProcessPoolExecutor`` (``jobs`` workers, default ``os.cpu_count()``) or,
with a dask address, ``dask.distributed``'s ``Client.get_executor()``, so the
same sweep can be handed to a cluster; ``jobs`` = 1 runs in-process.
"""

import concurrent.futures as cf
import os
import sys

import numpy as np
from tqdm import tqdm

from .plan import COULOMB_STEP, FRICTIONS, N_SAMPLES
from ..core.averaging import predict
from ..core.collision import BODY_WIDTH, gait_verdict
from ..core.params import ControllerGains, GaitParams, SimplifiedCoeffs, SnakeParams
from ..core.simplified_run import run_simplified, transient_time
from ..core.simulate import run_complex


def run_task(task):
    """
    Run one task of :func:`build_tasks` (in a worker); return its result dict.

    Parameters
    ----------
    task : dict
        One element of :func:`build_tasks`.

    Returns
    -------
    dict
        ``run_id``, ``average_velocity`` [m/s], ``wall_time_s``, solver stats, for
        the complex model :func:`self_collision`'s verdicts and, for the simplified
        model, the cycle averages and the prediction (28).

    """
    gains = ControllerGains(kp=20.0, kd=5.0)
    gait = GaitParams(alpha=task['alpha'], omega=task['omega'], delta=task['delta'],
                      phi0=task['phi0'])
    out = dict(run_id=task['run_id'])
    if task['kind'] == 'complex':
        snake = SnakeParams(n_links=task['n_links'], friction=task['friction'])
        if task['method'] == 'adaptive':
            r = run_complex(snake, gait, gains, task['duration'], rtol=task['rtol'],
                            atol=task['atol'], n_samples=N_SAMPLES, method='adaptive')
        else:
            r = run_complex(snake, gait, gains, task['duration'], n_samples=N_SAMPLES,
                            method='stick-slip', step=task['step'])
        s = r.summary()
        out.update(average_velocity=s['average_velocity'], wall_time_s=s['wall_time_s'],
                   rhs_evaluations=s['rhs_evaluations'], steps=s['steps'],
                   rejected_steps=s['rejected_steps'],
                   newton_iterations=r.meta.get('newton_iterations'), status=s['status'],
                   step=r.meta.get('step'), final_heading=s['final_heading'],
                   path_velocity=_path_length(r.p) / r.duration, **self_collision(task))
    else:
        coeffs = SimplifiedCoeffs()
        r = run_simplified(task['n_links'], gait, gains, coeffs, 1.0, task['duration'],
                           task['rtol'], task['atol'], 2)
        s = r.summary()
        after = transient_time(gains, coeffs, 1.0)
        v_t, v_n, v_th = r.cycle_average(after)
        p = predict(task['n_links'], gait, coeffs, 1.0)
        out.update(average_velocity=s['average_velocity'], wall_time_s=s['wall_time_s'],
                   rhs_evaluations=s['rhs_evaluations'], steps=s['steps'],
                   rejected_steps=None, newton_iterations=None, status=s['status'],
                   final_heading=s['final_heading'], path_velocity=None,
                   cycle=(v_t, v_n, v_th), after=after, pred=(p.v_t, p.v_n, p.v_theta))
    if out['status'] < 0:
        raise RuntimeError(f'run {task["run_id"]} failed (status {out["status"]}): {task}')
    return out


def self_collision(task):
    """
    Whether the reference shape of a complex-model task's gait meets itself (issue 18).

    The joint angles (9), phi_i = alpha sin(psi + (i - 1) delta) + phi0, over a gait
    cycle psi in [0, 2 pi), links as segments of the default length L = 0.14 m
    (``SnakeParams``), decided by :func:`snake_ros.core.collision.gait_verdict` (about
    a millisecond; the model itself has no contact between links).

    Parameters
    ----------
    task : dict
        A ``kind`` = ``'complex'`` element of :func:`build_tasks` (angles in rad).

    Returns
    -------
    dict
        ``self_intersecting``: two non-adjacent links touch or cross at some phase;
        ``self_colliding``: they come closer than ``BODY_WIDTH`` (0.051 m) or cross.

    """
    snake = SnakeParams(n_links=task['n_links'])
    v = gait_verdict(snake.n_links, snake.link_length, task['alpha'], task['delta'],
                     task['phi0'], body_width=BODY_WIDTH)
    return dict(self_intersecting=v['crosses'], self_colliding=v['collides'])


def _path_length(p):
    return float(np.sum(np.hypot(np.diff(p[:, 0]), np.diff(p[:, 1]))))


def _warm_worker():
    """Load the compiled kernels (numba cache) once per worker process."""
    for fr in FRICTIONS:
        run_complex(SnakeParams(n_links=3, friction=fr), GaitParams(), duration=0.02,
                    n_samples=2, step=1e-2)


def task_cost(task):
    if task['kind'] == 'simplified':
        return 500.0
    if task['method'] == 'adaptive':
        return 1.0 if task['rtol'] >= 1e-4 else 10.0
    return (10.0 + 5.0 * task['n_links']) * (COULOMB_STEP / task['step'])


def _progress(total, enabled):
    return tqdm(total=total, file=sys.stderr, unit='run', desc='reproduce',
                disable=not (enabled and sys.stderr.isatty()), leave=False)


class Runner:
    """
    A ``concurrent.futures`` executor for the runs and the figures.

    Parameters
    ----------
    jobs : int, optional
        Worker processes of the ``ProcessPoolExecutor`` (default ``os.cpu_count()``);
        1 runs everything in-process.
    dask_address : str, optional
        A dask.distributed scheduler; its ``Client.get_executor()`` is used instead.

    """

    def __init__(self, jobs=None, dask_address=None):
        self.jobs = jobs or os.cpu_count() or 1
        self.client = None
        self.executor = None
        if dask_address:
            try:
                from distributed import Client
            except ImportError as exc:
                raise ValueError(f'--dask needs dask.distributed ({exc})') from None
            try:
                self.client = Client(dask_address, timeout='20s')
            except (OSError, TimeoutError) as exc:
                raise ValueError(f'cannot connect to the dask scheduler at '
                                 f'{dask_address!r}: {exc}') from None
            self.client.run(_warm_worker)
            self.executor = self.client.get_executor()
        elif self.jobs > 1:
            self.executor = cf.ProcessPoolExecutor(max_workers=self.jobs,
                                                   initializer=_warm_worker)

    def submit(self, fn, *args):
        """``executor.submit``; in-process, run now and return a finished future."""
        if self.executor is not None:
            return self.executor.submit(fn, *args)
        fut = cf.Future()
        try:
            fut.set_result(fn(*args))
        except Exception as exc:  # noqa: B902 - handed to the caller via the future
            fut.set_exception(exc)
        return fut

    def run_tasks(self, tasks, progress=True):
        """Run ``tasks`` (longest first); return :func:`run_task`'s results in task order."""
        order = sorted(range(len(tasks)), key=lambda i: -task_cost(tasks[i]))
        results = [None] * len(tasks)
        bar = _progress(len(tasks), progress)
        try:
            if self.executor is None:
                for i in order:
                    results[i] = run_task(tasks[i])
                    bar.update()
            else:
                futures = {self.executor.submit(run_task, tasks[i]): i for i in order}
                for fut in cf.as_completed(futures):
                    results[futures[fut]] = fut.result()
                    bar.update()
        finally:
            bar.close()
        return results

    def close(self):
        """Shut the executor (and the dask client) down."""
        if self.executor is not None:
            if isinstance(self.executor, cf.ProcessPoolExecutor):
                self.executor.shutdown(wait=True, cancel_futures=True)
            else:  # dask's ClientExecutor has no cancel_futures
                self.executor.shutdown(wait=True)
            self.executor = None
        if self.client is not None:
            self.client.close()
            self.client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def execute(tasks, jobs=None, dask_address=None, progress=True):
    """
    Run ``tasks`` on an executor; return the results in task order.

    Parameters
    ----------
    tasks : list of dict
        From :func:`build_tasks`.
    jobs : int, optional
        Worker processes of the ``ProcessPoolExecutor`` (default ``os.cpu_count()``);
        1 runs in-process.
    dask_address : str, optional
        A dask.distributed scheduler; its ``Client.get_executor()`` is used instead.
    progress : bool
        Show a tqdm bar on stderr (only when it is a TTY).

    Returns
    -------
    list of dict
        :func:`run_task`'s results, ``results[i]`` for ``tasks[i]``.

    """
    with Runner(jobs, dask_address) as runner:
        return runner.run_tasks(tasks, progress)
