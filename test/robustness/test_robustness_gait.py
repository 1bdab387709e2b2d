"""Abrupt gait changes: references stay continuous; the monitor flags and recovers.

gait_node and monitor_node in process; the probe drives /clock at 100 Hz and
commands frequency x 4, the phase shift to its bound (2 pi) and an offset past
the stability threshold of (23), then back inside it.
"""

import math

import numpy as np
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from ros_helpers import destroy, Probe, spin_until, wait_matched
from rosgraph_msgs.msg import Clock

from snake_ros.core.averaging import phi0_threshold
from snake_ros.core.params import SimplifiedCoeffs
from snake_ros.nodes.gait_node import GaitNode
from snake_ros.nodes.monitor_node import MonitorNode
from snake_ros.transport import convert, messages, qos
from std_msgs.msg import Float64, Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

N, DT = 6, 0.01


def test_abrupt_changes_continuous_and_monitor_flags(ros_context):
    mon = MonitorNode(context=ros_context, parameter_overrides=[
        Parameter('n_links', value=N), Parameter('use_sim_time', value=True)])
    # the monitor's own coefficients (default or fitted) set the threshold
    thr = phi0_threshold(N, getattr(mon, '_coeffs', SimplifiedCoeffs()))
    gait = GaitNode(context=ros_context, parameter_overrides=[
        Parameter('n_links', value=N), Parameter('transition_time', value=2.0),
        Parameter('max_offset', value=max(1.0, 3.0 * thr)),
        Parameter('use_sim_time', value=True)])
    probe = Probe(ros_context)
    refs = probe.listen(JointTrajectory, 'joint_references', qos.STATE)
    preds = probe.listen(Float64MultiArray, 'monitor/prediction', qos.STATE)
    clock = probe.publisher(Clock, '/clock', qos.CLOCK_PUBLISHER)
    pubs = {n: probe.publisher(Float64, f'gait/{n}', qos.COMMAND)
            for n in ('frequency', 'phase_shift', 'offset')}
    ex = SingleThreadedExecutor(context=ros_context)
    for n in (gait, mon, probe):
        ex.add_node(n)
    k = [0]

    def run(seconds):
        for _ in range(int(round(seconds / DT))):
            ns = convert.sec_to_ns(k[0] * DT)
            clock.publish(messages.clock_msg(ns))
            assert spin_until(ex, lambda: refs and convert.stamp_to_ns(
                refs[-1].header.stamp) == ns, 5.0)
            k[0] += 1

    def change(name, value):
        pubs[name].publish(Float64(data=value))
        assert spin_until(ex, lambda: gait.get_parameter(name).value == value, 5.0)

    try:
        for p in list(pubs.values()) + [clock]:
            assert wait_matched(ex, p)
        run(1.0)
        assert spin_until(ex, lambda: preds and preds[-1].data[3] == 1.0, 5.0)
        omega = gait.get_parameter('frequency').value
        change('frequency', 4.0 * omega)
        run(1.0)
        change('offset', 2.0 * thr)  # past the threshold: prediction invalid
        assert spin_until(ex, lambda: preds and preds[-1].data[3] == 0.0, 5.0)
        assert all(math.isnan(v) for v in preds[-1].data[:3])
        run(1.0)
        change('offset', 0.5 * thr)  # back inside: valid again
        assert spin_until(ex, lambda: preds and preds[-1].data[3] == 1.0, 5.0)
        assert all(math.isfinite(v) for v in preds[-1].data[:3])
        run(1.0)
        change('phase_shift', 2.0 * math.pi)  # to its bound
        run(2.5)
        # continuity: per tick, each reference moves by at most its derivative bound
        pts = [(convert.stamp_to_ns(m.header.stamp), m.points[0]) for m in refs]
        pts = [p for i, p in enumerate(pts) if i == 0 or p[0] != pts[i - 1][0]]
        phi = np.array([p.positions for _, p in pts])
        phid = np.array([p.velocities for _, p in pts])
        phidd = np.array([p.accelerations for _, p in pts])
        assert phi.shape[0] == k[0]
        for arr, nxt in ((phi, phid), (phid, phidd)):
            jump = np.max(np.abs(np.diff(arr, axis=0)))
            assert jump <= 1.5 * DT * np.max(np.abs(nxt)) + 1e-9, jump
        assert np.max(np.abs(np.diff(phi, axis=0))) < 0.2
    finally:
        destroy(ex, [gait, mon, probe])
