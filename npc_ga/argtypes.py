"""Argument types of the command line: each refuses a bad value with a message that names it."""

from __future__ import annotations

import argparse


def positive_int(text: str) -> int:
    """Parse a positive integer for argparse, refusing anything else by name."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: value must be a positive integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: value must be a positive integer")
    return value


def positive_float(text: str) -> float:
    """Parse a number > 0 for argparse, refusing anything else by value."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text!r}: value must be a number > 0")
    return value


def domain_id(text: str) -> int:
    """Parse a ROS domain id (0..232)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: domain id must be an integer in [0, 232]") from None
    if not 0 <= value <= 232:
        raise argparse.ArgumentTypeError(f"{text!r}: domain id must be an integer in [0, 232]")
    return value
