from setuptools import find_packages, setup

package_name = "cowsim"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="cowsim developers",
    maintainer_email="cowsim@example.org",
    description="The cowsim Python API: load_scenario, simulate -> Result, sweep, "
                "autoregulation_curve.",
    license="Apache-2.0",
    tests_require=["pytest"],
)
