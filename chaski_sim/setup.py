from setuptools import find_packages, setup

package_name = "chaski_sim"

setup(
    name=package_name,
    version="0.0.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Chaski team",
    maintainer_email="chaski@example.invalid",
    description="Chaski PyBullet simulator of two Barrett WAM arms and the shared ball workspace (not built yet)",
    license="MIT",
    entry_points={"console_scripts": []},
)
