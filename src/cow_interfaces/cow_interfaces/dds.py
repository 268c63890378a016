"""The DDS environment of every cowsim process: domain, discovery range, participant profile.

One function builds it, for the processes a run launches and for the tools (monitor, bag play,
retest) that join a run's domain, so they all discover each other the same way."""
from __future__ import annotations

import os

PROFILE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data",
                       "fastdds_profile.xml")
PROFILE_VARS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
DDS_VARS = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", *PROFILE_VARS)


def ros_env(domain_id: int, discovery: str = "localhost", base=None) -> dict:
    """Environment for a process on ``domain_id``.

    discovery "localhost": no packet leaves the machine (ROS_STATIC_PEERS dropped); "subnet":
    multicast discovery on the LAN plus any ROS_STATIC_PEERS of ``base``. The cowsim Fast DDS
    profile (faster discovery announcements) is used unless ``base`` names its own profile."""
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(int(domain_id))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST" if discovery == "localhost" else "SUBNET"
    if discovery == "localhost":
        env.pop("ROS_STATIC_PEERS", None)
    own = next((env[v] for v in PROFILE_VARS if env.get(v)), None)
    for v in PROFILE_VARS:
        env[v] = own or PROFILE
    env.setdefault("RCUTILS_LOGGING_USE_STDOUT", "0")
    env["PYTHONUNBUFFERED"] = "1"
    return env


def join(domain_id: int, discovery: str = "localhost") -> None:
    """Put this process on ``domain_id`` (call before ``rclpy.init``)."""
    env = ros_env(domain_id, discovery)
    os.environ.update({k: env[k] for k in DDS_VARS})
    if discovery == "localhost":
        os.environ.pop("ROS_STATIC_PEERS", None)
