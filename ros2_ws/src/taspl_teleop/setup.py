from glob import glob

from setuptools import find_packages, setup

package_name = "taspl_teleop"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*")),
        ("share/" + package_name + "/launch", glob("launch/*.py")),
    ],
    include_package_data=True,
    zip_safe=False,
    maintainer="TaSPL-ROS maintainers",
    maintainer_email="maintainers@taspl-ros.org",
    description="Keyboard, joystick and simulated (oracle) teachers that publish task-space corrections.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "keyboard = taspl_teleop.nodes.keyboard:main",
            "joystick = taspl_teleop.nodes.joystick:main",
            "oracle = taspl_teleop.nodes.oracle:main",
        ],
    },
)
