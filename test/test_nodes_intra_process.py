"""The intra-process bus: local delivery, middleware only for outside subscribers."""

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message
from ros_helpers import destroy, spin_for, spin_until
from snake_ros import qos
from snake_ros.nodes.intra_process import BusExecutor, IntraProcessBus, IntraProcessMixin
from std_msgs.msg import Float64, String


class BusNode(IntraProcessMixin, Node):
    """A bare node on a bus."""


def setup(ctx, *names):
    bus = IntraProcessBus()
    nodes = [BusNode(n, context=ctx, intra_process=bus) for n in names]
    ex = SingleThreadedExecutor(context=ctx)
    for n in nodes:
        ex.add_node(n)
    return bus, nodes, ex, BusExecutor(bus, ex)


def test_local_delivery_is_the_published_object_once(ros_context):
    bus, (a, b), ex, spin = setup(ros_context, 'a', 'b')
    try:
        got = []
        b.create_subscription(Float64, 'x', got.append, qos.STATE)
        pub = a.create_publisher(Float64, 'x', qos.STATE)
        msgs = [Float64(data=float(i)) for i in range(5)]
        for m in msgs:
            pub.publish(m)
        assert bus.pending == 5 and got == []
        spin.spin_once(0.0)
        assert [id(m) for m in got] == [id(m) for m in msgs]  # no copy, in order
        spin_for(spin, 0.5)
        assert len(got) == 5  # nothing more: no middleware copy either
        assert not pub.has_external_subscribers()
    finally:
        destroy(ex, [a, b])


def test_outside_subscriber_gets_the_middleware_copy_and_local_ones_ignore_it(ros_context):
    bus, (a, b), ex, spin = setup(ros_context, 'a', 'b')
    plain = Node('plain', context=ros_context)  # not on the bus: as another process would be
    ex.add_node(plain)
    try:
        local, outside = [], []
        b.create_subscription(Float64, 'x', local.append, qos.STATE)
        plain.create_subscription(Float64, 'x', outside.append, qos.STATE)
        pub = a.create_publisher(Float64, 'x', qos.STATE)
        assert spin_until(spin, lambda: pub.get_subscription_count() >= 2, 10.0)
        spin_for(spin, 0.3)  # past the 0.2 s re-read of the subscriber count
        assert pub.has_external_subscribers()
        for i in range(3):
            pub.publish(Float64(data=float(i)))
        assert spin_until(spin, lambda: len(outside) == 3, 10.0)
        spin_for(spin, 0.3)
        assert [m.data for m in local] == [0.0, 1.0, 2.0]  # once each
        assert [m.data for m in outside] == [0.0, 1.0, 2.0]
        assert bus.ignored >= 3
    finally:
        destroy(ex, [a, b, plain])


def test_outside_publisher_reaches_a_topic_nobody_local_publishes(ros_context):
    bus, (b,), ex, spin = setup(ros_context, 'b')
    plain = Node('plain', context=ros_context)
    ex.add_node(plain)
    try:
        got = []
        b.create_subscription(Float64, 'gait/amplitude', got.append, qos.COMMAND)
        pub = plain.create_publisher(Float64, 'gait/amplitude', qos.COMMAND)
        assert spin_until(spin, lambda: pub.get_subscription_count() >= 1, 10.0)
        pub.publish(Float64(data=0.25))
        assert spin_until(spin, lambda: len(got) == 1, 10.0)
        assert got[0].data == 0.25 and bus.ignored == 0
    finally:
        destroy(ex, [b, plain])


def test_latched_raw_typed_and_destroyed_subscriptions(ros_context):
    bus, (a, b), ex, spin = setup(ros_context, 'a', 'b')
    try:
        pub = a.create_publisher(String, 'gait/parameters', qos.LATCHED)
        first, second = String(data='{"a": 1}'), String(data='{"a": 2}')
        pub.publish(first)
        pub.publish(second)
        late, raw, wrong = [], [], []
        b.create_subscription(String, 'gait/parameters', late.append, qos.LATCHED)
        b.create_subscription(String, 'gait/parameters', raw.append, qos.LATCHED, raw=True)
        gone = b.create_subscription(String, 'gait/parameters', wrong.append, qos.LATCHED)
        # one participant refuses a second type on a topic: registered on the bus directly
        bus.add_subscription('/gait/parameters', Float64, wrong.append)
        b.destroy_subscription(gone)
        spin.spin_once(0.0)
        assert late == [second]  # the last one (depth 1), as transient local gives
        assert raw == [serialize_message(second)]
        assert deserialize_message(raw[0], String) == second
        assert wrong == [] and bus.type_mismatches == 1
        third = String(data='{"a": 3}')
        pub.publish(third)
        spin.spin_once(0.0)
        assert late == [second, third] and len(raw) == 2 and wrong == []
        a.destroy_publisher(pub)
        assert bus.local_publishers('/gait/parameters') == 0
    finally:
        destroy(ex, [a, b])


def test_recording_through_the_bus_records_every_published_message(ros_context, tmp_path):
    """The four nodes on the bus, the monitor recording: the file holds all that was published."""
    import collections

    from snake_ros.bringup import create_nodes
    from snake_ros.recording import BagReader

    bus = IntraProcessBus()
    published = collections.Counter()
    publish = bus.publish

    def counting(topic, msg):
        published[topic] += 1
        return publish(topic, msg)

    bus.publish = counting
    path = str(tmp_path / 'bus.mcap')
    common = dict(n_links=5)
    params = dict(sim_node=common, gait_node=common, controller_node=common,
                  monitor_node=dict(common, record=True, record_path=path,
                                    coefficients_source='given'))
    nodes = create_nodes(ros_context, duration=1.0, node_params=params, intra_process=bus)
    ex = SingleThreadedExecutor(context=ros_context)
    for n in nodes.values():
        ex.add_node(n)
    spin = BusExecutor(bus, ex)
    try:
        sim = nodes['sim_node']
        assert spin_until(spin, lambda: sim.finished, 120.0)
        spin_for(spin, 0.3)
        nodes['monitor_node'].on_exit()  # closes the recording
    finally:
        destroy(ex, list(nodes.values()))
    with BagReader(path) as reader:
        recorded = reader.counts()
    loop = ('/clock', '/model_state', '/joint_states', '/cm_pose', '/cm_velocity',
            '/link_poses', '/joint_references', '/joint_commands')
    assert published['/model_state'] == 101  # t = 0 .. 1 s at 100 Hz
    assert {t: recorded.get(t) for t in loop} == {t: published[t] for t in loop}
