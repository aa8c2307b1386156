from setuptools import find_packages, setup

package_name = "chaski_core"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["numpy", "PyYAML", "tqdm"],
    zip_safe=True,
    maintainer="Chaski team",
    maintainer_email="chaski@example.invalid",
    description="Chaski core algorithms: plan model, STN engine, ICA-MAP, component-STN baseline, dispatcher",
    license="MIT",
    entry_points={"console_scripts": ["chaski = chaski_core.cli:main"]},
)
