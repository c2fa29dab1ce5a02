"""Replay node: republish the messages of an npc_ga bag at the recorded pace.

    replay BAG [--rate X | --fast] [--topics T ...] [--loop] [--wait-subscribers S]

The bytes in the bag are published as they are (rclpy publishes serialized
bytes of the publisher's type), on the recorded topics with the live QoS.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time

from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.task import Future

from npc_ga.nodes.lifecycle import run_node, run_script
from npc_ga.nodes.qos import profile
from npc_ga.record import BagError, BagReader
from npc_ga.record.topics import TOPICS

FAST_BATCH = 50  # messages per timer tick with --fast: keeps the executor responsive


def qos_profile(topic: str) -> QoSProfile:
    """Return the rclpy QoS of an npc_ga topic (from npc_ga.record.topics)."""
    return profile(TOPICS[topic].qos)


def message_class(msgtype: str):
    """Return the rosidl Python class of 'pkg/msg/Name'."""
    pkg, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"rate={text} is invalid: must be a number > 0")
    return value


def add_replay_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the replay options to `parser` (shared by `replay` and `npc-ga replay`)."""
    parser.add_argument("bag", help="bag directory (or its .mcap / .db3 file)")
    pace = parser.add_mutually_exclusive_group()
    pace.add_argument("--rate", type=_positive, default=1.0, help="speed factor of the recorded pace (default 1)")
    pace.add_argument("--fast", action="store_true", help="publish as fast as possible")
    parser.add_argument(
        "--topics", nargs="+", metavar="TOPIC", help=f"topics to replay (default: all of {list(TOPICS)})"
    )
    parser.add_argument("--loop", action="store_true", help="start over at the end, until interrupted")
    parser.add_argument(
        "--wait-subscribers",
        type=float,
        default=0.0,
        metavar="S",
        help="wait up to S seconds for a subscriber on every replayed topic before starting",
    )
    return parser


class ReplayNode(Node):
    """Publish a bag's messages; `done` turns True after the last one (never with loop)."""

    def __init__(
        self,
        reader: BagReader,
        *,
        rate: float = 1.0,
        fast: bool = False,
        topics=None,
        loop: bool = False,
        wait_subscribers: float = 0.0,
        context=None,
    ):
        super().__init__("npc_ga_replay", context=context)
        self.reader, self.rate, self.fast, self.loop = reader, rate, fast, loop
        self.topics = list(topics) if topics else [t for t in reader.conns if reader.counts.get(t)]
        unknown = [t for t in self.topics if t not in TOPICS]
        if unknown:
            raise BagError(reader.path, f"topics {unknown} are not npc_ga topics: choose from {list(TOPICS)}")
        self.publishers_ = {
            t: self.create_publisher(message_class(TOPICS[t].msgtype), t, qos_profile(t)) for t in self.topics
        }
        self.published = 0
        self.done = False
        self.failure = ""  # why the replay stopped early (run_node prints it and exits 3)
        self.finished = Future()
        self._wait_until = time.monotonic() + wait_subscribers
        self._pending = None
        self._timer = self.create_timer(0.0 if not wait_subscribers else 0.02, self._tick)
        self._restart()

    def _restart(self) -> None:
        self._messages = self.reader.messages(self.topics)
        self._t0_bag = None
        self._t0_wall = None

    def _ready(self) -> bool:
        if time.monotonic() >= self._wait_until:
            return True
        return all(p.get_subscription_count() > 0 for p in self.publishers_.values())

    def _next(self):
        if self._pending is None:
            self._pending = next(self._messages, None)
            if self._pending is None and self.loop:
                self._restart()
                self._pending = next(self._messages, None)
        return self._pending

    def _tick(self) -> None:
        # No exception may escape a timer callback: the executor would log it as FATAL with its
        # stack and the process would die mid-replay. A bag that turns unreadable ends the replay.
        try:
            self._publish_due()
        except BagError as exc:
            self._fail(str(exc))
        except Exception as exc:  # noqa: BLE001 - any other fault ends the replay, named in one line
            self._fail(f"{type(exc).__name__}: {exc}")

    def _fail(self, problem: str) -> None:
        self.failure = problem
        self.done = True
        self._timer.cancel()
        if not self.finished.done():
            self.finished.set_result(self.published)

    def _publish_due(self) -> None:
        if self.done:
            return
        if self._t0_wall is None and not self._ready():
            return
        sent = 0
        while True:
            item = self._next()
            if item is None:
                self.done = True
                self._timer.cancel()
                self.finished.set_result(self.published)
                self.get_logger().info(f"replay finished: {self.published} messages")
                return
            topic, _, t_ns, data = item
            if self._t0_bag is None:
                self._t0_bag, self._t0_wall = t_ns, time.monotonic()
            if not self.fast:
                due = self._t0_wall + (t_ns - self._t0_bag) / 1e9 / self.rate
                delay = due - time.monotonic()
                if delay > 0:
                    self._reschedule(delay)
                    return
            elif sent >= FAST_BATCH:
                self._reschedule(0.0)
                return
            self.publishers_[topic].publish(data)
            self.published += 1
            sent += 1
            self._pending = None

    def _reschedule(self, delay: float) -> None:
        self._timer.cancel()
        self.destroy_timer(self._timer)
        self._timer = self.create_timer(delay, self._tick)


def run_replay(args, context=None, prog: str = "replay", announce=None) -> int:
    """Replay a bag as described by parsed `args` (see add_replay_arguments); return an exit code.

    `prog` starts every line it prints: 'replay' under ros2 run, 'npc-ga replay' from the npc-ga command.
    `announce(topics)` is called once the bag is found readable, before anything is published.
    """
    try:
        reader = BagReader(args.bag)
    except BagError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return 2
    # BagReader checked every chunk as it opened: a corrupt bag is named before anything is published
    if announce is not None:
        announce(args.topics or [t for t in reader.conns if reader.counts.get(t)])
    try:
        # The linger gives reliable DDS a moment to deliver the last samples before the publishers go.
        return run_node(
            lambda ctx: ReplayNode(
                reader,
                rate=args.rate,
                fast=args.fast,
                topics=args.topics,
                loop=args.loop,
                wait_subscribers=args.wait_subscribers,
                context=ctx,
            ),
            prog,
            context=context,
            linger=0.3,
        )
    finally:
        reader.close()


def main(args=None) -> int:
    """Console script `replay`."""
    return run_script("replay", __doc__.splitlines()[0], add_replay_arguments, run_replay, args)


if __name__ == "__main__":
    sys.exit(main())
