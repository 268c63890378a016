"""CAM node: the ROS 2 shell over :class:`cow_cam.adapter.CamAdapter` (docs/topics.md)."""
from cow_interfaces.node_base import node_main


def main(args=None):
    return node_main("cam", args)


if __name__ == "__main__":
    raise SystemExit(main())
