from setuptools import find_packages, setup

package_name = "chaski_sim"
urdf = [f"{package_name}/urdf/{name}" for name in ("wam7.urdf", "ball.urdf", "striped_ball.urdf")]

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["urdf/*.urdf"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        # for robot_state_publisher / RViz in a ROS 2 install: share/chaski_sim/urdf/wam7.urdf
        ("share/" + package_name + "/urdf", urdf),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Chaski team",
    maintainer_email="chaski@example.invalid",
    description="Chaski PyBullet simulator of two Barrett WAM-like arms and the shared ball workspace, behind the robot action",
    license="MIT",
    entry_points={
        # `ros2 run chaski_sim sim` in a ROS 2 install (scripts land in lib/chaski_sim, setup.cfg)
        "console_scripts": ["sim = chaski_sim.node:main"],
        # the same main as a verb of the `chaski` command (chaski_core.cli finds it here)
        "chaski.verbs": ["sim = chaski_sim.node:main"],
    },
)
