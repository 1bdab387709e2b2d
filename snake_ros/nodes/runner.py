"""
The common ``main`` of the node executables: --help, init, spin, clean shutdown.

A node class provides ``NODE_NAME``, ``DESCRIPTION``, ``PARAMETERS`` (names in
:data:`snake_ros.nodes.parameters.SPECS`), ``TOPICS`` (tuples of direction,
name, type, description), and optionally ``finished`` (True ends the spin
loop), ``exit_code()``, ``on_exit()`` (called once before destruction) and
``failed_takes`` (a :class:`collections.Counter` the spin loop counts into, per
topic, for the node's diagnostics).

No message ends a node (:func:`spin_once`, :class:`InputFaults`): an exception
from taking a message or from its callback (or a timer's, a service's) is
counted per topic in ``failed_takes``, logged as a warning (the first at once,
then at most one line per topic every ``FAULT_LOG_PERIOD`` s, with the cause and
where it was raised), and the node goes on. Only a fault that repeats without
end ends it: when every take or callback of one topic has failed for
``FAULT_WINDOW`` s (at least ``FAULT_MIN_FAILURES`` failures, none succeeded in
between, no pause longer than the window), the node logs one fatal line and the
process exits with ``EXIT_FAULT``. After a failed take the entity and its
callback group are given back to the executor (:func:`_release`: rclpy leaves
both taken). With the SingleThreadedExecutor the loop
runs one ready callback per turn through the public
``Executor.wait_for_ready_callbacks`` and so knows its entity; the
EventsExecutor (C++) does not say which entity failed, and its faults are
counted under ``UNKNOWN``.

SIGINT: rclpy chains its signal handler to Python's, whose default raises
KeyboardInterrupt at whatever Python code runs next. While a node spins that can
be the message class's constructor, which rclpy calls from C++ to convert a
message it has just taken (``Subscription.take_message``): the
KeyboardInterrupt makes that conversion return NULL and pybind11 replaces it by
``RuntimeError: Unable to convert call argument '0' to Python object``, which
used to end the process with exit 1 and a traceback instead of a clean stop.
:func:`run` therefore installs, before ``rclpy.init``, a SIGINT handler that
raises KeyboardInterrupt only outside the spin loop; inside it the handler just
notes the signal (rclpy's own handler shuts the context down, which ends the
loop).
"""

import argparse
import collections
import math
import os
import re
import signal
import sys
import threading
import time
import traceback

import rclpy
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.executors import (ConditionReachedException, ExternalShutdownException,
                             ShutdownException, SingleThreadedExecutor, TimeoutException)
from rclpy.logging import get_logger
from rclpy.utilities import remove_ros_args

try:
    # rcl's errors (bad --ros-args, a params file rcl cannot read) are a class of rclpy's
    # private extension module, exported by no public one (Jazzy and Kilted alike); its
    # public base class RuntimeError stands in where it is missing (test_nodes_cli)
    from rclpy._rclpy_pybind11 import RCLError
except ImportError:  # pragma: no cover - other rclpy layouts
    RCLError = RuntimeError


EXECUTORS = ('single', 'events')
EXIT_FAULT = 3  # a take or callback failed without end (FAULT_WINDOW)
FAULT_WINDOW = 10.0  # wall time [s] every take/callback of one topic may fail before the end
FAULT_MIN_FAILURES = 10  # ... with at least this many failures in a row
FAULT_LOG_PERIOD = 1.0  # wall time [s] between two warnings about one topic
UNKNOWN = '(unknown entity)'  # the key of a fault whose entity the executor does not say
_RCLPY_DIR = os.path.dirname(rclpy.__file__)
DRAIN_TIMEOUT = 10.0  # wall time [s] a finished node waits for its subscribers' acks (drain)
DRAIN_SLICE = 0.05  # [s] one wait of the drain


def make_executor(kind='single', context=None):
    """Return a SingleThreadedExecutor, or rclpy's experimental EventsExecutor ('events')."""
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def entity_name(entity):
    """
    Return the name a fault of ``entity`` is counted and logged under.

    Parameters
    ----------
    entity : rclpy entity or None
        A Subscription (its resolved topic name), a Service or Client
        (``service NAME``), a Timer (``timer PERIOD s``), anything else (its class
        name), None (:data:`UNKNOWN`).

    Returns
    -------
    str

    """
    if entity is None:
        return UNKNOWN
    topic = getattr(entity, 'topic_name', None)
    if topic:
        return topic
    service = getattr(entity, 'service_name', None) or getattr(entity, 'srv_name', None)
    if service:
        return f'service {service}'
    period = getattr(entity, 'timer_period_ns', None)
    if period is not None:
        return f'timer {period * 1e-9:g} s'
    return type(entity).__name__


def fault_cause(exc):
    """
    Describe ``exc`` in one line: the exception, what it means, where it was raised.

    ``Unable to convert call argument '0'`` is pybind11's word for rclpy failing to
    build the message object it took (the message class raised inside
    ``take_message``); the innermost frame is rclpy's for a failed take, the
    callback's for a failed callback.
    """
    text = str(exc).splitlines()[0] if str(exc) else ''
    text = re.sub(r'\s*\(#define PYBIND11_DETAILED_ERROR_MESSAGES.*$', '', text)
    line = f'{type(exc).__name__}: {text}' if text else type(exc).__name__
    if 'Unable to convert call argument' in text:
        line += ' (rclpy could not build the message object it took)'
    frames = traceback.extract_tb(exc.__traceback__)
    if frames:
        last = frames[-1]
        where = 'taking' if last.filename.startswith(_RCLPY_DIR) else 'in'
        line += f' [{where} {os.path.basename(last.filename)}:{last.lineno} {last.name}]'
    return line


class InputFaults:
    """
    Faults of one node's takes and callbacks: counted per topic, logged throttled, survived.

    Parameters
    ----------
    node : rclpy.node.Node
        The node; its ``failed_takes`` Counter (if it has one) is counted into, and
        its logger logs. A fault while its context is shut down (a callback that
        publishes after SIGINT) is neither counted nor logged.
    window : float, optional
        Wall time [s] (default :data:`FAULT_WINDOW`) for which every take or callback
        of one entity may fail before :attr:`fatal` is set.
    min_failures : int, optional
        Failures in a row (default :data:`FAULT_MIN_FAILURES`) the window needs too.
    log_period : float, optional
        Wall time [s] between two warnings about one topic (default
        :data:`FAULT_LOG_PERIOD`); the first is logged at once.
    clock : callable, optional
        Wall time [s] (default :func:`time.monotonic`); tests pass a fake one.

    Attributes
    ----------
    counts : collections.Counter
        Failures per name (:func:`entity_name`): the node's ``failed_takes``.
    fatal : str or None
        Set, with the line to log, once a fault has repeated without end.

    """

    def __init__(self, node, window=None, min_failures=None, log_period=None,
                 clock=time.monotonic):
        self._node = node
        counts = getattr(node, 'failed_takes', None)
        self.counts = counts if counts is not None else collections.Counter()
        self._window = FAULT_WINDOW if window is None else float(window)
        self._min = FAULT_MIN_FAILURES if min_failures is None else int(min_failures)
        self._log_period = FAULT_LOG_PERIOD if log_period is None else float(log_period)
        self._clock = clock
        self._streaks = {}  # entity -> [first failure, last failure, failures] (wall [s])
        self._logged = {}  # name -> [time of the last line, failures not logged since]
        self.fatal = None

    def failed(self, entity, exc):
        """Count and (throttled) log a failed take or callback of ``entity``."""
        if not self._node.context.ok():
            return  # shutting down: a callback's publish after SIGINT, not an input fault
        now = self._clock()
        name = entity_name(entity)
        self.counts[name] += 1
        cause = fault_cause(exc)
        streak = self._streaks.get(entity)
        if streak is None or now - streak[1] > self._window:
            streak = self._streaks[entity] = [now, now, 0]
        streak[1] = now
        streak[2] += 1
        if now - streak[0] >= self._window and streak[2] >= self._min and self.fatal is None:
            self.fatal = (f'{name}: every take or callback failed for {now - streak[0]:.1f} s '
                          f'({streak[2]} in a row, the last: {cause}); giving up')
        logged = self._logged.setdefault(name, [-math.inf, 0])
        if now - logged[0] < self._log_period:
            logged[1] += 1
            return
        more = f'; {logged[1]} more since the last line' if logged[1] else ''
        logged[:] = [now, 0]
        self._node.get_logger().warning(
            f'{name}: a message could not be taken or handled: {cause}; '
            f'{self.counts[name]} failed so far{more}; the node goes on')

    def succeeded(self, entity):
        """End the fault streak of ``entity`` (if any): a take and callback of it succeeded."""
        if self._streaks:
            self._streaks.pop(entity, None)


def failed_take_values(counts):
    """
    Diagnostic values of a node's ``failed_takes``: the total and ``failed_takes:NAME``.

    Parameters
    ----------
    counts : mapping
        Failures per name (:func:`entity_name`).

    Returns
    -------
    dict
        ``failed_takes`` (total) and one ``failed_takes:NAME`` per name, sorted.

    """
    values = {'failed_takes': sum(counts.values())}
    values.update((f'failed_takes:{name}', n) for name, n in sorted(counts.items()))
    return values


def spin_once(executor, faults, timeout_sec):
    """
    One turn of ``executor``: what ``executor.spin_once`` does, but a fault does not raise.

    With a SingleThreadedExecutor: wait up to ``timeout_sec`` for a ready entity
    (``wait_for_ready_callbacks``), run its handler (take and callback), and report
    the result to ``faults`` (:class:`InputFaults`) with the entity. With another
    executor (the EventsExecutor): its ``spin_once``, a failure reported for an
    unknown entity. ExternalShutdownException (the context was shut down) and
    anything not an Exception (KeyboardInterrupt) still propagate; an error of the
    wait itself propagates too, unless the context was shut down meanwhile (then
    it returns: the caller's ``while rclpy.ok()`` ends).
    """
    if not isinstance(executor, SingleThreadedExecutor):
        try:
            executor.spin_once(timeout_sec=timeout_sec)
        except ExternalShutdownException:
            raise
        except Exception as exc:  # noqa: BLE001 - no take or callback ends the node
            faults.failed(None, exc)
        else:
            faults.succeeded(None)
        return
    try:
        handler, entity, _ = executor.wait_for_ready_callbacks(timeout_sec)
    except (ShutdownException, TimeoutException, ConditionReachedException):
        return
    except Exception:  # noqa: BLE001
        if executor.context.ok():
            raise
        return  # the context was shut down meanwhile (SIGINT): the caller's loop ends
    handler()
    exc = handler.exception()
    if exc is None:
        faults.succeeded(entity)
    elif isinstance(exc, ExternalShutdownException) or not isinstance(exc, Exception):
        raise exc
    else:
        faults.failed(entity, exc)
        _release(entity)


def _release(entity):
    """
    After a take that raised in rclpy's handler: let the executor wait for ``entity`` again.

    rclpy's executors (7.1 and 9 alike) mark an entity busy (``_executor_event``)
    and take its callback group (``beginning_execution``) before the take, and
    undo both only once the take has returned: a take that raised left the entity
    out of every later wait and, in the node's default (mutually exclusive) group,
    every other subscription and timer of the node too (measured: not one later
    message handled, on any topic). That flag is private; without it (another
    rclpy layout) there is nothing to undo here. The group is given back with its
    public ``ending_execution``. After a failed callback both were undone already.
    """
    if not getattr(entity, '_executor_event', False):
        return
    entity._executor_event = False
    group = getattr(entity, 'callback_group', None)
    if group is not None and not group.can_execute(entity):
        group.ending_execution(entity)


class DeferredSigint:
    """
    Python's SIGINT handler while :func:`run` runs: KeyboardInterrupt, except in the spin loop.

    In the spin loop (``deferred`` true) it only sets ``received`` (and calls
    ``on_signal``, if given, in the main thread): a KeyboardInterrupt raised in a
    message constructor that rclpy runs inside ``take_message`` would become a
    RuntimeError there (see the module docstring). rclpy's C handler, installed by
    ``rclpy.init`` and chained to this one, shuts the contexts down, which ends
    the loop.

    Parameters
    ----------
    on_signal : callable, optional
        Called without arguments at each SIGINT (replay_node: stop the playback
        thread at once).

    """

    def __init__(self, on_signal=None):
        self.received = False
        self.deferred = False
        self.on_signal = on_signal
        self._previous = None

    def __call__(self, signum, frame):
        self.received = True
        if self.on_signal is not None:
            self.on_signal()
        if not self.deferred:
            raise KeyboardInterrupt

    def install(self):
        """Install (main thread only; elsewhere signals do not reach Python anyway)."""
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self)

    def restore(self):
        """Put the previous handler back."""
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None

    def __enter__(self):
        """Install the handler (:meth:`install`) for the ``with`` block."""
        self.install()
        return self

    def __exit__(self, *exc):
        """Put the previous handler back (:meth:`restore`)."""
        self.restore()
        return False


def drain(node, executor, faults, timeout=DRAIN_TIMEOUT):
    """
    Wait until every reliable subscriber has acknowledged what ``node`` published.

    A node that ends (sim_node after its duration) takes its writers along, and a
    subscriber that has not received the last messages by then never gets them: a
    writer that is gone resends nothing. Under load that is a listener whose
    middleware threads run late, or one that has not yet matched the writer on its
    side. Measured: a cm_pose listener process stopped (SIGSTOP) from the first
    state of a 1 s lockstep run until 3 s later got none of the other 100 states
    when the sim exited at once (3 of 3 runs), all of them with this wait (6 of 6;
    3 of 6 with a 5 s bound, as a lost sample is resent only after a heartbeat).
    Acknowledgements come with the writer's heartbeats (every 3 s in Fast DDS), so
    the wait takes up to about 3 s when every subscriber is current (1.5-2 s at
    the end of a lockstep run here). Bounded: a subscriber that never answers (a
    killed process, still matched) costs ``timeout`` s and a warning. Returns True
    if every subscriber answered.
    """
    for _ in range(5):  # callbacks already due (a last timer) before the publishers go
        spin_once(executor, faults, 0.02)
    deadline = time.monotonic() + timeout
    pending = list(node.publishers)
    # short waits, so that a signal (the context shut down) ends it at once
    while pending and time.monotonic() < deadline and node.context.ok():
        try:
            pending = [p for p in pending
                       if not p.wait_for_all_acked(Duration(seconds=DRAIN_SLICE))]
        except (RCLError, RuntimeError):  # the context is shutting down (a signal)
            return False
    if pending and node.context.ok():
        node.get_logger().warning(
            f'the last messages on {", ".join(p.topic_name for p in pending)} were not '
            f'acknowledged by every subscriber within {timeout:g} s')
    return not pending


def topics_text(topics):
    """Help lines for the topics table."""
    return '\n'.join(f'  {d:4s} {name} [{typ}]: {desc}' for d, name, typ, desc in topics)


def build_parser(node_cls):
    """Build the argparse parser whose --help lists the node's parameters and topics."""
    from .parameters import help_text  # the node classes import it; replay_node need not
    epilog = (f'parameters (--ros-args -p NAME:=VALUE or --params-file FILE):\n'
              f'{help_text(node_cls.PARAMETERS)}\n\ntopics (relative to the namespace; '
              f'-r __ns:=/NS):\n{topics_text(node_cls.TOPICS)}')
    parser = argparse.ArgumentParser(
        prog=node_cls.NODE_NAME, description=node_cls.DESCRIPTION, epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        usage='%(prog)s [-h] [--executor {single,events}] [--ros-args ...]')
    parser.add_argument('--executor', choices=EXECUTORS, default='single',
                        help='rclpy executor (events: the experimental EventsExecutor)')
    return parser


def _params_files(argv):
    """Return the files given with ``--params-file`` in ``argv``."""
    return [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == '--params-file']


def ros_args_error(exc, argv):
    """
    One line for an rcl error about the command line (malformed or missing params file).

    rcl's message carries C source locations (``, at /project/src/...``); they
    are dropped. When a params file is named, it is also parsed with PyYAML so
    that the line says where the YAML is broken.
    """
    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    text = re.sub(r',? at /[^,]*\.c:\d+', '', text).strip()
    for path in _params_files(argv):
        try:
            with open(path, encoding='utf-8') as fh:
                content = fh.read()
        except OSError as err:
            return f'cannot read params file {path!r}: {err.strerror}'
        try:
            import yaml
            yaml.safe_load(content)
        except ImportError:  # pragma: no cover - PyYAML is a dependency
            break
        except yaml.YAMLError as err:
            mark = getattr(err, 'problem_mark', None)
            where = f' line {mark.line + 1}, column {mark.column + 1}' if mark else ''
            problem = getattr(err, 'problem', None) or str(err).splitlines()[0]
            return f'malformed params file {path!r}{where}: {problem}'
    return f'invalid ROS arguments: {text}'


def unknown_ros_args(exc):
    """
    Return True if ``exc`` is rcl's error for arguments it does not know after --ros-args.

    Parameters
    ----------
    exc : Exception
        An error of ``rclpy.utilities.remove_ros_args``.

    Returns
    -------
    bool
        By the class name ``UnknownROSArgsError``, which no public rclpy module exports.

    """
    return type(exc).__name__ == 'UnknownROSArgsError'


def _fail(name, line):
    """Log one fatal line (no traceback); the exit code of a failed start."""
    get_logger(name).fatal(line)
    return 1


def run(node_cls, argv=None):
    """
    Run ``node_cls`` as a process; return the exit code.

    0 on a clean stop (SIGINT, SIGTERM, or the node finished), 1 with one log
    line if a parameter is invalid at start (out of range, wrong type, a
    malformed or missing params file), :data:`EXIT_FAULT` with one fatal line if
    a take or callback failed without end (:class:`InputFaults`), else
    ``node.exit_code()``.
    """
    argv = list(sys.argv if argv is None else argv)
    try:
        ros_free = remove_ros_args(argv)
    except RuntimeError as exc:  # the base of RCLError and of UnknownROSArgsError
        if unknown_ros_args(exc):  # e.g. --help after --ros-args
            return _fail(node_cls.NODE_NAME, f'unknown ROS arguments {exc}: node options such '
                         'as --help go before --ros-args (or end the ROS arguments with --)')
        if not isinstance(exc, RCLError):
            raise
        # malformed --ros-args, e.g. a params file rcl cannot parse
        return _fail(node_cls.NODE_NAME, ros_args_error(exc, argv))
    args = build_parser(node_cls).parse_args(ros_free[1:])
    # installed before rclpy.init, whose handler chains to the one installed now
    with DeferredSigint() as sigint:
        return _run(node_cls, argv, args, sigint)


def _run(node_cls, argv, args, sigint):
    from .parameters import ParameterError  # as in build_parser
    try:
        rclpy.init(args=argv)
    except RCLError as exc:
        return _fail(node_cls.NODE_NAME, ros_args_error(exc, argv))
    node = None
    executor = None
    code = 0
    try:
        try:
            node = node_cls()
        except (ParameterError, ParameterException) as exc:
            return _fail(node_cls.NODE_NAME, f'invalid parameter: {exc}')
        except RCLError as exc:  # e.g. a params-file value rcl cannot apply
            return _fail(node_cls.NODE_NAME, f'invalid parameter: {exc}'.splitlines()[0])
        executor = make_executor(args.executor)
        executor.add_node(node)
        faults = InputFaults(node)
        sigint.deferred = True
        while (rclpy.ok() and not sigint.received and faults.fatal is None
               and not getattr(node, 'finished', False)):
            spin_once(executor, faults, 0.1)
        if faults.fatal is None and getattr(node, 'finished', False):
            drain(node, executor, faults)  # the last messages reach every subscriber first
        sigint.deferred = False
        if faults.fatal is not None:
            node.get_logger().fatal(faults.fatal)
            code = EXIT_FAULT
        else:
            code = node.exit_code() if hasattr(node, 'exit_code') else 0
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if rclpy.ok():
            raise
        # SIGINT/SIGTERM: rclpy's handler shuts the context down from another thread, so
        # spin_once can be inside rcl then (making its wait's timer, or a callback
        # publishing) and raise this instead of ExternalShutdownException: the same stop
    finally:
        sigint.deferred = False
        if node is not None:
            if hasattr(node, 'on_exit'):
                node.on_exit()
            if executor is not None:
                executor.remove_node(node)
            node.destroy_node()
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown()
    return code
