from glob import glob

from setuptools import find_packages, setup

package_name = "sc_controller"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="slider-crank maintainers",
    maintainer_email="maintainers@slider-crank.example.org",
    description="FOC current loop and robust / adaptive computed-torque position controller.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "foc_node = sc_controller.foc_node:main",
            "position_controller_node = sc_controller.position_controller_node:main",
        ],
        "sc_runtime.components": [
            "foc_node = sc_controller.foc_node:FocNode",
            "position_controller_node = sc_controller.position_controller_node:PositionControllerNode",
        ],
    },
)
