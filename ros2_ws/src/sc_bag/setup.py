from setuptools import find_packages, setup

package_name = "sc_bag"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", ["config/foxglove_layout.json"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="slider-crank maintainers",
    maintainer_email="maintainers@slider-crank.example.org",
    description="Recording of slider-crank runs to rosbag2-layout MCAP bags, replay and analysis.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "recorder = sc_bag.recorder:main",
            "play = sc_bag.play:main",
            "analyze = sc_bag.analyze:main",
            "sc_bag = sc_bag.cli:main",
        ],
        "sc_runtime.components": ["recorder = sc_bag.recorder:Recorder"],
    },
)
