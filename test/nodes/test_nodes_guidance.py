"""
guidance_node: the LOS output on the wire, rejected paths and poses, parameters; the guided
node set in lockstep (in one process, on the middleware and on the intra-process bus)
against the offline core run, step for step.
"""

import json
import math

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from ros_helpers import destroy, leave, Probe, spin_until, wait_matched
from sensor_msgs.msg import JointState
from snake_ros.cli.bringup import create_nodes, with_path
from snake_ros.core.guidance import GuidanceParams, LOSGuidance, parse_waypoints
from snake_ros.core.guided_run import run_guided
from snake_ros.core.params import GaitParams, SnakeParams
from snake_ros.nodes.guidance_node import GuidanceNode
from snake_ros.nodes.intra_process import BusExecutor, IntraProcessBus, IntraProcessMixin
from snake_ros.nodes.parameters import ParameterError
from snake_ros.transport import convert, messages, parse, qos
from std_msgs.msg import Float64, String


def setup(ctx, **overrides):
    params = dict(waypoints='0,0.5 30,0.5', lookahead_distance=0.7, acceptance_radius=0.7,
                  status_period=0.005)
    params.update(overrides)
    node = GuidanceNode(context=ctx, parameter_overrides=[Parameter(k, value=v)
                                                          for k, v in params.items()])
    probe = Probe(ctx)
    got = dict(heading=probe.listen(Float64, 'gait/heading', qos.COMMAND),
               error=probe.listen(Float64, 'guidance/cross_track_error', qos.STATE),
               target=probe.listen(PoseStamped, 'guidance/target', qos.LATCHED),
               status=probe.listen(String, 'guidance/status', qos.LATCHED),
               path=probe.listen(PathMsg, 'guidance/path', qos.LATCHED))
    pose = probe.publisher(PoseStamped, 'cm_pose', qos.STATE)
    path = probe.publisher(PathMsg, 'path', qos.COMMAND)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(probe)
    assert wait_matched(ex, pose) and wait_matched(ex, path)
    assert spin_until(ex, lambda: got['status'] and got['path'])
    return node, probe, got, pose, path, ex


def status(got):
    return json.loads(got['status'][-1].data)


def send_pose(ex, pose, got, ns, x, y, yaw, frame='world'):
    n0 = len(got['target'])
    pose.publish(messages.pose_msg(ns, frame, x, y, yaw))
    assert spin_until(ex, lambda: len(got['target']) > n0 and len(got['heading']) > n0, 5.0)
    return got['target'][-1], got['heading'][-1].data


def points_of(msg):
    return [(p.pose.position.x, p.pose.position.y) for p in msg.poses]


def path_msg(points, frame='world'):
    msg = PathMsg()
    msg.header.frame_id = frame
    for x, y in points:
        p = PoseStamped()
        p.pose.position.x, p.pose.position.y = float(x), float(y)
        msg.poses.append(p)
    return msg


def test_los_output_on_the_wire(ros_context):
    node, probe, got, pose, _, ex = setup(ros_context)
    try:
        ref = LOSGuidance(parse_waypoints('0,0.5 30,0.5'), GuidanceParams(0.7, 0.7))
        for k, (x, y) in enumerate([(0.0, 0.0), (0.5, 0.2), (1.0, 0.8)]):
            ns = 10_000_000 * k
            target, heading = send_pose(ex, pose, got, ns, x, y, 0.1)
            want = ref.update((x, y))
            assert heading == pytest.approx(want.heading_ref, abs=1e-12)
            assert convert.stamp_to_ns(target.header.stamp) == ns
            assert target.header.frame_id == 'world'
            yaw = convert.quaternion_to_yaw(target.pose.orientation)
            assert yaw == pytest.approx(want.heading_ref, abs=1e-12)
            # the target is the look-ahead point: Delta ahead of the projection on the line
            assert target.pose.position.x == pytest.approx(x + 0.7)
            assert target.pose.position.y == pytest.approx(0.5)
            assert spin_until(ex, lambda: len(got['error']) > k)
            assert got['error'][-1].data == pytest.approx(y - 0.5)
        assert spin_until(ex, lambda: status(got)['t'] == pytest.approx(0.02))
        doc = status(got)
        assert doc['segment'] == 0 and doc['segments'] == 1 and not doc['done']
        assert doc['cross_track_error'] == pytest.approx(0.3)
        assert doc['progress'] == pytest.approx(1.0) and doc['path_length'] == 30.0
        assert doc['rejected'] == 0 and doc['rejection'] is None
    finally:
        destroy(ex, [node, probe])


@pytest.mark.parametrize('points,frame,reason', [
    ([], 'world', 'at least 2 points, got 0'),
    ([(1, 1)], 'world', 'at least 2 points, got 1'),
    ([(0, 0), (math.nan, 1)], 'world', 'not finite'),
    ([(0, 0), (2, 2), (2, 2)], 'world', 'zero length'),
    ([(0, 0), (5, 0)], 'map', "frame_id 'map' is not 'world'"),
])
def test_bad_paths_are_rejected_and_the_previous_one_kept(ros_context, points, frame, reason):
    node, probe, got, pose, path, ex = setup(ros_context)
    try:
        path.publish(path_msg(points, frame))
        assert spin_until(ex, lambda: status(got)['rejected'] == 1, 5.0)
        doc = status(got)
        assert reason in doc['rejection'] and 'previous path kept' in doc['rejection']
        assert doc['path_length'] == 30.0 and doc['waypoints'] == '0.0,0.5 30.0,0.5'
        _, heading = send_pose(ex, pose, got, 0, 0.0, 0.0, 0.0)
        assert heading == pytest.approx(math.atan(0.5 / 0.7))  # still the old path
        # guidance/path: a good path sent after the bad one is the next (and only) message
        path.publish(path_msg([(0, 0), (0, 4)]))
        assert spin_until(ex, lambda: len(got['path']) > 1, 5.0)
        assert [points_of(m) for m in got['path']] == [[(0.0, 0.5), (30.0, 0.5)],
                                                       [(0.0, 0.0), (0.0, 4.0)]]
    finally:
        destroy(ex, [node, probe])


def test_a_new_path_replaces_the_old_at_once(ros_context):
    node, probe, got, pose, path, ex = setup(ros_context)
    try:
        send_pose(ex, pose, got, 0, 0.0, 0.0, 0.0)
        msg = path_msg([(0, 0), (0, 4), (3, 4)])  # a pose without a frame is in the path's
        msg.poses[1].header.frame_id = 'world'
        path.publish(msg)
        assert spin_until(ex, lambda: status(got)['path_source'] == 'path topic', 5.0)
        assert spin_until(ex, lambda: len(got['path']) == 2, 5.0)
        echo = got['path'][-1]  # the path followed, stamped with the last pose (t = 0)
        assert points_of(echo) == [(0.0, 0.0), (0.0, 4.0), (3.0, 4.0)]
        assert echo.header.frame_id == 'world' and convert.stamp_to_ns(echo.header.stamp) == 0
        assert {p.header.frame_id for p in echo.poses} == {'world'}
        _, heading = send_pose(ex, pose, got, 10_000_000, 0.2, 0.0, 0.0)
        assert heading == pytest.approx(math.pi / 2 + math.atan(0.2 / 0.7))
        wrong = path_msg([(0, 0), (1, 0)])
        wrong.poses[0].header.frame_id = 'odom'
        path.publish(wrong)
        assert spin_until(ex, lambda: status(got)['rejected'] == 1, 5.0)
        assert "pose 0 has frame_id 'odom'" in status(got)['rejection']
        assert status(got)['segments'] == 2
        path.publish(path_msg([(1, 1), (2, 1)]))
        assert spin_until(ex, lambda: len(got['path']) == 3, 5.0)
        assert points_of(got['path'][-1]) == [(1.0, 1.0), (2.0, 1.0)]  # not the rejected one
        assert convert.stamp_to_ns(got['path'][-1].header.stamp) == 10_000_000
    finally:
        destroy(ex, [node, probe])


def test_bad_poses_are_answered_with_the_previous_reference(ros_context):
    node, probe, got, pose, _, ex = setup(ros_context)
    try:
        _, first = send_pose(ex, pose, got, 0, 0.0, 0.0, 0.0)
        target, heading = send_pose(ex, pose, got, 10_000_000, 0.3, 0.1, 0.0, frame='map')
        assert heading == first and convert.stamp_to_ns(target.header.stamp) == 10_000_000
        target, heading = send_pose(ex, pose, got, 20_000_000, math.nan, 0.1, 0.0)
        assert heading == first and convert.stamp_to_ns(target.header.stamp) == 20_000_000
        assert spin_until(ex, lambda: status(got)['rejected'] == 2, 5.0)
        assert 'not finite' in status(got)['rejection']
        assert node.output.segment == 0  # the guidance state did not take the bad poses
    finally:
        destroy(ex, [node, probe])


def test_without_a_path_it_keeps_the_heading(ros_context):
    node, probe, got, pose, path, ex = setup(ros_context, waypoints='')
    try:
        assert status(got)['path_source'] is None
        assert got['path'][-1].poses == [] and got['path'][-1].header.frame_id == 'world'
        _, heading = send_pose(ex, pose, got, 0, 1.0, 2.0, 0.4)
        assert heading == pytest.approx(0.4)
        assert got['error'] == []
        path.publish(path_msg([(0, 0)]))
        assert spin_until(ex, lambda: status(got)['rejected'] == 1, 5.0)
        assert 'no path yet' in status(got)['rejection']
        path.publish(path_msg([(0, 0), (1, 0)]))
        assert spin_until(ex, lambda: len(got['path']) > 1, 5.0)
        assert [points_of(m) for m in got['path']] == [[], [(0.0, 0.0), (1.0, 0.0)]]
    finally:
        destroy(ex, [node, probe])


def test_parameters_have_ranges_and_are_validated(ros_context):
    node, probe, got, pose, _, ex = setup(ros_context)
    try:
        for name, value, why in (('lookahead_distance', 0.0, ''),
                                 ('acceptance_radius', -1.0, ''),
                                 ('waypoints', '0,0 0,0', 'zero length'),
                                 ('waypoints', '0,0 1', "waypoint 1 '1'")):
            result = node.set_parameters([Parameter(name, value=value)])[0]
            assert not result.successful and why in result.reason
        d = node.describe_parameters(['lookahead_distance'])[0]
        assert d.floating_point_range[0].from_value > 0
        assert node.set_parameters([Parameter('waypoints', value='0,0 0,9')])[0].successful
        assert spin_until(ex, lambda: status(got)['path_length'] == 9.0, 5.0)
        assert spin_until(ex, lambda: points_of(got['path'][-1]) == [(0.0, 0.0), (0.0, 9.0)])
        assert node.set_parameters([Parameter('frame_id', value='map')])[0].successful
        assert spin_until(ex, lambda: got['path'][-1].header.frame_id == 'map', 5.0)
        assert points_of(got['path'][-1]) == [(0.0, 0.0), (0.0, 9.0)]
        assert node.set_parameters([Parameter('frame_id', value='world')])[0].successful
        assert node.set_parameters([Parameter('lookahead_distance', value=2.0)])[0].successful
        _, heading = send_pose(ex, pose, got, 0, 1.0, 0.0, 0.0)
        assert heading == pytest.approx(math.pi / 2 + math.atan(1.0 / 2.0))
    finally:
        destroy(ex, [node, probe])
    with pytest.raises(ParameterError, match='zero length'):
        GuidanceNode(context=ros_context,
                     parameter_overrides=[Parameter('waypoints', value='1,1 1,1')])


# ---------------------------------------------------------------- lockstep

DURATION = 2.0
PATH = '-1,0.3 0.005,0.3 2,-0.5'  # the CM passes the normal at x = 0.005 within the run


class BusProbe(IntraProcessMixin, Probe):
    """The probe on the nodes' intra-process bus."""


@pytest.mark.parametrize('intra_process', [False, True])
def test_guided_lockstep_equals_run_guided(ros_context, intra_process):
    gait = dict(amplitude=0.5, frequency=1.3, phase_shift=0.4, offset=0.0)
    common = dict(n_links=6, **gait)
    params = with_path(dict(sim_node=dict(common, control_rate=100.0),
                            gait_node=dict(common, k_theta=0.8, max_offset=0.4),
                            controller_node=dict(common),
                            monitor_node=dict(n_links=6),
                            guidance_node=dict(lookahead_distance=0.5,
                                               acceptance_radius=0.05)),
                       parse_waypoints(PATH))
    bus = IntraProcessBus() if intra_process else None
    nodes = create_nodes(ros_context, duration=DURATION, node_params=params, intra_process=bus)
    probe = Probe(ros_context) if bus is None else BusProbe(ros_context, intra_process=bus)
    states = probe.listen(JointState, 'model_state', qos.STATE)
    ex = SingleThreadedExecutor(context=ros_context)
    for n in list(nodes.values()) + [probe]:
        ex.add_node(n)
    spinner = ex if bus is None else BusExecutor(bus, ex)
    final = convert.sec_to_ns(DURATION)
    try:
        sim = nodes['sim_node']
        assert spin_until(spinner, lambda: sim.finished, 180.0), 'the sim did not finish'
        guidance = nodes['guidance_node']
        # the last state, not a count: a state unanswered for resend_period (wall) is sent
        # again, so on a loaded machine more than the 201 states arrive before the last one
        assert spin_until(spinner, lambda: guidance.status()['t'] == DURATION and any(
            convert.stamp_to_ns(m.header.stamp) == final for m in states), 120.0), \
            f'no state of t = {DURATION} s, or guidance did not take it'
        ref = run_guided(parse_waypoints(PATH), snake=SnakeParams(n_links=6),
                         gait=GaitParams(0.5, 1.3, 0.4, 0.0), params=GuidanceParams(0.5, 0.05),
                         k_theta=0.8, max_offset=0.4, duration=DURATION, dt=0.01)
        traj = {convert.stamp_to_ns(m.header.stamp): parse.model_state_from_msg(m)[1]
                for m in states}
        steps = int(round(DURATION / 0.01))
        assert set(traj) == {convert.sec_to_ns(k * 0.01) for k in range(steps + 1)}
        for k in range(steps + 1):
            np.testing.assert_allclose(traj[convert.sec_to_ns(k * 0.01)], ref.x[k], rtol=0,
                                       atol=1e-9)
        assert ref.segment[-1] == 1 and ref.segment[0] == 0  # the run switched segments
        assert np.abs(ref.phi0).max() > 0.1  # and the heading controller acted
        doc = guidance.status()
        assert doc['segment'] == 1
        assert doc['cross_track_error'] == pytest.approx(ref.cross_track_error[-1], abs=1e-9)
        assert sim.counters['rejected_commands'] == 0
    finally:
        destroy(ex, list(nodes.values()) + [probe])


def test_guided_processes_equal_run_guided(ros_context, ros_env):
    """Five processes (bringup's start_processes with a path): the final CM is the offline one."""
    from snake_ros.cli.bringup import start_processes
    from snake_ros.core.config import default_config_path, load_parameters, params_from_mapping

    config = default_config_path()
    probe = Probe(ros_context, name='process_probe')
    poses = probe.listen(PoseStamped, 'cm_pose', qos.STATE)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(probe)
    duration = 1.0
    procs = []
    try:
        six = dict(n_links=6)
        params = with_path(dict(sim_node=dict(six, start_subscribers=4), gait_node=six,
                                controller_node=six, monitor_node=six), parse_waypoints(PATH),
                           config)
        procs = start_processes(config, duration, env=ros_env, node_params=params)
        assert [name for name, _ in procs][-2:] == ['guidance_node', 'sim_node']
        sim = procs[-1][1]
        final = convert.sec_to_ns(duration)
        assert spin_until(ex, lambda: sim.poll() is not None, 180.0), 'sim did not finish'
        assert sim.returncode == 0
        assert spin_until(ex, lambda: any(convert.stamp_to_ns(m.header.stamp) == final
                                          for m in poses), 60.0), 'no cm_pose of the end'
        msg = [m for m in poses if convert.stamp_to_ns(m.header.stamp) == final][-1]
        values = load_parameters(config)
        _, gait, gains, _ = params_from_mapping(values)
        ref = run_guided(parse_waypoints(PATH), snake=SnakeParams(n_links=6), gait=gait,
                         gains=gains, k_theta=values['k_theta'],
                         max_offset=values['max_offset'], duration=duration, dt=0.01)
        np.testing.assert_allclose([msg.pose.position.x, msg.pose.position.y], ref.p[-1],
                                   rtol=0, atol=1e-9)
    finally:
        leave(ex, [probe], ros_context, procs, grace=2.0)


def test_gait_heading_sync_waits_for_both_inputs_of_a_tick(ros_context):
    """heading_sync: the references of t_k go once cm_pose and guidance/target of t_k are in."""
    from rosgraph_msgs.msg import Clock
    from snake_ros.nodes.gait_node import GaitNode
    from trajectory_msgs.msg import JointTrajectory

    alpha, omega, delta, k_theta = 0.4, 1.5, 0.3, 0.5
    gait = GaitNode(context=ros_context, parameter_overrides=[
        Parameter(k, value=v) for k, v in dict(
            n_links=4, amplitude=alpha, frequency=omega, phase_shift=delta, offset=0.0,
            heading_mode='heading', heading_sync=True, k_theta=k_theta, max_offset=1.0,
            lookahead=True, horizon=5, transition_time=0.0).items()])
    probe = Probe(ros_context)
    refs = probe.listen(JointTrajectory, 'joint_references', qos.STATE)
    clock = probe.publisher(Clock, '/clock', qos.CLOCK_PUBLISHER)
    pose = probe.publisher(PoseStamped, 'cm_pose', qos.STATE)
    target = probe.publisher(PoseStamped, 'guidance/target', qos.LATCHED)
    heading = probe.publisher(Float64, 'gait/heading', qos.COMMAND)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(gait)
    ex.add_node(probe)
    try:
        for pub in (clock, pose, target, heading):
            assert wait_matched(ex, pub)
        assert spin_until(ex, lambda: probe.count_publishers('joint_references') >= 1)
        orders = (('clock', 'pose', 'target'), ('target', 'clock', 'pose'),
                  ('pose', 'target', 'clock'))
        for k, order in enumerate(orders * 2):
            ns, t = 10_000_000 * k, 0.01 * k
            yaw, ref = 0.1 * k, 0.3 - 0.05 * k
            sends = dict(clock=lambda: clock.publish(messages.clock_msg(ns)),
                         pose=lambda: pose.publish(messages.pose_msg(ns, 'world', 0, 0, yaw)),
                         target=lambda: target.publish(messages.pose_msg(ns, 'world', 1, 0, ref)))
            n0 = len(refs)
            heading.publish(Float64(data=2.0))  # not used with heading_sync
            for i, name in enumerate(order):
                sends[name]()
                if i < 2 and {'pose', 'target'} - set(order[:i + 1]):
                    spin_until(ex, lambda: False, 0.15)
                    assert len(refs) == n0, f'published before both inputs of {t} s: {order}'
            assert spin_until(ex, lambda: len(refs) > n0, 5.0)
            spin_until(ex, lambda: False, 0.1)
            assert len(refs) == n0 + 1  # that tick only: nothing ahead
            msg = refs[-1]
            assert convert.stamp_to_ns(msg.header.stamp) == ns and len(msg.points) == 1
            phi0 = max(-1.0, min(1.0, k_theta * (ref - yaw)))
            for i, value in enumerate(msg.points[0].positions):
                assert value == pytest.approx(alpha * math.sin(omega * t + i * delta) + phi0,
                                              abs=1e-12)
        assert gait.get_parameter('heading_ref').value == 0.0
    finally:
        destroy(ex, [gait, probe])
