"""Gait figures of merit (snake_ros/core/metrics.py) against independent computations.

Also the gait periods and their averages (core/periods.py, the one definition the demo,
the monitor and analyze use) against motions whose averages are known in closed form,
and the range where (28) holds (core/averaging.py) against runs that the fit did not use.

The references: the plain numpy model integrated by ``solve_ivp`` with the torques of
the numpy linearising law (``complex_model.linearizing_torques``) and (12); and the
work-energy balance of the complex model (joint work = kinetic energy change +
friction dissipation, both from ``complex_model``), which checks the torques of both
methods, including the stick-slip method's sticking forces.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from snake_ros.core import complex_model as cm
from snake_ros.core import kernels
from snake_ros.core import metrics as M
from snake_ros.core import periods
from snake_ros.core.averaging import predict, validity_range, validity_statement
from snake_ros.core.gait import law12, references
from snake_ros.core.params import ControllerGains, GaitParams, SnakeParams
from snake_ros.core.simulate import plain_closed_loop_rhs, reduced_to_full, run_complex


def test_period_and_windows():
    omega = math.radians(70.0)
    period = 360.0 / 70.0
    assert M.gait_period(omega) == pytest.approx(period, rel=1e-14)
    assert M.run_duration(omega) == pytest.approx(10.0 + 2.0 * period, rel=1e-14)
    start, end = M.steady_window(omega)
    assert start == 10.0 and end == pytest.approx(10.0 + 2.0 * period, rel=1e-14)
    assert M.last_periods(12.0, omega) == pytest.approx((12.0 - period, 12.0))
    assert M.last_periods(20.0, omega, 3) == pytest.approx((20.0 - 3.0 * period, 20.0))
    # the steady window is the last two periods of a run
    assert M.last_periods(M.run_duration(omega), omega, 2) == pytest.approx((start, end))
    for bad in (0.0, -1.0, float('nan'), float('inf')):
        with pytest.raises(ValueError, match='omega'):
            M.gait_period(bad)
    with pytest.raises(ValueError, match='count'):
        M.last_periods(10.0, omega, 0)


def _line_motion(t, v=(0.3, -0.1), h0=math.pi - 0.2, rate=0.4):
    """A CM moving at the constant velocity v while the heading turns at ``rate``."""
    t = np.asarray(t, float)
    p = np.outer(t, v)
    heading = h0 + rate * t
    wrapped = np.angle(np.exp(1j * heading))  # jumps by 2 pi where it passes pi
    return p, heading, wrapped


def _expected(t, start, end, v=(0.3, -0.1), h0=math.pi - 0.2, rate=0.4):
    """v_t, v_n, turn of :func:`_line_motion` over [start, end], written out."""
    t = np.asarray(t, float)
    hbar = float(np.mean(h0 + rate * t[(t >= start) & (t <= end)]))
    c, s = math.cos(hbar), math.sin(hbar)
    return c * v[0] + s * v[1], -s * v[0] + c * v[1], rate


def test_last_period_is_the_window_before_the_end():
    omega = 2.0 * math.pi / 1.5  # P = 1.5 s
    t = np.arange(0.0, 4.0, 0.035)  # the window's ends fall between the samples
    p, _, wrapped = _line_motion(t)
    last = periods.last_period_average(t, p, np.unwrap(wrapped), omega)
    assert last['t_end'] == t[-1] and last['t_start'] == pytest.approx(t[-1] - 1.5)
    expected = _expected(t, t[-1] - 1.5, t[-1])
    assert (last['v_t'], last['v_n'], last['turn_rate']) == pytest.approx(expected, rel=1e-9)
    # two periods, and a record shorter than the window has none
    two = periods.last_period_average(t, p, np.unwrap(wrapped), omega, count=2)
    assert two['t_start'] == pytest.approx(t[-1] - 3.0)
    short = t <= 1.4
    assert periods.last_period_average(t[short], p[short], wrapped[short], omega) is None
    # the consecutive periods tile [after, ...) with whole periods
    rows = periods.period_averages(t, p, wrapped, omega, after=0.2)
    np.testing.assert_allclose(rows[:, 0], [1.7, 3.2])
    for end, v_t, v_n, turn in rows:
        assert (v_t, v_n, turn) == pytest.approx(_expected(t, end - 1.5, end), rel=1e-9)
    with pytest.raises(ValueError, match='not inside'):
        periods.window_average(t, p, wrapped, -1.0, 1.0)


def test_validity_range_interpolates_and_never_extrapolates():
    alphas = np.radians([2.5, 5.0, 10.0])
    # e = -b alpha^2 is linear in alpha^2: the crossing of 10 % is where b alpha^2 = 0.1
    b = 4.0
    r = validity_range(alphas, -b * alphas ** 2)
    assert r['kind'] == 'measured'
    assert r['alpha_max'] == pytest.approx(math.sqrt(0.1 / b), rel=1e-12)
    r = validity_range(alphas, [0.01, -0.02, 0.05])
    assert r['kind'] == 'at_least' and r['alpha_max'] == pytest.approx(alphas[-1])
    r = validity_range(alphas, [0.3, float('inf'), 0.01])
    assert r['kind'] == 'none' and r['alpha_max'] is None
    with pytest.raises(ValueError):
        validity_range(alphas, [0.1, 0.2])
    gait = GaitParams(alpha=math.radians(30.0))
    text = validity_statement(validity_range(alphas, -b * alphas ** 2), gait)
    assert text['status'] == 'beyond'
    assert text['text'].startswith('(28) holds within 10 % up to alpha \u2248 9.1 deg for this '
                                   'robot; this gait (alpha = 30 deg) is beyond it, so a gap')
    small = validity_statement(validity_range(alphas, -b * alphas ** 2),
                               GaitParams(alpha=math.radians(5.0)))
    assert small['status'] == 'within' and 'is within it' in small['text']
    unknown = validity_statement(None, gait, 'c1..c4 given')
    assert unknown['status'] == 'unknown' and 'not known (c1..c4 given)' in unknown['text']


def test_fitted_range_holds_for_runs_the_fit_did_not_use():
    """The fit's 10 % amplitude bound separates independent runs below and above it."""
    from snake_ros.core.fitting import cycle_average, fit_coefficients
    snake = SnakeParams()  # the paper's N = 10 viscous robot
    coeffs, report = fit_coefficients(snake)
    rng = report['validity']
    assert rng['kind'] == 'measured'
    amax = rng['alpha_max']
    assert math.radians(2.5) < amax < math.radians(10.0)
    errors = []
    for factor in (0.85, 1.25):
        gait = GaitParams(alpha=factor * amax, omega=rng['omega'], delta=rng['delta'])
        run = run_complex(snake, gait, duration=40.0, n_samples=2001)
        measured = cycle_average(run, 15.0)[0]
        errors.append(measured / predict(snake.n_links, gait, coeffs, snake.mass).v_t - 1.0)
    assert abs(errors[0]) < 0.1 < abs(errors[1]), errors
    # (28) with the fitted ratio is the small-amplitude limit: at 1 deg within 1 %
    gait = GaitParams(alpha=math.radians(1.0), omega=rng['omega'], delta=rng['delta'])
    run = run_complex(snake, gait, duration=40.0, n_samples=2001)
    v = cycle_average(run, 15.0)[0]
    assert v == pytest.approx(predict(snake.n_links, gait, coeffs, snake.mass).v_t, rel=0.01)


def _plain_figures(snake, gait, gains, samples_per_period=400):
    """Steady speed, power and peak torque from the plain numpy model (solve_ivp)."""
    start, end = M.steady_window(gait.omega)
    t = np.linspace(start, end, 2 * samples_per_period + 1)
    sol = solve_ivp(plain_closed_loop_rhs, (0.0, end), cm.straight_state(snake), method='DOP853',
                    t_eval=t, rtol=1e-10, atol=1e-10, args=(snake, gait, gains))
    assert sol.status == 0
    n = snake.n_links
    u = np.empty((len(t), n - 1))
    phid = np.empty((len(t), n - 1))
    for i, (ti, x) in enumerate(zip(t, sol.y.T)):
        theta, _, thetadot, _ = cm.state_views(x, n)
        refs = references(gait.omega * ti, n, gait)
        ubar = law12(cm.joint_angles(theta), cm.joint_angles(thetadot), refs, gains)
        u[i] = cm.linearizing_torques(x, ubar, snake)
        phid[i] = cm.joint_angles(thetadot)
    p = sol.y[n:n + 2].T
    speed = float(np.hypot(*(p[-1] - p[0]))) / (end - start)
    power = np.trapezoid(np.maximum(u * phid, 0.0).sum(axis=1), t) / (end - start)
    return speed, power, float(np.abs(u).max())


def test_viscous_against_the_plain_model():
    """A small robot (N = 5): every figure against the plain model's, sampled densely."""
    snake = SnakeParams(n_links=5)
    gait = GaitParams(alpha=math.radians(25.0), omega=math.radians(90.0),
                      delta=math.radians(50.0))
    gains = ControllerGains()
    speed, power, peak = _plain_figures(snake, gait, gains)
    m = M.evaluate_gait(snake, gait, gains, rtol=1e-10, atol=1e-10, samples_per_period=400)
    assert m.ok and m.method == 'adaptive'
    assert m.steady_speed == pytest.approx(speed, rel=1e-6)
    assert m.power == pytest.approx(power, rel=1e-6)
    assert m.peak_torque == pytest.approx(peak, rel=1e-6)
    assert m.cost_of_transport == pytest.approx(power / (5 * 1.0 * 9.81 * speed), rel=1e-6)
    # the default settings (rtol 1e-3, 32 samples per period) stay within 1 %
    d = M.evaluate_gait(snake, gait, gains)
    for got, ref in ((d.steady_speed, speed), (d.power, power), (d.peak_torque, peak)):
        assert got == pytest.approx(ref, rel=1e-2)


def _energy_balance(snake, gait, m, step=None):
    """(mean joint power, kinetic energy change / duration + mean friction dissipation)."""
    gains = ControllerGains()
    data = kernels.reduced_data(snake, gait, gains)
    start, end = m.window
    if step is None:
        t = m.samples['t']
        _, ys, _ = kernels.dopri5(kernels.KIND_REDUCED, 0.0, np.zeros(6), end, 1e-10, 1e-10,
                                  math.inf, t, data)
    else:  # the states at the ends of the steps, as evaluate_gait integrates them
        k = len(m.samples['t'])
        t = start + (end - start) * np.arange(k + 1) / k
        y0, _, _ = kernels.stick_slip_integrate(0.0, np.zeros(6), start,
                                                start / math.ceil(start / step - 1e-9),
                                                np.empty(0), data, 1e-10)
        _, ys, _ = kernels.stick_slip_integrate(start, y0, end, (end - start) / k, t, data,
                                                1e-10)
    x = reduced_to_full(t, ys, snake, gait, gains)
    ke = np.array([cm.kinetic_energy(xi, snake) for xi in x])
    fp = np.array([cm.friction_power(xi, snake) for xi in x])
    if step is None:
        dissipated = -np.trapezoid(fp, t) / (end - start)
    else:
        dissipated = -fp[1:].mean()
    return m.mean_joint_power, (ke[-1] - ke[0]) / (end - start) + dissipated


def test_energy_balance_viscous():
    snake = SnakeParams()
    gait = GaitParams()
    m = M.evaluate_gait(snake, gait, rtol=1e-10, atol=1e-10, samples_per_period=256,
                        keep_samples=True)
    joint, balance = _energy_balance(snake, gait, m)
    assert joint == pytest.approx(balance, rel=1e-6)
    assert m.power >= joint > 0.0


@pytest.mark.parametrize('alpha_deg,omega_deg', [(30.0, 70.0), (45.0, 150.0)])
def test_energy_balance_coulomb_stick_slip(alpha_deg, omega_deg):
    """The stick-slip torques (sticking forces recovered) do the work friction takes."""
    snake = SnakeParams(friction='coulomb')
    gait = GaitParams(alpha=math.radians(alpha_deg), omega=math.radians(omega_deg))
    step = 2e-3
    m = M.evaluate_gait(snake, gait, step=step, keep_samples=True)
    assert m.ok and m.method == 'stick-slip'
    joint, balance = _energy_balance(snake, gait, m, step=step)
    # first order in the step: within 0.5 % at 2 ms (about 1e-3 at 5 ms, checked)
    assert joint == pytest.approx(balance, rel=5e-3)


def test_coulomb_converges_in_the_step():
    snake = SnakeParams(friction='coulomb')
    a = M.evaluate_gait(snake, step=4e-3)
    b = M.evaluate_gait(snake, step=1e-3)
    assert a.steady_speed == pytest.approx(b.steady_speed, rel=2e-3)
    assert a.power == pytest.approx(b.power, rel=1e-2)
    assert a.peak_torque == pytest.approx(b.peak_torque, rel=5e-2)


def test_figures_are_consistent():
    for friction in ('viscous', 'coulomb'):
        snake = SnakeParams(friction=friction, n_links=6)
        m = M.evaluate_gait(snake, GaitParams(alpha=0.4, omega=2.0, delta=0.7))
        assert m.ok
        assert m.steady_speed > 0.0 and m.peak_torque > 0.0
        assert m.power >= max(m.mean_joint_power, 0.0)
        assert m.cost_of_transport == pytest.approx(
            m.power / (6 * snake.mass * snake.gravity * m.steady_speed), rel=1e-12)
        d = m.to_dict()
        assert d['window'] == [10.0, pytest.approx(10.0 + 2 * math.pi)]


def test_no_motion_no_speed():
    """Without amplitude the body stays straight and at rest: speed 0, power 0, CoT inf."""
    m = M.evaluate_gait(SnakeParams(), GaitParams(alpha=0.0))
    assert m.ok and m.steady_speed == 0.0 and m.power == 0.0 and m.peak_torque == 0.0
    assert math.isinf(m.cost_of_transport) and m.to_dict()['cost_of_transport'] is None


def test_bad_arguments():
    with pytest.raises(ValueError, match='stick-slip'):
        M.evaluate_gait(SnakeParams(), method='stick-slip')
    with pytest.raises(ValueError, match='periods'):
        M.evaluate_gait(periods=0)
    with pytest.raises(ValueError, match='samples_per_period'):
        M.evaluate_gait(samples_per_period=2)
    with pytest.raises(ValueError, match='step'):
        M.evaluate_gait(SnakeParams(friction='coulomb'), step=0.0)
