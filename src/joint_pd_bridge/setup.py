from setuptools import find_packages, setup

PACKAGE = "joint_pd_bridge"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="a1-jump developers",
    maintainer_email="dev@a1-jump.invalid",
    description="1 kHz joint PD + feed-forward and swing-foot Cartesian PD over A1 UDP.",
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
            "pd_node = joint_pd_bridge.pd_node:main",
        ],
    },
)
