from glob import glob

from setuptools import find_packages, setup

PACKAGE = "jump_planner"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        # The committed gait library and the TO settings that produced it, through the
        # package's `gaits` symlink to the repository's gaits/ (paths inside the package, so
        # that `colcon build --symlink-install` links them correctly): share/jump_planner/gaits.
        (
            "share/" + PACKAGE + "/gaits",
            sorted(glob("gaits/*.npz") + glob("gaits/*.yaml") + glob("gaits/README.md")),
        ),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="a1-jump developers",
    maintainer_email="dev@a1-jump.invalid",
    description="Periodic-jump trajectory optimization, gait library and gait-library node.",
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
            "gait_library_node = jump_planner.gait_library_node:main",
        ],
    },
)
