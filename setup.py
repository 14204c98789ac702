"""ament_python package flame_sim: the engine, its ROS 2 node, adapters and launch files."""
from glob import glob

from setuptools import find_packages, setup

package_name = "flame_sim"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(include=["flame_sim", "flame_sim.*", "msg_adapters",
                                    "msg_adapters.*", "launch_scripts", "launch_scripts.*"]),
    package_data={"flame_sim": ["scenes/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/launch", glob("launch_scripts/*.launch.py")),
        ("share/" + package_name + "/config", glob("flame_sim/scenes/*.yaml")),
    ],
    install_requires=["setuptools", "numpy", "numba", "PyYAML"],
    zip_safe=False,
    maintainer="flame_sim developers",
    maintainer_email="dev@flame-sim.local",
    description="Real-time SPH flame simulation (Mabuchi, Fujishiro, Ohno 2011) for ROS 2",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "flame-sim = flame_sim.cli:main",
            "flame_sim_node = flame_sim.ros.command:main",
            "plate_driver = launch_scripts.plate_driver:main",
            "wind_gust = launch_scripts.wind_gust:main",
            "flame-sim-launch = launch_scripts.launcher:main",
        ],
    },
)
