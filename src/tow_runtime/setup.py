from setuptools import setup

package_name = "tow_runtime"

setup(
    name=package_name,
    version="0.1.0",
    packages=[package_name],
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="tow-sil developers",
    maintainer_email="dev@tow-sil.invalid",
    description="tow-sil node runtime: node base class, executor, launcher protocol, timing, "
                "config engine and the data types the cores share",
    license="Apache-2.0",
    entry_points={"console_scripts": []},
)
