from setuptools import find_packages, setup

package_name = "chaski_ros"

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
    maintainer="Chaski team",
    maintainer_email="chaski@example.invalid",
    description="Chaski over ROS 2: one managed dispatcher node per agent, robots behind an action, chaski launch",
    license="MIT",
    entry_points={
        # `ros2 run chaski_ros agent` in a ROS 2 install (scripts land in lib/chaski_ros, setup.cfg)
        "console_scripts": [
            "agent = chaski_ros.agent:main",
            "robot = chaski_ros.robot:main",
            "launch = chaski_ros.launch:main",
            "monitor = chaski_ros.monitor:main",
            "clock = chaski_ros.clock:main",
        ],
        # the same mains as verbs of the `chaski` command (chaski_core.cli finds them here)
        "chaski.verbs": [
            "agent = chaski_ros.agent:main",
            "robot = chaski_ros.robot:main",
            "launch = chaski_ros.launch:main",
            "monitor = chaski_ros.monitor:main",
            "clock = chaski_ros.clock:main",
        ],
    },
)
