from glob import glob

from setuptools import find_packages, setup

package_name = "taspl_core"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*")),
        ("share/" + package_name + "/launch", glob("launch/*.py")),
        ("share/" + package_name + "/foxglove", glob("foxglove/*.json")),
    ],
    include_package_data=True,
    zip_safe=False,
    maintainer="TaSPL-ROS maintainers",
    maintainer_email="maintainers@taspl-ros.org",
    description="TaSPL algorithm library (PyTorch, no ROS) and the learner, cartesian_controller, recorder, retrain and bench executables.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "dds_roundtrip = taspl_core.nodes.dds_roundtrip:main",
            "cartesian_controller = taspl_core.nodes.cartesian_controller:main",
            "recorder = taspl_core.nodes.recorder:main",
            "bag_info = taspl_core.nodes.bag_info:main",
            "bringup = taspl_core.nodes.bringup:main",
            "learner = taspl_core.nodes.learner:main",
            "retrain = taspl_core.nodes.retrain:main",
            "demo = taspl_core.nodes.demo:main",
            "bench = taspl_core.bench.cli:main",
            "viewer_bridge = taspl_core.nodes.viewer_bridge:main",
        ],
    },
)
