"""Inversion node: the ROS 2 shell over :class:`cow_inversion.adapter.InversionAdapter`
(docs/topics.md)."""
from cow_interfaces.node_base import node_main


def main(args=None):
    return node_main("inversion", args)


if __name__ == "__main__":
    raise SystemExit(main())
