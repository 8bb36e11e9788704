from glob import glob

from setuptools import find_packages, setup

PACKAGE = "a1_robot"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        # The repository's config/ through the package's `config` symlink (paths inside the
        # package, so that `colcon build --symlink-install` links them correctly): node
        # parameter files, robot facts and courses, found by a1_robot.config_paths.
        ("share/" + PACKAGE + "/config", sorted(glob("config/*.yaml"))),
        ("share/" + PACKAGE + "/config/courses", sorted(glob("config/courses/*.yaml"))),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="a1-jump developers",
    maintainer_email="dev@a1-jump.invalid",
    description="Shared A1 robot model, joint orders, courses, wire codec and message layouts.",
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
        ],
    },
)
