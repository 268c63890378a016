from setuptools import find_packages, setup

package_name = "cow_cam"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy"],
    zip_safe=False,
    maintainer="cowsim developers",
    maintainer_email="cowsim@example.org",
    description="cowsim cerebral autoregulation model and CAM node",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"console_scripts": ["cam_node = cow_cam.node:main"]},
)
