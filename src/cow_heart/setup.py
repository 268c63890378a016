from setuptools import find_packages, setup

package_name = "cow_heart"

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
    description="0D heart-pulmonary closed loop (Eq 3-4, Appendix A) and the heart node.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"console_scripts": ["heart_node = cow_heart.node:main"]},
)
