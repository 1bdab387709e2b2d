"""
Replay a recorded MCAP log: republish the raw bytes with the recorded timing.

``Replayer(node, path, rate=1.0, loop=False, topics=None, start_offset=0.0,
clock=False)`` creates one publisher per recorded topic (QoS from the channel's
``offered_qos_profiles``: reliability, durability, so latched topics are latched
again, depth and lifespan) and publishes the stored CDR bytes unchanged, spaced by
the recorded log times divided by ``rate``. ``start_offset`` skips the first
seconds of the log. With ``clock=True`` a ``rosgraph_msgs/Clock`` is published on
``/clock`` before each message, from the message's ``publish_time`` (its source
or sim stamp; the clock never goes backwards: a message stamped before the last
published clock publishes none; a recorded ``/clock`` topic is then not replayed).

Publishing runs in a background thread (:meth:`Replayer.start`, :meth:`wait`,
:meth:`stop`) or in the caller's (:meth:`play`); rclpy publishers are thread safe,
and the node need not be spun for publishing.
"""

import threading
import time

from .errors import BagError
from .qos import dict_to_qos
from .reader import BagReader, get_message_class


class Replayer:
    """
    Publish the messages of a log with its timing (see module docstring).

    Parameters
    ----------
    node : rclpy.node.Node
        Node owning the publishers.
    path : str or BagReader
        The log file.
    rate : float
        Speed factor (> 0); 2 plays twice as fast.
    loop : bool
        Start again at the end.
    topics : iterable of str, optional
        Only these topics.
    start_offset : float
        Seconds of the log to skip from its start.
    clock : bool
        Publish /clock from the messages' publish times.

    Raises
    ------
    BagError
        Bad file or arguments.

    """

    def __init__(self, node, path, rate=1.0, loop=False, topics=None, start_offset=0.0,
                 clock=False):
        if not rate > 0:
            raise BagError(f'rate must be > 0, not {rate}')
        if start_offset < 0:
            raise BagError(f'start_offset must be >= 0, not {start_offset}')
        self.node = node
        self.reader = path if isinstance(path, BagReader) else BagReader(path)
        self.rate = float(rate)
        self.loop = bool(loop)
        self.start_offset = float(start_offset)
        self.clock = bool(clock)
        summaries = self.reader.topics()
        names = [t.topic for t in summaries]
        if topics:
            missing = sorted(set(topics) - set(names))
            if missing:
                self.node.get_logger().warning(f'topics not in the log: {", ".join(missing)}')
        self.topics = [t.topic for t in summaries if (not topics or t.topic in topics)
                       and not (self.clock and t.topic == '/clock')]
        self._publishers = {}
        for t in summaries:
            if t.topic not in self.topics:
                continue
            qos = dict_to_qos(t.qos[0]) if t.qos else dict_to_qos({})
            self._publishers[t.topic] = node.create_publisher(get_message_class(t.type),
                                                              t.topic, qos)
        self._clock_pub = None
        if self.clock:
            from rosgraph_msgs.msg import Clock
            self._clock_pub = node.create_publisher(Clock, '/clock', 10)
        self.published = {name: 0 for name in self.topics}
        self.loops = 0
        self._stop = threading.Event()
        self._thread = None
        self.error = None

    @property
    def done(self):
        """Whether playback finished (or was stopped) in the background thread."""
        return self._thread is not None and not self._thread.is_alive()

    def _clock_msg(self, ns):
        from rosgraph_msgs.msg import Clock
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(int(ns), 10**9)
        return msg

    def play_once(self):
        """Publish the log once, in the caller's thread; returns the messages published."""
        start = self.reader.start_time
        if start is None:
            return 0
        first = start + int(self.start_offset * 1e9)
        t0 = None
        n = 0
        last_clock = None
        for msg in self.reader.messages(topics=self.topics, start_time=first):
            if self._stop.is_set():
                break
            if t0 is None:
                t0 = time.monotonic()
            due = t0 + (msg.log_time - first) / 1e9 / self.rate
            while not self._stop.is_set():
                delay = due - time.monotonic()
                if delay <= 0:
                    break
                self._stop.wait(min(delay, 0.1))
            if self._stop.is_set():
                break
            if self._clock_pub is not None and (last_clock is None
                                                or msg.publish_time > last_clock):
                last_clock = msg.publish_time
                self._clock_pub.publish(self._clock_msg(msg.publish_time))
            self._publishers[msg.topic].publish(bytes(msg.data))
            self.published[msg.topic] += 1
            n += 1
        return n

    def play(self):
        """Publish the log (repeatedly with ``loop``) until the end or :meth:`stop`."""
        while not self._stop.is_set():
            self.play_once()
            self.loops += 1
            if not self.loop:
                break

    def _run(self):
        try:
            self.play()
        except Exception as exc:  # noqa: BLE001 - reported through .error and the logger
            if self._stop.is_set() or not self.node.context.ok():
                return  # a publish raced the stop or the context's shutdown (SIGINT): a stop
            self.error = exc
            self.node.get_logger().error(f'replay failed: {exc}')

    def start(self):
        """Play in a background thread."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name='snake_ros_replay',
                                            daemon=True)
            self._thread.start()

    def wait(self, timeout=None):
        """Wait for the background playback; returns whether it finished."""
        if self._thread is None:
            return True
        self._thread.join(timeout)
        return not self._thread.is_alive()

    def request_stop(self):
        """Ask the playback to stop, without waiting (safe from a signal handler)."""
        self._stop.set()

    def stop(self, timeout=5.0):
        """Stop playback and join the thread; returns whether it ended within ``timeout`` s."""
        self._stop.set()
        ended = self.wait(timeout)
        if not ended:
            self.node.get_logger().warning(
                f'the playback thread did not end within {timeout:g} s of the stop')
        return ended

    def close(self):
        """Stop, destroy the publishers and close the file."""
        self.stop()
        for pub in self._publishers.values():
            self.node.destroy_publisher(pub)
        if self._clock_pub is not None:
            self.node.destroy_publisher(self._clock_pub)
        self._publishers.clear()
        self.reader.close()
