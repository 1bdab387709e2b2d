"""
The Foxglove server of the monitor's recorder, tested with a WebSocket client of the protocol.

The client speaks the subprotocol foxglove-sdk serves (``foxglove.sdk.v1``, the
Foxglove WebSocket protocol's JSON and binary messages); everything is on loopback.
"""

import contextlib
import json
import math
import socket
import struct

from geometry_msgs.msg import PoseStamped
import mcap.reader
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from ros_helpers import destroy, Probe, spin_until, wait_matched
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from snake_ros.cli.bringup import add_bringup_arguments, bringup_node_params, FOXGLOVE_PORT
from snake_ros.nodes.monitor_node import MonitorNode
from snake_ros.recording.foxglove_server import FoxgloveServer
from snake_ros.recording.schema import schema_text
from snake_ros.transport import convert, qos
from std_msgs.msg import String

websockets_sync = pytest.importorskip('websockets.sync.client')
pytest.importorskip('foxglove')

SUBPROTOCOL = 'foxglove.sdk.v1'


def free_port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def listening_addresses(port):
    """IPv4 addresses listening on TCP ``port``, from /proc/net/tcp (state 0A = LISTEN)."""
    found = []
    with open('/proc/net/tcp') as fh:
        for line in fh.readlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.split(':')
            if int(p, 16) == port and state == '0A':
                found.append(socket.inet_ntoa(struct.pack('<I', int(addr, 16))))
    return found


class Client:
    """A minimal Foxglove WebSocket client: JSON ops and binary message data."""

    def __init__(self, port):
        self._stack = contextlib.ExitStack()
        self.ws = self._stack.enter_context(websockets_sync.connect(
            f'ws://127.0.0.1:{port}', subprotocols=[SUBPROTOCOL], open_timeout=10))
        self.channels = {}
        self.messages = []
        self.status = []
        self.info = None

    def poll(self, timeout=0.02):
        try:
            frame = self.ws.recv(timeout=timeout)
        except TimeoutError:
            return
        if isinstance(frame, bytes):
            assert frame[0] == 1, 'opcode 1: message data'
            sub, stamp = struct.unpack_from('<IQ', frame, 1)
            self.messages.append((sub, stamp, frame[13:]))
            return
        op = json.loads(frame)
        if op['op'] == 'serverInfo':
            self.info = op
        elif op['op'] == 'advertise':
            self.channels.update({c['topic']: c for c in op['channels']})
        elif op['op'] == 'status':
            self.status.append(op)

    def send(self, **op):
        self.ws.send(json.dumps(op))

    def close(self):
        self._stack.close()


def _pump(ex, client, predicate, timeout=20.0):
    return spin_until(ex, lambda: client.poll() or predicate(), timeout=timeout, step=0.01)


def _decode(channel, data):
    """Deserialise CDR bytes with rosbags from the advertised ros2msg schema alone."""
    assert channel['schemaEncoding'] == 'ros2msg' and channel['encoding'] == 'cdr'
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(channel['schema'], channel['schemaName']))
    return store.deserialize_cdr(data, channel['schemaName'])


def _pose(t, x, y):
    msg = PoseStamped()
    msg.header.stamp = convert.ns_to_stamp(convert.sec_to_ns(t))
    msg.header.frame_id = 'world'
    msg.pose.position.x, msg.pose.position.y = float(x), float(y)
    msg.pose.orientation.w = 1.0
    return msg


def test_live_topics_decode_and_equal_the_log(ros_context, tmp_path):
    """Channels advertised, a subscription gets messages; schema and bytes are the MCAP log's."""
    port = free_port()
    path = tmp_path / 'live.mcap'
    mon = MonitorNode(context=ros_context, parameter_overrides=[
        Parameter('coefficients_source', value='given'), Parameter('record', value=True),
        Parameter('record_writer', value='inline'), Parameter('record_path', value=str(path)),
        Parameter('foxglove_port', value=port)])
    probe = Probe(ros_context)
    pose_pub = probe.publisher(PoseStamped, 'cm_pose', qos.STATE)
    note_pub = probe.publisher(String, 'note', qos.LATCHED)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(mon)
    ex.add_node(probe)
    client = None
    try:
        assert listening_addresses(port) == ['127.0.0.1']  # loopback only, by default
        client = Client(port)
        assert client.ws.subprotocol == SUBPROTOCOL
        assert wait_matched(ex, pose_pub, 2)  # the monitor and its recorder
        note_pub.publish(String(data='hello'))
        assert _pump(ex, client, lambda: {'/cm_pose', '/note'} <= set(client.channels))
        # read-only: no capability advertised (no client publish, parameters, services)
        assert client.info is not None and client.info['capabilities'] == []
        chan = client.channels['/cm_pose']
        assert chan['schemaName'] == 'geometry_msgs/msg/PoseStamped'
        assert chan['schema'] == schema_text('geometry_msgs/msg/PoseStamped')
        assert subscribe(client, 7, chan['id'])
        sent = [(0.5 * k, 0.1 * k, -0.2 * k) for k in range(5)]
        for t, x, y in sent:
            pose_pub.publish(_pose(t, x, y))
        assert _pump(ex, client, lambda: len(client.messages) >= len(sent))
        got = client.messages[:len(sent)]
        assert {sub for sub, _, _ in got} == {7}
        for (t, x, y), (_, stamp, data) in zip(sent, got):
            msg = _decode(chan, data)
            assert (msg.pose.position.x, msg.pose.position.y) == (x, y)
            assert msg.header.frame_id == 'world'
            assert stamp == convert.sec_to_ns(t)  # the message's own (sim time) stamp
        payloads = [data for _, _, data in got]
    finally:
        if client is not None:
            client.close()
        mon.on_exit()
        destroy(ex, [mon, probe])
    with open(path, 'rb') as fh:
        logged = [(s, m.data) for s, c, m in mcap.reader.make_reader(fh).iter_messages()
                  if c.topic == '/cm_pose']
    assert [data for _, data in logged] == payloads  # the same CDR bytes as the log
    assert {s.data.decode() for s, _ in logged} == {chan['schema']}
    assert {s.encoding for s, _ in logged} == {'ros2msg'}


def test_client_publish_refused(ros_context):
    """A client's advertise is refused with an error status; its data reaches no topic."""
    port = free_port()
    mon = MonitorNode(context=ros_context, parameter_overrides=[
        Parameter('coefficients_source', value='given'), Parameter('foxglove_port', value=port)])
    probe = Probe(ros_context)
    heard = probe.listen(String, 'chatter', qos.COMMAND)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(mon)
    ex.add_node(probe)
    client = None
    try:
        client = Client(port)
        assert _pump(ex, client, lambda: client.info is not None)
        client.send(op='advertise', channels=[{
            'id': 3, 'topic': '/chatter', 'encoding': 'cdr', 'schemaName': 'std_msgs/msg/String',
            'schemaEncoding': 'ros2msg', 'schema': 'string data'}])
        assert _pump(ex, client, lambda: client.status)
        assert client.status[0]['level'] == 2  # error
        assert 'clientPublish' in client.status[0]['message']
        cdr = bytes([0, 1, 0, 0, 3, 0, 0, 0]) + b'hi\x00'
        client.ws.send(bytes([1]) + struct.pack('<I', 3) + cdr)
        spin_until(ex, lambda: client.poll() or False, timeout=1.0)
        assert heard == []
        assert probe.count_publishers('/chatter') == 0  # the monitor made no publisher
    finally:
        if client is not None:
            client.close()
        mon.on_exit()
        destroy(ex, [mon, probe])


class _Logger:
    def __init__(self):
        self.lines = []

    def warning(self, text):
        self.lines.append(text)


def test_other_host_warns():
    """A host other than the loopback names logs that the topics are open to the network."""
    log = _Logger()
    server = FoxgloveServer('127.0.0.2', free_port(), logger=log)  # loopback, not the default
    try:
        assert listening_addresses(server.port) == ['127.0.0.2']
        assert len(log.lines) == 1 and 'open to the network' in log.lines[0]
    finally:
        server.close()
    quiet = _Logger()
    FoxgloveServer('127.0.0.1', free_port(), logger=quiet).close()
    assert quiet.lines == []


def test_bringup_options():
    """--foxglove [PORT] and --record [PATH] set the monitor's parameters; host needs a port."""
    import argparse
    parser = add_bringup_arguments(argparse.ArgumentParser())
    assert bringup_node_params(parser.parse_args([])) == {}
    params = bringup_node_params(parser.parse_args(['--foxglove', '--record']))
    assert params == {'monitor_node': {'foxglove_port': FOXGLOVE_PORT, 'record': True}}
    params = bringup_node_params(parser.parse_args(['--foxglove', '9000', '--foxglove-host',
                                                    '::1', '--record', 'a.mcap']))
    assert params['monitor_node']['foxglove_port'] == 9000
    assert params['monitor_node']['foxglove_host'] == '::1'
    assert params['monitor_node']['record_path'].endswith('a.mcap')
    with pytest.raises(SystemExit):
        parser.parse_args(['--foxglove', '70000'])
    with pytest.raises(Exception, match='needs --foxglove'):
        bringup_node_params(parser.parse_args(['--foxglove-host', '::1']))


def test_in_process_bringup_serves_the_robot(ros_context, domain_id):
    """
    bringup --in-process --foxglove: a client gets display_node's markers, and they decode.

    The run starts only once the client is subscribed: sim_node waits for a cm_pose
    subscriber beyond bringup's own two (the monitor and its recorder), a node of this
    test that subscribes once the server has taken the client's subscription
    (:func:`subscribe`). A lockstep run of 8 s took 0.4-1.9 s of wall time here; a
    client subscribing while it ran could come after its end (channels closed).
    """
    import threading

    from snake_ros.cli.bringup import run_in_process

    port = free_port()
    gate = Probe(ros_context, name='foxglove_gate')  # never spun: it only counts as matched
    got = {}
    errors = []

    def client():
        try:
            c = connect_when_up(port)
            try:
                assert poll_until(c, lambda: '/markers' in c.channels), 'no /markers channel'
                chan = c.channels['/markers']
                assert subscribe(c, 1, chan['id']), 'the subscription was not taken'
                gate.listen(PoseStamped, 'cm_pose', qos.STATE)  # the sim may start
                assert poll_until(c, lambda: c.messages), 'no marker arrived'
                got['channel'], got['data'] = chan, c.messages[0][2]
                got['subscriptions'] = {sub for sub, _, _ in c.messages}
            finally:
                c.close()
        except Exception as exc:  # noqa: BLE001 - reported by the test thread
            errors.append(exc)

    thread = threading.Thread(target=client, daemon=True)
    thread.start()
    try:
        summary = run_in_process(duration=8.0, domain_id=domain_id, timeout=240,
                                 node_params={'monitor_node': {'foxglove_port': port,
                                                               'coefficients_source': 'given'},
                                              'sim_node': {'start_subscribers': 3}})
        thread.join(timeout=60)
    finally:
        gate.destroy_node()
    assert not thread.is_alive(), 'the client did not finish'
    assert not errors, errors
    assert summary['sim']['finished']
    assert got['subscriptions'] == {1}
    msg = _decode(got['channel'], got['data'])
    links = [m for m in msg.markers if m.ns == 'links']
    assert len(links) == 10 and all(math.isclose(m.scale.x, 0.14) for m in links)


def subscribe(client, sub_id, channel_id, timeout=120.0):
    """
    Subscribe ``sub_id`` to ``channel_id``; True once the server has taken it.

    A subscription to a channel id that does not exist, sent after it, is answered
    with an error status once the server has handled the first (it handles a client's
    messages in order). foxglove-sdk sends a channel's advertisement before it notes
    the channel as advertised to the client, so a subscription sent on receipt can be
    refused ('Unknown channel ID'); it is then sent again.
    """
    import time
    deadline = time.monotonic() + timeout
    unknown = max(c['id'] for c in client.channels.values()) + 1_000_000
    taken = None
    while taken is None:
        taken = _subscribe_once(client, sub_id, channel_id, unknown, deadline - time.monotonic())
    return taken


def _subscribe_once(client, sub_id, channel_id, unknown, timeout):
    """One try of :func:`subscribe`: True taken, None refused, False no answer in time."""
    n = len(client.status)
    client.send(op='subscribe', subscriptions=[{'id': sub_id, 'channelId': channel_id}])
    client.send(op='subscribe', subscriptions=[{'id': sub_id + 1, 'channelId': unknown}])

    def answers():
        return [s['message'] for s in client.status[n:]]

    if not poll_until(client, lambda: f'Unknown channel ID: {unknown}' in answers(), timeout):
        return False
    return None if f'Unknown channel ID: {channel_id}' in answers() else True


def poll_until(client, predicate, timeout=120.0):
    """Take the client's frames until ``predicate()`` is true or ``timeout`` [s] passes."""
    import time
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        client.poll(timeout=0.5)
    return True


def connect_when_up(port, timeout=120.0):
    """A Client once the server (started by the monitor) accepts connections."""
    import time
    deadline = time.monotonic() + timeout
    while True:
        try:
            return Client(port)
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)
