"""Keyboard teleop in the terminal: geometry_msgs/Twist on /cmd_vel at 10 Hz, as teleop_twist_keyboard does.

    npc-ga teleop [--speed-min 0.4] [--speed-max 1.2] [--turn-max 0.6] [--step 0.1]

Keys: up or w faster, down or s slower, left or a turn left, right or d turn
right, space stop turning at the slowest speed, q or Ctrl-C quit. The command is
linear.x (m/s) and angular.z (rad/s, + to the left), held within the ranges given
(those a walking controller is trained on) and sent at 10 Hz whether or not a key
is pressed, so that a receiver can tell a live teleop from a dead one.
teleop_twist_keyboard, which this follows, is not on PyPI.
"""

from __future__ import annotations

import argparse
import os
import select
import sys
import termios
import tty
from dataclasses import dataclass

from geometry_msgs.msg import Twist
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from npc_ga.nodes.lifecycle import run_node, run_script

TOPIC_CMD_VEL = "/cmd_vel"
RATE_HZ = 10.0
QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
# escape sequences of the arrow keys (xterm and the Linux console)
ARROWS = {b"\x1b[A": "up", b"\x1b[B": "down", b"\x1b[C": "right", b"\x1b[D": "left"}
LETTERS = {b"w": "up", b"s": "down", b"a": "left", b"d": "right", b" ": "stop", b"q": "quit", b"\x03": "quit"}


@dataclass
class Command:
    """The speed and turn the keys have set, held within their ranges."""

    speed_min: float
    speed_max: float
    turn_max: float
    step: float
    speed: float = 0.0
    turn: float = 0.0

    def __post_init__(self):
        self.speed = self.speed_min

    def press(self, key: str) -> None:
        """Apply one key: 'up', 'down', 'left', 'right' or 'stop'."""
        if key == "up":
            self.speed += self.step
        elif key == "down":
            self.speed -= self.step
        elif key == "left":
            self.turn += self.step
        elif key == "right":
            self.turn -= self.step
        elif key == "stop":
            self.speed, self.turn = self.speed_min, 0.0
        self.speed = round(min(self.speed_max, max(self.speed_min, self.speed)), 6)
        self.turn = round(min(self.turn_max, max(-self.turn_max, self.turn)), 6)


def keys(data: bytes) -> list[str]:
    """Return the keys in a chunk of terminal input, in order (unknown bytes are skipped)."""
    out, i = [], 0
    while i < len(data):
        seq = data[i : i + 3]
        if seq in ARROWS:
            out.append(ARROWS[seq])
            i += 3
            continue
        key = LETTERS.get(data[i : i + 1].lower())
        if key is not None:
            out.append(key)
        i += 1
    return out


class TeleopNode(Node):
    """Read keys from file descriptor `fd` (a terminal in raw mode) and publish the command at 10 Hz."""

    def __init__(self, command: Command, fd: int, *, context=None, echo=None):
        super().__init__("npc_ga_teleop", context=context)
        self.command, self.fd, self.echo = command, fd, echo
        self.pub = self.create_publisher(Twist, TOPIC_CMD_VEL, QOS)
        self.finished = None
        from rclpy.task import Future

        self.finished = Future()
        self.create_timer(1.0 / RATE_HZ, self._tick)

    def _tick(self) -> None:
        while select.select([self.fd], [], [], 0.0)[0]:
            data = os.read(self.fd, 64)
            if not data:  # end of input: stop as on q
                self._quit()
                return
            for key in keys(data):
                if key == "quit":
                    self._quit()
                    return
                self.command.press(key)
            if self.echo is not None:
                self.echo(self.command)
        msg = Twist()
        msg.linear.x = float(self.command.speed)
        msg.angular.z = float(self.command.turn)
        self.pub.publish(msg)

    def _quit(self) -> None:
        if not self.finished.done():
            self.finished.set_result(True)


def add_teleop_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the teleop options to `parser`."""
    parser.add_argument("--speed-min", type=float, default=0.4, help="m/s, the slowest speed (space stops here)")
    parser.add_argument("--speed-max", type=float, default=1.2, help="m/s")
    parser.add_argument("--turn-max", type=float, default=0.6, help="rad/s, either way")
    parser.add_argument("--step", type=float, default=0.1, help="change per key press")
    return parser


def run_teleop(args, context=None, prog: str = "teleop") -> int:
    """Run the teleop on this terminal until q; return an exit code."""
    if not (args.speed_min <= args.speed_max and args.turn_max >= 0 and args.step > 0):
        print(f"{prog}: need --speed-min <= --speed-max, --turn-max >= 0 and --step > 0", file=sys.stderr)
        return 2
    command = Command(args.speed_min, args.speed_max, args.turn_max, args.step)
    fd = sys.stdin.fileno()
    terminal = os.isatty(fd)
    saved = termios.tcgetattr(fd) if terminal else None

    def echo(c: Command) -> None:
        sys.stderr.write(f"\r{prog}: speed {c.speed:.2f} m/s, turn {c.turn:+.2f} rad/s   ")
        sys.stderr.flush()

    print(
        f"{prog}: publishing {TOPIC_CMD_VEL} at {RATE_HZ:g} Hz; arrows or WASD, space to stop turning "
        f"at {args.speed_min:g} m/s, q to quit",
        file=sys.stderr,
    )
    try:
        if terminal:
            tty.setcbreak(fd)
        return run_node(lambda ctx: TeleopNode(command, fd, context=ctx, echo=echo), prog, context=context)
    finally:
        if saved is not None:
            termios.tcsetattr(fd, termios.TCSADRAIN, saved)
        sys.stderr.write("\n")


def main(args=None) -> int:
    """Console script `teleop` (`ros2 run npc_ga teleop`)."""
    return run_script("teleop", __doc__.splitlines()[0], add_teleop_arguments, run_teleop, args)


if __name__ == "__main__":
    sys.exit(main())
