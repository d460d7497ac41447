from setuptools import find_packages, setup

package_name = "sc_model"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,  # numba caches its compiled kernels beside the sources
    maintainer="slider-crank maintainers",
    maintainer_email="maintainers@slider-crank.example.org",
    description="Pure model of the slider-crank drive: PMSM, inverter, mechanism, RK4, protection (no ROS).",
    license="Apache-2.0",
)
