from setuptools import find_packages, setup

package_name = "cow_studies"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy", "pandas", "matplotlib"],
    zip_safe=False,
    maintainer="cowsim developers",
    maintainer_email="cowsim@example.org",
    description="Studies built on the cowsim Python API: stenosis sweeps, autoregulation curves, "
                "the paper's reproduction, benchmarks.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"cowsim.commands": ["cow_studies = cow_studies.cli:COMMANDS"]},
)
