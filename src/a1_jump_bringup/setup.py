from glob import glob

from setuptools import find_packages, setup

PACKAGE = "a1_jump_bringup"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/launch", sorted(glob("launch/*.launch.py"))),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="a1-jump developers",
    maintainer_email="dev@a1-jump.invalid",
    description=(
        "Node graphs, launch files, venv runner, the lockstep harness and the a1-jump command "
        "(run, eval, lifecycle)."
    ),
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
            "a1-jump = a1_jump_bringup.cli:main",
        ],
    },
)
