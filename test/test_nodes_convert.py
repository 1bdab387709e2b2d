"""Pure message conversions and the executables' --help."""

import math
import subprocess

import numpy as np
import pytest
from snake_ros.bringup import node_command
from snake_ros.nodes import convert


def test_stamps_roundtrip():
    for ns in (0, 1, 999_999_999, 1_000_000_000, 12_345_678_901):
        assert convert.stamp_to_ns(convert.ns_to_stamp(ns)) == ns
    assert convert.sec_to_ns(0.37) == 370_000_000


def test_yaw_and_wrap():
    for yaw in (-3.0, -0.5, 0.0, 1.0, 3.1):
        q = convert.yaw_to_quaternion(yaw)

        class Q:
            x, y, z, w = q
        assert abs(convert.quaternion_to_yaw(Q) - yaw) < 1e-12
    assert abs(convert.wrap_angle(3 * math.pi) + math.pi) < 1e-12
    assert abs(convert.wrap_angle(0.25)) - 0.25 < 1e-15


def test_model_state_and_command_roundtrip():
    x = np.arange(24, dtype=float) * 0.1
    msg = convert.model_state_msg(5, x, 'complex', 10)
    assert msg.name[0] == 'theta_1' and msg.name[-1] == 'p_y'
    ns, y = convert.model_state_from_msg(msg)
    assert ns == 5 and np.array_equal(x, y)
    ns, u = convert.command_from_msg(convert.command_msg(7, [1.0, 2.0]), 2)
    assert ns == 7 and list(u) == [1.0, 2.0]
    for bad in ([1.0], [math.nan, 0.0], [0.0, math.inf]):
        with pytest.raises(convert.ConversionError):
            convert.command_from_msg(convert.command_msg(0, bad), 2)


def test_link_poses_equal_the_generated_constructors():
    """The constructor-free Pose path gives the message (and bytes) the generated code does."""
    from geometry_msgs.msg import Point, Pose, PoseArray, Quaternion
    from rclpy.serialization import serialize_message
    rng = np.random.default_rng(3)
    positions, yaws = rng.normal(size=(7, 2)), rng.uniform(-4.0, 4.0, 7)
    msg = convert.pose_array_msg(1_500_000_000, 'world', positions, yaws)
    ref = PoseArray()
    ref.header.stamp.sec, ref.header.stamp.nanosec = 1, 500_000_000
    ref.header.frame_id = 'world'
    ref.poses = [Pose(position=Point(x=float(x), y=float(y)),
                      orientation=Quaternion(z=math.sin(0.5 * a), w=math.cos(0.5 * a)))
                 for (x, y), a in zip(positions, yaws)]
    assert msg == ref
    assert serialize_message(msg) == serialize_message(ref)
    assert [convert.quaternion_to_yaw(p.orientation) for p in msg.poses] == pytest.approx(
        [convert.wrap_angle(a) for a in yaws], abs=1e-12)
    # on this install the fast path is the one in use (the import-time check passed)
    assert convert.planar_pose is convert._fast_planar_pose


def test_references_roundtrip():
    refs = (np.array([0.1, 0.2]), np.array([1.0, 2.0]), np.array([-1.0, -2.0]))
    ns, back = convert.references_from_msg(convert.references_msg(3, refs))
    assert ns == 3 and all(np.array_equal(a, b) for a, b in zip(refs, back))


@pytest.mark.parametrize('name', ['sim_node', 'gait_node', 'controller_node', 'monitor_node'])
def test_help_lists_parameters_and_topics(name, ros_env):
    out = subprocess.run(node_command(name)[:1] + ['--help'], env=ros_env, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0
    assert 'parameters' in out.stdout and 'topics' in out.stdout
