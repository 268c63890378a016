"""The DDS environment every cowsim process gets (cow_interfaces.dds)."""
import os

from cow_interfaces import dds

USER_PROFILE = "/etc/my_fastdds.xml"


def _profile(env):
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == env["FASTDDS_DEFAULT_PROFILES_FILE"]
    return env["FASTRTPS_DEFAULT_PROFILES_FILE"]


def test_localhost_uses_the_loopback_profile_and_leaves_the_transports_to_it():
    env = dds.ros_env(17, "localhost", base={"ROS_STATIC_PEERS": "10.0.0.2"})
    assert env["ROS_DOMAIN_ID"] == "17"
    # rmw's LOCALHOST range would add the shared-memory transport to the profile's
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    assert _profile(env) == dds.PROFILES["localhost"]
    assert "ROS_STATIC_PEERS" not in env
    with open(dds.PROFILES["localhost"]) as f:
        text = f.read()
    assert "<useBuiltinTransports>false</useBuiltinTransports>" in text
    assert "<address>127.0.0.1</address></interfaceWhiteList>" in text


def test_subnet_uses_rmw_discovery_and_udp_on_every_interface():
    env = dds.ros_env(3, "subnet", base={"ROS_STATIC_PEERS": "10.0.0.2"})
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    assert env["ROS_STATIC_PEERS"] == "10.0.0.2"
    assert _profile(env) == dds.PROFILES["subnet"]
    with open(dds.PROFILES["subnet"]) as f:
        assert "<builtinTransports>UDPv4</builtinTransports>" in f.read()


def test_a_users_own_profile_is_kept_with_rmws_localhost_range():
    env = dds.ros_env(5, "localhost", base={"FASTDDS_DEFAULT_PROFILES_FILE": USER_PROFILE})
    assert _profile(env) == USER_PROFILE
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"


def test_a_cowsim_processs_environment_is_not_taken_for_a_users_profile():
    # a tool started from a run's environment (or a subnet run started from a localhost one)
    # gets the profile of its own range
    local = dds.ros_env(5, "localhost", base={})
    env = dds.ros_env(6, "subnet", base=local)
    assert _profile(env) == dds.PROFILES["subnet"]
    assert dds.ros_env(7, "localhost", base=env)["ROS_AUTOMATIC_DISCOVERY_RANGE"] == \
        "SYSTEM_DEFAULT"


def test_both_profiles_are_shipped_files():
    for path in dds.PROFILES.values():
        assert os.path.isfile(path), path
