"""ament_python package rocker_bogie_sim (pip install . or colcon build)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "rocker_bogie_sim"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    # The fixed C of the engine and the terrain contact, read with importlib.resources.
    package_data={f"{PACKAGE}.physics": ["*.c"], f"{PACKAGE}.physics.spatial": ["*.c"],
                  f"{PACKAGE}.physics.bondgraph": ["c/*.c", "c/*.h"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.csv")),
        (f"share/{PACKAGE}/config/scenarios", glob("config/scenarios/*.yaml")),
        (f"share/{PACKAGE}/config/sweeps", glob("config/sweeps/*.yaml")),
        (f"share/{PACKAGE}/config/terrains", glob("config/terrains/*.csv")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/urdf", glob("urdf/*.urdf")),
        (f"share/{PACKAGE}/config/can", glob("config/can/*.dbc")),
        (f"share/{PACKAGE}/config/foxglove", glob("config/foxglove/*.json")),
        # ros2 run looks in <prefix>/lib/<package>/; pip ignores setup.cfg's
        # install_scripts, so the executables are installed there explicitly.
        (f"lib/{PACKAGE}", glob("scripts/lib/*")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="rocker_bogie_sim maintainers",
    maintainer_email="maintainers@rocker-bogie-sim.invalid",
    description="Planar rocker-bogie rover: kinematics, statics, bond-graph plant, ROS 2 node.",
    license="Apache-2.0",
    python_requires=">=3.11",
    entry_points={
        "console_scripts": [
            "rocker-bogie = rocker_bogie_sim.cli:main",
            "rocker-bogie-plant = rocker_bogie_sim.ros.plant_node:main",
            "rocker-bogie-controller = rocker_bogie_sim.ros.controller_node:main",
            "rocker-bogie-teleop = rocker_bogie_sim.ros.teleop_node:main",
            "rocker-bogie-recorder = rocker_bogie_sim.ros.recorder_node:main",
        ],
    },
)
