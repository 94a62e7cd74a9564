"""Shared argparse helpers: option types that reject bad values with one clear line."""

from __future__ import annotations

import argparse
import math


def finite_float(text: str) -> float:
    """A finite float; NaN and infinities are refused naming the value."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not finite (NaN and infinity are not allowed)")
    return v


def positive_float(text: str) -> float:
    v = finite_float(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return v


def nonneg_float(text: str) -> float:
    v = finite_float(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return v


def positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive integer")
    return v


def seed(text: str) -> int:
    """A random seed: an integer >= 0 (numpy's SeedSequence takes no negative entropy)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return v


def default_first(choices, default: str) -> tuple:
    """A library's tuple of choices with the option's default moved to the front, as ``--help`` lists them."""
    return (default, *(c for c in choices if c != default))
