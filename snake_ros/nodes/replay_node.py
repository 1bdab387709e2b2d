"""
ROS 2 node replaying a snake_ros / rosbag2 MCAP log (``ros2 run snake_ros replay_node``).

Parameters
----------
file : string
    The .mcap file (required).
rate : double
    Speed factor, in (0, 100]; default 1.0.
loop : bool
    Repeat the log; default false.
topics : string array
    Only these topics; default all.
start_offset : double
    Seconds of the log to skip, >= 0; default 0.0.
clock : bool
    Publish /clock from the recorded publish times; default false.

Usage: ``replay_node FILE [--rate R] [--loop] [--topics T ...] [--start-offset S]
[--clock] [--ros-args ...]``; options given on the command line override the
parameters (``-p rate:=2.0`` etc. apply otherwise).

"""

import argparse
import faulthandler
import sys

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
import rclpy
from rclpy.exceptions import ParameterException, ParameterUninitializedException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from snake_ros.recording.errors import BagError
from snake_ros.recording.replay import Replayer

from .runner import (DeferredSigint, EXIT_FAULT, InputFaults, RCLError, ros_args_error,
                     spin_once)

EXIT_WATCHDOG = 20.0  # wall time [s] of a shutdown after which all tracebacks go to stderr


class ReplayNode(Node):
    """
    Node that replays a log (parameters in the module docstring).

    Parameters
    ----------
    node_name : str
        Default ``replay_node``.
    **kwargs
        Forwarded to :class:`rclpy.node.Node` (context, parameter_overrides, ...).

    Raises
    ------
    BagError
        When the file is missing or unreadable.

    """

    def __init__(self, node_name='replay_node', **kwargs):
        super().__init__(node_name, **kwargs)
        self.declare_parameter('file', '', ParameterDescriptor(
            description='MCAP log file to replay'))
        self.declare_parameter('rate', 1.0, ParameterDescriptor(
            description='speed factor', floating_point_range=[FloatingPointRange(
                from_value=0.0, to_value=100.0, step=0.0)]))
        self.declare_parameter('loop', False, ParameterDescriptor(description='repeat'))
        self.declare_parameter('topics', Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            description='topics to replay (empty: all)'))
        self.declare_parameter('start_offset', 0.0, ParameterDescriptor(
            description='seconds of the log to skip', floating_point_range=[
                FloatingPointRange(from_value=0.0, to_value=1e9, step=0.0)]))
        self.declare_parameter('clock', False, ParameterDescriptor(
            description='publish /clock from the log'))
        self.replayer = None
        try:
            self._setup()
        except BaseException:
            super().destroy_node()
            raise

    def _setup(self):
        path = self.get_parameter('file').value
        rate = float(self.get_parameter('rate').value)
        if not path:
            raise BagError('parameter file is empty: give the log to replay')
        if rate <= 0.0:
            raise BagError('parameter rate must be > 0')
        try:
            topics = self.get_parameter('topics').value or None
        except ParameterUninitializedException:
            topics = None
        self.replayer = Replayer(
            self, path, rate=rate, loop=bool(self.get_parameter('loop').value),
            topics=list(topics) if topics else None,
            start_offset=float(self.get_parameter('start_offset').value),
            clock=bool(self.get_parameter('clock').value))
        reader = self.replayer.reader
        self.get_logger().info(
            f'replaying {path}: {reader.message_count} messages on '
            f'{len(self.replayer.topics)} topics at rate {rate}'
            + (' (recovered file without summary)' if reader.recovered else ''))

    def start(self):
        """Start publishing in the background."""
        self.replayer.start()

    @property
    def done(self):
        """Whether playback has finished."""
        return self.replayer.done

    def destroy_node(self):
        """Stop the playback, then destroy the node."""
        if self.replayer is not None:
            self.replayer.close()
            self.replayer = None
        return super().destroy_node()


def add_replay_arguments(parser):
    """
    Add ``FILE [--rate R] [--loop] [--topics T ...] [--start-offset S] [--clock]``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        Parser (or sub-parser) to extend.

    """
    parser.add_argument('file', help='MCAP log to replay')
    parser.add_argument('--rate', type=float, default=None,
                        help='speed factor (0, 100], default 1 (or the rate parameter)')
    parser.add_argument('--loop', action='store_true', help='repeat the log')
    parser.add_argument('--topics', nargs='+', default=None, metavar='TOPIC',
                        help='replay only these topics')
    parser.add_argument('--start-offset', type=float, default=None, metavar='S',
                        help='seconds of the log to skip, default 0')
    parser.add_argument('--clock', action='store_true', help='publish /clock from the log')
    return parser


def _overrides(args):
    # only what was given on the command line, so that --ros-args -p values still apply
    over = [Parameter('file', value=args.file)]
    if getattr(args, 'rate', None) is not None:
        over.append(Parameter('rate', value=float(args.rate)))
    if getattr(args, 'start_offset', None) is not None:
        over.append(Parameter('start_offset', value=float(args.start_offset)))
    for flag in ('loop', 'clock'):
        if getattr(args, flag, False):
            over.append(Parameter(flag, value=True))
    if getattr(args, 'topics', None):
        over.append(Parameter('topics', value=list(args.topics)))
    return over


def run_replay(args, ros_args=None, exit_watchdog=0.0):
    """
    Replay as parsed by :func:`add_replay_arguments`; returns the exit status.

    SIGINT is handled as in :func:`snake_ros.nodes.runner.run` (no
    KeyboardInterrupt inside the spin loop: :class:`~snake_ros.nodes.runner.DeferredSigint`),
    and it stops the playback thread at once, in the signal handler; the loop
    ends, the thread is joined, and only then are the node and the context
    destroyed. A publish of the thread that races rclpy's shutdown of the context
    is a stop, not a playback error.

    Parameters
    ----------
    args : argparse.Namespace
        ``file``, ``rate``, ``loop``, ``topics``, ``start_offset``, ``clock``.
    ros_args : list of str, optional
        Full argv passed to ``rclpy.init`` (for ``--ros-args``).
    exit_watchdog : float, optional
        If > 0 (the ``replay_node`` process): should the shutdown take longer than
        this [s, wall time], every thread's traceback is written to stderr
        (:func:`faulthandler.dump_traceback_later`), so that a hang says where.

    Returns
    -------
    int
        0 at the end of the log or on SIGINT/SIGTERM, 1 for a playback error, 2 for
        a bad file or arguments, :data:`~snake_ros.nodes.runner.EXIT_FAULT` if a
        service request failed without end.

    """
    rate = getattr(args, 'rate', None)
    if rate is not None and not 0.0 < rate <= 100.0:
        print(f'replay: --rate must be in (0, 100], not {rate}', file=sys.stderr)
        return 2
    if (getattr(args, 'start_offset', None) or 0.0) < 0.0:
        print('replay: --start-offset must be >= 0', file=sys.stderr)
        return 2
    # installed before rclpy.init, whose handler chains to the one installed now
    with DeferredSigint() as sigint:
        return _replay(args, ros_args, sigint, exit_watchdog)


def _replay(args, ros_args, sigint, exit_watchdog):
    context = rclpy.Context()
    try:
        rclpy.init(args=ros_args, context=context)
    except RCLError as exc:
        print(f'replay: {ros_args_error(exc, ros_args or [])}', file=sys.stderr)
        return 2
    node = None
    executor = SingleThreadedExecutor(context=context)
    try:
        try:
            node = ReplayNode(context=context, parameter_overrides=_overrides(args))
        except (BagError, ParameterException) as exc:
            print(f'replay: {str(exc).splitlines()[0] if str(exc) else exc!r}',
                  file=sys.stderr)
            return 2
        executor.add_node(node)
        faults = InputFaults(node)
        sigint.on_signal = node.replayer.request_stop
        sigint.deferred = True
        node.start()
        while (context.ok() and not sigint.received and not node.done
               and faults.fatal is None):
            spin_once(executor, faults, 0.1)
        sigint.deferred = False
        node.replayer.stop()  # the thread ends before the context goes down (ours)
        if faults.fatal is not None:
            node.get_logger().fatal(faults.fatal)
            return EXIT_FAULT
        if node.replayer.error is not None:
            return 1
        if sigint.received or not context.ok():
            return 0  # SIGINT, SIGTERM
        node.get_logger().info(f'replay finished: {sum(node.replayer.published.values())} '
                               'messages published')
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    except RCLError:
        if context.ok():
            raise
        return 0  # the signal's shutdown of the context raced rcl (see runner.run)
    finally:
        sigint.deferred = False
        if exit_watchdog > 0:
            faulthandler.dump_traceback_later(exit_watchdog, exit=False)
        try:
            if node is not None:
                executor.remove_node(node)
                node.destroy_node()
            executor.shutdown(timeout_sec=1.0)
            rclpy.try_shutdown(context=context)
        finally:
            if exit_watchdog > 0:
                faulthandler.cancel_dump_traceback_later()


def replay_main(args):
    """Alias of :func:`run_replay` for the ``snake-ros replay`` CLI."""
    return run_replay(args)


def main(argv=None):
    """Console entry ``replay_node``: argparse on the non-ROS arguments."""
    from rclpy.utilities import remove_ros_args
    argv = list(sys.argv if argv is None else argv)
    parser = argparse.ArgumentParser(
        prog='replay_node', description='Replay a snake_ros / rosbag2 MCAP log.')
    add_replay_arguments(parser)
    args = parser.parse_args(remove_ros_args(argv)[1:])
    return run_replay(args, ros_args=argv, exit_watchdog=EXIT_WATCHDOG)


if __name__ == '__main__':
    sys.exit(main())
