from setuptools import find_packages, setup

package_name = "sc_runtime"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", ["config/fastdds.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="slider-crank maintainers",
    maintainer_email="maintainers@slider-crank.example.org",
    description="The runtime of the slider-crank nodes: components, the executor that drives them, the lock-step "
                "protocol, the hot-message codec.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["container = sc_runtime.process:container_main"]},
)
