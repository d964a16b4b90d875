from glob import glob

from setuptools import find_packages, setup

package_name = "taspl_sim"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={"taspl_sim": ["data/*.csv"]},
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
    description="MuJoCo models of the KUKA iiwa 7 R800 with the car-balancing and object-pulling tasks and their variants; sim and tracker nodes.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "sim = taspl_sim.nodes.sim:main",
            "tracker = taspl_sim.nodes.tracker:main",
        ],
        # The tasks, for taspl_core's learner and controller (see taspl_core/robot/task_registry.py).
        "taspl_core.tasks": [
            "car_balance = taspl_sim.tasks.car_balance:CarBalanceTask",
            "object_pulling = taspl_sim.tasks.object_pulling:ObjectPullingTask",
        ],
        # The same tasks as Gymnasium envs for taspl_core's bench (see taspl_core/envs/gym_tasks.py).
        "taspl_core.bench_tasks": [
            "taspl/CarBalance-v0 = taspl_sim.tasks.bench_tasks:car_balance_task",
            "taspl/ObjectPulling-v0 = taspl_sim.tasks.bench_tasks:object_pulling_task",
        ],
    },
)
