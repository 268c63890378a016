from setuptools import find_packages, setup

package_name = "cow_bag"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    package_data={package_name: ["data/*"]},
    install_requires=["setuptools", "numpy"],
    zip_safe=False,
    maintainer="cowsim developers",
    maintainer_email="cowsim@example.org",
    description="MCAP recorder, replay, info, topic tools, Foxglove bridge and component re-testing.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"console_scripts": ["recorder_node = cow_bag.recorder:main"],
                  "cowsim.commands": ["cow_bag = cow_bag.cli:COMMANDS"]},
)
