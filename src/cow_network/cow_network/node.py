"""Network node: the ROS 2 shell over :class:`cow_network.adapter.NetworkAdapter`
(docs/topics.md)."""
from cow_interfaces.node_base import node_main


def main(args=None):
    return node_main("network", args)


if __name__ == "__main__":
    raise SystemExit(main())
