from glob import glob

from setuptools import find_packages, setup

package_name = "sc_system"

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
    description="The whole slider-crank drive: the composed executable and the single-process reference loop.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["composed = sc_system.composed:main",
                                      "reference_loop = sc_system.reference_loop:main"]},
)
