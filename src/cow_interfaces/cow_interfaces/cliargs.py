"""argparse types shared by the `cow` sub-commands: they turn bad values into one-line errors."""
from __future__ import annotations

import argparse


def domain_id(text):
    """ROS_DOMAIN_ID: an integer 0-232."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"domain must be an integer 0-232 (got {text!r})")
    if not 0 <= v <= 232:
        raise argparse.ArgumentTypeError(f"domain must be in 0-232 (got {v})")
    return v


def port(text):
    """A TCP port 1-65535."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"port must be an integer 1-65535 (got {text!r})")
    if not 1 <= v <= 65535:
        raise argparse.ArgumentTypeError(f"port must be in 1-65535 (got {v})")
    return v
