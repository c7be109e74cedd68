"""ament_python packaging of the homotopy_guidance ROS 2 node."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "homotopy_guidance"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    data_files=[
        # Marker that registers the package in the ament resource index.
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        # Closed-loop scenarios (also package data: the sim loads them next to its module).
        (f"share/{PACKAGE}/scenarios", glob(f"{PACKAGE}/scenarios/*.yaml")),
    ],
    package_data={PACKAGE: ["scenarios/*.yaml"]},
    install_requires=["setuptools"],
    # Not needed by the node: the envelope tool's Dask cluster and the simulator's JSBSim model
    # (ros2_ws/requirements.txt installs both into the workspace, pinned by the lock).
    extras_require={"envelope": ["dask[distributed]"], "jsbsim": ["jsbsim"]},
    zip_safe=True,
    maintainer="Homotopy guidance team",
    maintainer_email="guidance-team@example.com",
    description="ROS 2 emergency-approach guidance node (homotopy path planning, bank commands).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "homotopy_guidance_node = homotopy_guidance.node:main",
            "homotopy_guidance_demo = homotopy_guidance.demo:main",
            "homotopy_guidance_replay = homotopy_guidance.replay:main",
            "homotopy_guidance_sim = homotopy_guidance.sim:main",
            "homotopy_guidance_envelope = homotopy_guidance.envelope:main",
        ],
    },
)
