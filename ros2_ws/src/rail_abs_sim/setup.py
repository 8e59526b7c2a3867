from glob import glob

from setuptools import find_packages, setup

PACKAGE = "rail_abs_sim"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/scenarios", glob("scenarios/*.yaml")),
        (f"share/{PACKAGE}/config", glob("config/*.xml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="rail-abs developers",
    maintainer_email="dev@rail-abs.example.org",
    description="Wheelset braking plant, driver, recorder, player and runner for rail-abs.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "plant = rail_abs_sim.nodes.plant:main",
            "driver = rail_abs_sim.nodes.driver:main",
            "recorder = rail_abs_sim.nodes.recorder:main",
            "player = rail_abs_sim.nodes.player:main",
            "run_scenario = rail_abs_sim.runner:main",
            "replay_bag = rail_abs_sim.runner:replay_main",
            "report = rail_abs_sim.analysis.cli:report_main",
            "compare = rail_abs_sim.analysis.cli:compare_main",
        ],
    },
)
