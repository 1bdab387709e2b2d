"""
core.guidance: the path, the LOS law, segment switching, settling; the guided closed loop.

Geometry is checked against formulas written here independently (complex
numbers, dense sampling); the closed loop against run_held / run_complex with
the heading controller off, and for convergence onto the paper's test paths
with the paper's viscous and Coulomb robots (offline, a few seconds each).
"""

import cmath
import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from snake_ros.core.guidance import (GuidanceParams, heading_offset, load_path_file,
                                     LOSGuidance, parse_waypoints, Path, path_from_argument,
                                     path_to_text, PathError, settling)
from snake_ros.core.guided_run import run_guided
from snake_ros.core.params import GaitParams, SnakeParams
from snake_ros.core.simulate import run_complex, run_held

coord = st.floats(-50.0, 50.0, allow_nan=False)


# ---------------------------------------------------------------- the path

@pytest.mark.parametrize('points,message', [
    ([], 'at least 2 points, got 0'),
    ([(1.0, 2.0)], 'at least 2 points, got 1'),
    ([(0.0, 0.0), (math.nan, 1.0)], 'point 1 (nan, 1.0) is not finite'),
    ([(0.0, 0.0), (1.0, math.inf)], 'not finite'),
    ([(0.0, 0.0), (1.0, 1.0), (1.0, 1.0)], 'segment 1 (points 1 and 2'),
    ([(0.0, 0.0, 0.0), (1.0, 1.0, 1.0)], 'shape (k, 2)'),
    ([('a', 'b'), (1, 2)], 'must be numbers'),
])
def test_invalid_paths_are_rejected_with_the_reason(points, message):
    with pytest.raises(PathError) as err:
        Path.from_points(points)
    assert message in str(err.value)


def test_path_geometry():
    path = Path.from_points([(0, 0), (3, 4), (3, 10)])
    np.testing.assert_allclose(path.lengths, [5.0, 6.0])
    np.testing.assert_allclose(path.angles, [math.atan2(4, 3), math.pi / 2])
    np.testing.assert_allclose(path.starts, [0.0, 5.0])
    assert path.length == 11.0 and path.n_segments == 2
    with pytest.raises(ValueError):
        path.points[0, 0] = 1.0  # read-only


@given(st.lists(st.tuples(coord, coord), min_size=2, max_size=6), coord, coord)
@settings(max_examples=60, deadline=None)
def test_errors_and_distance_against_complex_numbers(points, px, py):
    try:
        path = Path.from_points(points)
    except PathError:
        return
    p = complex(px, py)
    best = math.inf
    for k in range(path.n_segments):
        a, b = complex(*points[k]), complex(*points[k + 1])
        z = (p - a) / ((b - a) / abs(b - a))  # p in the segment's frame: (s, e)
        s, e = path.errors(k, (px, py))
        assert s == pytest.approx(z.real, abs=1e-9) and e == pytest.approx(z.imag, abs=1e-9)
        # the nearest point of the segment, by dense sampling (and its ends exactly)
        u = np.linspace(0.0, 1.0, 2001)
        best = min(best, float(np.abs(a + u * (b - a) - p).min()))
    tol = abs(best) * 1e-3 + 2e-3 * float(path.lengths.max())  # the sampling's spacing
    assert float(path.distance((px, py))) == pytest.approx(best, abs=tol)
    assert float(path.distance((px, py))) <= best + 1e-12


def test_waypoint_text_and_files(tmp_path):
    path = parse_waypoints('0,0.5 30,0.5')
    np.testing.assert_array_equal(path.points, [[0, 0.5], [30, 0.5]])
    assert parse_waypoints('1,2; 3,4').n_segments == 1
    again = parse_waypoints(path_to_text(parse_waypoints('0.1,-0.7 1e-3,2.5 7,7')))
    np.testing.assert_array_equal(again.points, [[0.1, -0.7], [1e-3, 2.5], [7, 7]])
    for bad, msg in (('0,0 1', "waypoint 1 '1'"), ('0,0 1,2,3', 'two numbers'),
                     ('0,0 x,1', 'two numbers'), ('2,2', 'at least 2'), ('', 'got 0')):
        with pytest.raises(PathError, match=msg):
            parse_waypoints(bad)
    f = tmp_path / 'p.yaml'
    f.write_text('waypoints: [[0, 0.5], [5, 0.5], [5, 10]]\n')
    assert load_path_file(f).n_segments == 2
    assert path_from_argument(str(f)).length == 14.5
    f.write_text('- [0, 0]\n- [1, 1]\n')
    assert load_path_file(f).n_segments == 1
    for text, msg in (('waypoints: [[0, 0], [0, 0]]', 'zero length'), ('a: 1', 'no waypoints'),
                      ('[[0, true], [1, 1]]', 'pairs of numbers'), ('[', 'not valid YAML')):
        f.write_text(text)
        with pytest.raises(PathError, match=msg):
            load_path_file(f)
    with pytest.raises(PathError, match='cannot read'):
        load_path_file(tmp_path / 'missing.yaml')


def test_guidance_params_are_checked():
    for bad in (dict(lookahead_distance=0.0), dict(lookahead_distance=math.nan),
                dict(acceptance_radius=-1.0), dict(acceptance_radius=math.inf)):
        with pytest.raises(ValueError):
            GuidanceParams(**bad)


# ---------------------------------------------------------------- the LOS law

@given(coord, coord, st.floats(0.05, 5.0))
@settings(max_examples=80, deadline=None)
def test_los_points_at_the_point_delta_ahead_of_the_projection(px, py, delta):
    """theta_ref is the direction from p to the point Delta ahead of p's projection."""
    a, b = complex(-3.0, 1.0), complex(40.0, 9.0)
    path = Path.from_points([(a.real, a.imag), (b.real, b.imag)])
    out = LOSGuidance(path, GuidanceParams(delta, 0.0)).update((px, py))
    p = complex(px, py)
    t = (b - a) / abs(b - a)
    s = ((p - a) * t.conjugate()).real
    target = a + (s + delta) * t
    expected = cmath.phase(target - p)
    assert math.remainder(out.heading_ref - expected, 2 * math.pi) == pytest.approx(0, abs=1e-9)
    assert out.cross_track_error == pytest.approx(((p - a) * t.conjugate()).imag, abs=1e-9)


def test_signs_left_is_positive_and_steers_right():
    path = parse_waypoints('0,0.5 30,0.5')
    out = LOSGuidance(path, GuidanceParams(0.7, 0.7)).update((0.0, 0.0))
    assert out.cross_track_error == pytest.approx(-0.5)  # the robot is right of the path
    assert out.heading_ref == pytest.approx(math.atan(0.5 / 0.7))  # so it turns left
    out = LOSGuidance(path, GuidanceParams(0.7, 0.7)).update((2.0, 1.2))
    assert out.cross_track_error == pytest.approx(0.7)
    assert out.heading_ref == pytest.approx(-math.pi / 4)


def test_switching_at_the_acceptance_radius_and_the_normal_and_done():
    path = parse_waypoints('0,0 4,0 4,4 0,4')
    g = LOSGuidance(path, GuidanceParams(1.0, 0.5))
    assert g.update((3.4, 0.3)).segment == 0  # 0.67 m from the end
    assert g.update((3.6, 0.2)).segment == 1  # 0.45 m from (4, 0)
    assert g.update((3.0, 3.0)).segment == 1
    out = g.update((3.9, 4.5))                # past the normal at (4, 4): s = 4.5 > 4
    assert out.segment == 2 and not out.done
    assert out.progress == pytest.approx(8.0 + 0.1)
    out = g.update((0.3, 4.2))               # within 0.5 m of the last point
    assert out.done and out.segment == 2
    out = g.update((-3.0, 4.4))             # done stays set; still along the last line
    assert out.done and out.heading_ref == pytest.approx(math.pi - math.atan(-0.4))
    # several segments at once: a CM already beyond the first two normals
    h = LOSGuidance(path, GuidanceParams(1.0, 0.0))
    assert h.update((4.5, 4.5)).segment == 2


def test_a_zero_radius_switches_at_the_normal_only():
    g = LOSGuidance(parse_waypoints('0,0 1,0 1,1'), GuidanceParams(1.0, 0.0))
    assert g.update((0.999, 0.0)).segment == 0
    assert g.update((1.0, 0.0)).segment == 1
    with pytest.raises(ValueError, match='not finite'):
        g.update((math.nan, 0.0))


def test_heading_offset_wraps_and_clips():
    assert heading_offset(0.2, 0.0, 0.5, 1.0) == pytest.approx(0.1)
    assert heading_offset(3.0, -3.0, 1.0, 10.0) == pytest.approx(6.0 - 2 * math.pi)
    assert heading_offset(2.0, 0.0, 1.0, 0.5) == 0.5
    assert heading_offset(-2.0, 0.0, 1.0, 0.5) == -0.5


def test_settling_of_a_known_signal():
    t = np.linspace(0.0, 40.0, 4001)
    e = 0.5 * np.exp(-t / 4.0) + 0.01 * np.sin(3 * t)
    m = settling(t, e, 0.05)
    # |e| < 0.05 from the first t with 0.5 exp(-t/4) + 0.01 sin(3 t) < 0.05 for good
    above = np.nonzero(np.abs(e) >= 0.05)[0][-1]
    assert m['settling_time'] == t[above + 1]
    assert 4.0 * math.log(0.5 / 0.06) < m['settling_time'] < 4.0 * math.log(0.5 / 0.04)
    tail = np.abs(e[above + 1:])
    assert m['rms'] == pytest.approx(math.sqrt(float(np.mean(tail ** 2))))
    assert m['peak'] < 0.05 and m['late_peak'] <= m['peak']
    assert settling(t, 0.5 * np.exp(-t / 100.0), 0.05)['settling_time'] is None
    assert settling(t, np.zeros_like(t), 0.05)['settling_time'] == 0.0


# ---------------------------------------------------------------- the closed loop

def test_held_run_without_heading_control_is_run_held():
    path = parse_waypoints('0,0.5 30,0.5')
    gait = GaitParams()
    run = run_guided(path, gait=gait, k_theta=0.0, duration=0.5)
    ref = run_held(gait=gait, duration=0.5, dt=0.01)
    np.testing.assert_allclose(run.x, ref.x, rtol=0, atol=1e-12)
    assert np.all(run.phi0 == 0.0)


def test_stick_slip_run_without_heading_control_is_run_complex():
    path = parse_waypoints('0,0.5 30,0.5')
    snake, gait = SnakeParams(friction='coulomb'), GaitParams()
    run = run_guided(path, snake=snake, gait=gait, k_theta=0.0, duration=2.0,
                     method='stick-slip', step=2e-3)
    ref = run_complex(snake, gait, duration=2.0, n_samples=201, method='stick-slip', step=2e-3)
    np.testing.assert_allclose(run.x, ref.x, rtol=0, atol=1e-9)


def test_method_checks():
    path = parse_waypoints('0,0 1,0')
    with pytest.raises(ValueError, match='Coulomb friction only'):
        run_guided(path, duration=0.1, method='stick-slip')
    with pytest.raises(ValueError, match='method'):
        run_guided(path, duration=0.1, method='euler')
    with pytest.raises(ValueError, match='dt'):
        run_guided(path, duration=0.1, dt=0.0)


def _converges(run, after, bound):
    """|e| below ``bound`` [m] from ``after`` [s] on, and the robot went along the path."""
    late = run.t >= after
    return float(np.abs(run.cross_track_error[late]).max()) < bound


@pytest.mark.parametrize('friction', ['viscous', 'coulomb'])
def test_converges_onto_a_line_half_a_metre_to_the_left(friction):
    """From rest at the origin heading +x onto y = 0.5: |e| < 5 cm (a third of a link) late."""
    path = parse_waypoints('0,0.5 30,0.5')
    run = run_guided(path, snake=SnakeParams(friction=friction), duration=45.0, method='auto')
    assert run.cross_track_error[0] == pytest.approx(-0.5)
    assert _converges(run, 30.0, 0.05)
    assert run.p[-1, 0] > 3.0  # forward along the path
    m = settling(run.t, run.cross_track_error, 0.05)
    assert m['settling_time'] is not None and m['settling_time'] < 30.0


@pytest.mark.parametrize('friction', ['viscous', 'coulomb'])
def test_turns_a_90_degree_corner(friction):
    """Along x, then up at x = 3: the end is reached and the CM is within 5 cm of x = 3 late."""
    path = parse_waypoints('0,0.5 3,0.5 3,6')
    duration = 70.0 if friction == 'viscous' else 40.0
    run = run_guided(path, snake=SnakeParams(friction=friction), duration=duration,
                     method='auto')
    assert run.segment[-1] == 1
    late = run.t >= duration - 15.0
    assert np.abs(run.p[late, 0] - 3.0).max() < 0.05
    assert float(path.distance(run.p[late]).max()) < 0.05
    assert run.p[-1, 1] > 2.0  # along the second segment
