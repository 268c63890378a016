from setuptools import find_packages, setup

package_name = "cow_coordinator"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    package_data={package_name: ["data/*"]},
    install_requires=["setuptools", "numpy", "pandas"],
    zip_safe=False,
    maintainer="cowsim developers",
    maintainer_email="cowsim@example.org",
    description="The run: the Fig. 2 state machine over a transport, coordinator node, launcher,"
                " outputs and the cow command line.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"console_scripts": ["cow = cow_coordinator.cli:main",
                                      "coordinator = cow_coordinator.cli:coordinator_main"]},
)
