from setuptools import find_packages, setup

package_name = "sc_launch"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="slider-crank maintainers",
    maintainer_email="maintainers@slider-crank.example.org",
    description="The launcher of one slider-crank run: deployment, parameters, processes, lifecycle, goals, result.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["run_system = sc_launch.cli:main"]},
)
