"""One way to start and stop a node: init, build, spin until done or told to stop, shut down.

Every entry point (coordinator, worker, play, replay) runs its node through
run_node, as ros2/examples' main() does, with one difference, for signals.
rclpy's own SIGINT handler ends in Python's, which raises KeyboardInterrupt
wherever the main thread is: often inside a callback that the events executor
runs from C++, where it is logged as a fatal exception of the callback or aborts
the process ("terminate called after throwing an instance of
'pybind11::error_already_set'"). So rclpy installs no handlers here; SIGINT,
SIGTERM and SIGHUP get Python handlers that do nothing, and a thread of this
module, told by Python's wakeup fd, sets a flag and wakes the executor. Nothing
is raised anywhere: the callback that runs finishes (the node may cut it short,
see below), the spin loop ends, the node is destroyed and the context shut
down, exit code 0.

The same thread watches the process that started the node, if the launcher
named it (NPC_GA_PARENT_PID): once it is gone, however it died, the node stops as
on SIGTERM. A node started by hand or by `ros2 run` has no such parent.

What run_node asks of a node, both optional:
- `finished`, an rclpy Future: spinning ends once it is done;
- `request_stop()`: called from the signal thread when a stop is requested, so
  that a long callback can end early; it must only set a flag or an Event.
"""

from __future__ import annotations

import argparse
import os
import select
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions

from npc_ga.errors import ConfigError
from npc_ga.launcher import PARENT_PID_ENV  # the pid of the process whose end must end this node
from npc_ga.nodes import heap
from npc_ga.nodes.executor import make_executor

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
# Set to "off" to build nodes without rclpy's parameter services (for comparison).
PARAMETER_SERVICES_ENV = "NPC_GA_PARAMETER_SERVICES"
# Seconds between looks at the parent; also the longest a stop waits for the signal thread.
WATCH_PERIOD = 0.2
# Seconds per spin call: the events executor of rclpy 7.1.6 spins at 100 % CPU
# without dispatching anything when given no timeout.
SPIN_SLICE = 1.0


def parameter_services() -> bool:
    """Return whether nodes start rclpy's parameter services: yes, unless NPC_GA_PARAMETER_SERVICES=off.

    Raises:
        ConfigError: NPC_GA_PARAMETER_SERVICES is neither 'on' nor 'off'.
    """
    choice = os.environ.get(PARAMETER_SERVICES_ENV, "on")
    if choice not in ("on", "off"):
        raise ConfigError(PARAMETER_SERVICES_ENV, choice, "'on' or 'off'")
    return choice == "on"


def make_read_only(node, descriptions: dict | None = None) -> None:
    """Declare every parameter of `node` read-only, with a description, so that `ros2 param describe`
    and other tools can tell before a set that the node reads them once, when it starts.

    Args:
        descriptions: {name: what it is}; a run config key's default says where it is documented.
    """
    descriptions = descriptions or {}
    for name in node.list_parameters([], 0).names:
        if name in ("use_sim_time", "start_type_description_service"):
            continue  # ROS's own, which rclpy manages
        current = node.describe_parameter(name)
        what = descriptions.get(name, f"run config key {name} (docs/parameters.md)")
        descriptor = ParameterDescriptor(
            name=name,
            type=current.type,
            description=f"{what}; read once, when the node starts: restart it to change",
            read_only=True,
            dynamic_typing=current.dynamic_typing,
        )
        node.set_descriptor(name, descriptor)


def refuse_parameter_changes(node) -> None:
    """Refuse every later change of `node`'s parameters, saying why: it reads them once, when it starts."""

    def refuse(parameters) -> SetParametersResult:
        names = ", ".join(p.name for p in parameters)
        return SetParametersResult(
            successful=False, reason=f"{names}: read once, when the node starts; restart it to change"
        )

    node.add_on_set_parameters_callback(refuse)


def process_identity(pid: int) -> tuple[str, int] | None:
    """Return (state, start time in clock ticks) of process `pid`, from /proc, or None if it does not exist."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    # Fields after the command name (which may hold spaces and parentheses):
    # the state is field 3 of stat, the start time field 22.
    fields = stat.rsplit(")", 1)[1].split()
    return fields[0], int(fields[19])


class ParentWatch:
    """Tell whether the process that started this one still runs (not a zombie, not a reused pid)."""

    def __init__(self, pid: int):
        self.pid = pid
        identity = process_identity(pid)
        self.started = identity[1] if identity else None

    def alive(self) -> bool:
        """Return whether the parent still runs."""
        identity = process_identity(self.pid)
        return identity is not None and identity[0] not in ("Z", "X") and identity[1] == self.started


def parent_from_env() -> ParentWatch | None:
    """Return a watch on the process named by NPC_GA_PARENT_PID, or None where it is unset.

    Raises:
        ConfigError: NPC_GA_PARENT_PID is not a process id.
    """
    text = os.environ.get(PARENT_PID_ENV, "")
    if not text:
        return None
    if not text.isdigit() or int(text) < 1:
        raise ConfigError(PARENT_PID_ENV, text, "a process id (a positive integer)")
    return ParentWatch(int(text))


class StopRequests:
    """Take SIGINT, SIGTERM and SIGHUP without raising anywhere, and watch the parent.

    Python's handlers of the signals do nothing; Python's wakeup fd carries the
    signal's number to a thread of this class, which reacts at once, whichever
    thread the kernel interrupted and whatever the main thread is doing (waiting
    in the executor's C++ code included). Open and close it in the main thread.
    """

    def __init__(self, parent: ParentWatch | None = None):
        self.requested = threading.Event()
        self.reason = ""
        self._parent = parent
        self._lock = threading.Lock()
        self._listeners: list[Callable[[], None]] = []
        self._closed = threading.Event()
        self._reader, writer = socket.socketpair()
        writer.setblocking(False)
        self._writer = writer
        self._handlers = {sig: signal.signal(sig, self._ignore) for sig in STOP_SIGNALS}
        self._old_wakeup = signal.set_wakeup_fd(writer.fileno(), warn_on_full_buffer=False)
        self._thread = threading.Thread(target=self._watch, name="npc_ga_stop_requests", daemon=True)
        self._thread.start()

    @staticmethod
    def _ignore(signum, frame) -> None:
        """Do nothing in the main thread: the wakeup fd has told the watch thread already."""

    def listen(self, callback: Callable[[], None]) -> None:
        """Call `callback` (from the watch thread) when a stop is requested; at once if it was already."""
        with self._lock:
            if not self.requested.is_set():
                self._listeners.append(callback)
                return
        callback()

    def forget(self) -> None:
        """Drop every listener (before what they touch is destroyed)."""
        with self._lock:
            self._listeners.clear()

    def request(self, reason: str) -> None:
        """Request a stop (once) and tell the listeners."""
        with self._lock:
            if self.requested.is_set():
                return
            self.reason = reason
            self.requested.set()
            listeners = list(self._listeners)
        for callback in listeners:
            callback()

    def _watch(self) -> None:
        while not self._closed.is_set():
            ready, _, _ = select.select([self._reader], [], [], WATCH_PERIOD)
            if ready:
                for signum in self._reader.recv(64):
                    if signum in STOP_SIGNALS:
                        self.request(signal.Signals(signum).name)
            elif self._parent is not None and not self.requested.is_set() and not self._parent.alive():
                self.request(f"the parent process {self._parent.pid} is gone")

    def close(self) -> None:
        """Stop the watch thread; give the signals back their previous handlers."""
        signal.set_wakeup_fd(self._old_wakeup)
        for sig, handler in self._handlers.items():
            signal.signal(sig, handler)
        self._closed.set()
        self._writer.close()  # wakes the thread's select
        self._thread.join(timeout=2 * WATCH_PERIOD + 1)
        self._reader.close()


def run_node(build: Callable, prog: str, *, args=None, context=None, linger: float = 0.0) -> int:
    """Build a node with `build(context)`, spin it until it is finished or told to stop, and destroy it.

    With no `context`, this owns the process's ROS: it inits the default context
    (rclpy's signal handlers off), takes the signals, watches the parent, and
    shuts the context down at the end.

    Args:
        build: returns the node, given the context it must use.
        prog: the name that starts every error line (e.g. 'npc_ga worker').
        args: command-line arguments for rclpy.init (default sys.argv).
        context: an initialized context to use instead; it is left running.
        linger: seconds to keep spinning after the node finished (reliable DDS
            delivers the last samples while the publishers still exist).

    Returns:
        0 once the node finished or a stop was requested; 2 if the node could not
        be built for a bad value (ConfigError, or a ValueError such as BagError);
        3 if it stopped early for a fault it names in `node.failure`.
    """
    own = context is None
    try:
        stop = StopRequests(parent_from_env()) if own else None
    except ConfigError as exc:
        print(f"{prog}: {exc}", file=sys.stderr, flush=True)
        return 2
    node = None
    try:
        if own:
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
            context = rclpy.get_default_context()
        try:
            node = build(context)
            executor = make_executor(node.context)
        except ConfigError as exc:
            print(f"{prog}: bad parameter: {exc}", file=sys.stderr, flush=True)
            return 2
        except ValueError as exc:  # a BagError: a bag or genome file that cannot be used
            print(f"{prog}: {exc}", file=sys.stderr, flush=True)
            return 2
        executor.add_node(node)
        if own:
            heap.settle()  # the process is this node's: what it made so far lives as long as it
        requested = stop.requested if stop else threading.Event()
        if stop is not None:
            # Both executors' wake() is thread-safe (the events executor has no guard conditions).
            stop.listen(executor.wake)
            if hasattr(node, "request_stop"):
                stop.listen(node.request_stop)
        spin(executor, node, requested, linger)
        if stop is not None and stop.reason:
            node.get_logger().info(f"stopping: {stop.reason}")
        failure = getattr(node, "failure", "")
        if failure:  # the node stopped its work early for a fault it named (a full disk)
            print(f"{prog}: {failure}", file=sys.stderr, flush=True)
            return 3
        return 0
    finally:
        if stop is not None:
            stop.forget()
        if node is not None:
            node.destroy_node()
        if own:
            rclpy.try_shutdown()
            stop.close()


def run_script(prog: str, description: str, add_arguments: Callable, run: Callable, args=None) -> int:
    """Run a console script that takes options of its own: parse them (ROS arguments set apart), then `run`."""
    argv = rclpy.utilities.remove_ros_args(args if args is not None else sys.argv)[1:]
    parser = add_arguments(argparse.ArgumentParser(prog=prog, description=description))
    return run(parser.parse_args(argv))


def spin(executor, node, stop: threading.Event, linger: float = 0.0) -> None:
    """Spin until `node.finished` is done, `stop` is set or the context shuts down; then linger if finished."""
    finished = getattr(node, "finished", None)

    def done() -> bool:
        return finished is not None and finished.done()

    try:
        while not (done() or stop.is_set()) and node.context.ok():
            executor.spin_once(timeout_sec=SPIN_SLICE)
        deadline = time.monotonic() + linger
        while done() and not stop.is_set() and node.context.ok() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
    except ExternalShutdownException:
        pass  # the context was shut down from elsewhere: stop as asked
