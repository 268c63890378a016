"""argparse types shared by the `cow` sub-commands: they turn bad values into one-line errors."""
from __future__ import annotations

import argparse


def _int_in(what, lo, hi):
    """An argparse type: an integer lo..hi, named ``what`` in the error."""
    def parse(text):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what} must be an integer {lo}-{hi} (got {text!r})")
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{what} must be in {lo}-{hi} (got {v})")
        return v
    parse.__name__ = what
    return parse


#: ROS_DOMAIN_ID: an integer 0-232
domain_id = _int_in("domain", 0, 232)
#: a TCP port 1-65535
port = _int_in("port", 1, 65535)
