from setuptools import find_packages, setup

package_name = "cow_network"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    package_data={package_name: ["data/*", "data/boileau2015/*", "data/boileau2015/*/*",
                                 "data/alastruey2007/*", "data/alastruey2007/*/*"]},
    include_package_data=True,
    install_requires=["setuptools", "numpy", "scipy", "pyyaml", "numba"],
    zip_safe=False,
    maintainer="cowsim developers",
    maintainer_email="cowsim@example.org",
    description="cowsim cerebral network model and network node",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"console_scripts": ["network_node = cow_network.node:main"]},
)
