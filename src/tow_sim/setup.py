from setuptools import find_packages, setup

package_name = "tow_sim"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(include=[package_name, package_name + ".*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="tow-sil developers",
    maintainer_email="dev@tow-sil.invalid",
    description="Towed flight vehicle SIL plant, sensors, runner and CLI",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "tow-sil = tow_sim.cli:entry",
            "tow_tug_node = tow_sim.nodes.tug_node:main",
            "tow_plant_node = tow_sim.nodes.plant_node:main",
            "tow_sensors_node = tow_sim.nodes.sensors_node:main",
            "tow_recorder_node = tow_sim.nodes.recorder_node:main",
            "tow_bench_node = tow_sim.nodes.bench_node:main",
        ]
    },
)
