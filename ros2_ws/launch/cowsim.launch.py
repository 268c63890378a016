"""A cowsim run with `ros2 launch` (for a full ROS 2 install; docs/tools.md, "ROS 2 install"):
every model node as its own `ros2 run` executable, then the coordinator (which also records
the run to run.mcap) on the same domain.

    ros2 launch ros2_ws/launch/cowsim.launch.py scenario:=baseline out:=runs/baseline domain:=17

The nodes take no ROS parameters of their own: the coordinator configures each one with its
part of the scenario (its configure command), so the scenario file is the only input. The DDS
settings are those of `cow run` (cow_interfaces.dds: discovery on localhost, cowsim's Fast DDS
profile). `node_actions` describes the processes as plain data, so it is testable without the
launch packages (tests/test_structure.py)."""
from cow_interfaces.dds import DDS_VARS, ros_env
from cow_interfaces.registry import MODEL_NODES, spec


def node_actions(scenario, out, domain, discovery="localhost"):
    """The run's processes: per model node its package and executable, then the
    coordinator with the scenario and the output directory; each with its environment."""
    env = ros_env(int(domain), discovery, base={})
    env = {k: env[k] for k in DDS_VARS}
    nodes = [{"package": f"cow_{n}", "executable": f"{n}_node", "name": spec(n).ros_name,
              "arguments": [], "env": env} for n in MODEL_NODES]
    nodes.append({"package": "cow_coordinator", "executable": "coordinator",
                  "name": "cow_coordinator", "arguments": [scenario, "--out", out],
                  "env": env})
    return nodes


def generate_launch_description():
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    def launch(context):
        cfg = {k: LaunchConfiguration(k).perform(context) for k in ("scenario", "out",
                                                                     "domain")}
        return [Node(package=n["package"], executable=n["executable"], name=n["name"],
                     arguments=n["arguments"], additional_env=n["env"], output="screen")
                for n in node_actions(cfg["scenario"], cfg["out"], cfg["domain"])]

    return LaunchDescription([
        DeclareLaunchArgument("scenario", default_value="baseline",
                              description="scenario name or YAML path"),
        DeclareLaunchArgument("out", default_value="runs/launch",
                              description="output directory of the run"),
        DeclareLaunchArgument("domain", default_value="0", description="ROS_DOMAIN_ID"),
        OpaqueFunction(function=launch)])
