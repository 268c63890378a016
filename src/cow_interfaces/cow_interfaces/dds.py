"""The DDS environment of every cowsim process: domain, discovery range, participant profile.

One function builds it, for the processes a run launches and for the tools (monitor, bag play,
retest) that join a run's domain, so they all discover each other the same way."""
from __future__ import annotations

import os

_DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")
#: the participant profile per discovery range: loopback UDP only, or UDP on every interface;
#: neither uses Fast DDS's shared-memory transport (why: the comment in fastdds_profile.xml)
PROFILES = {"localhost": os.path.join(_DATA, "fastdds_profile.xml"),
            "subnet": os.path.join(_DATA, "fastdds_profile_subnet.xml")}
PROFILE_VARS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
DDS_VARS = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", *PROFILE_VARS)


def ros_env(domain_id: int, discovery: str = "localhost", base=None) -> dict:
    """Environment for a process on ``domain_id``.

    discovery "localhost": no packet leaves the machine (ROS_STATIC_PEERS dropped); "subnet":
    multicast discovery on the LAN plus any ROS_STATIC_PEERS of ``base``. The cowsim Fast DDS
    profile of the range (:data:`PROFILES`: faster discovery announcements, UDP only) is used
    unless ``base`` names its own profile; on localhost, cowsim's profile confines the
    participant to the loopback itself, so the range is left to it (``SYSTEM_DEFAULT``: rmw's
    ``LOCALHOST`` would add the shared-memory transport), and a user's own profile gets rmw's
    ``LOCALHOST``."""
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(int(domain_id))
    ours = set(PROFILES.values())             # (``base`` may be a cowsim process's environment)
    own = next((env[v] for v in PROFILE_VARS if env.get(v) and env[v] not in ours), None)
    for v in PROFILE_VARS:
        env[v] = own or PROFILES[discovery]
    if discovery == "localhost":
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST" if own else "SYSTEM_DEFAULT"
        env.pop("ROS_STATIC_PEERS", None)
    else:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
    env.setdefault("RCUTILS_LOGGING_USE_STDOUT", "0")
    env["PYTHONUNBUFFERED"] = "1"
    return env


def join(domain_id: int, discovery: str = "localhost") -> None:
    """Put this process on ``domain_id`` (call before ``rclpy.init``)."""
    env = ros_env(domain_id, discovery)
    os.environ.update({k: env[k] for k in DDS_VARS})
    if discovery == "localhost":
        os.environ.pop("ROS_STATIC_PEERS", None)
