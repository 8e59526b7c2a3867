import os
import sys
from glob import glob

from setuptools import find_packages, setup

try:
    from mypyc.build import mypycify
except ImportError:  # e.g. a ROS install without mypy: the model stays pure Python
    mypycify = None

PACKAGE = "rail_abs_sim"
# The model's Python around its numba kernel (the package model/kernel/, which stays Python for
# numba), compiled with mypyc from these same sources: the results are the same to the bit
# (tests/model/test_compiled.py). The .py files are installed alongside; RAIL_ABS_PURE_PYTHON=1
# builds without compiling.
COMPILED = [
    "adhesion",
    "brake",
    "contact",
    "contamination",
    "dynamics",
    "lateral",
    "oracle",
    "outputs",
    "sensors",
    "toothed",
    "track",
    "vehicle",
]


BUILDING = any(
    cmd in sys.argv for cmd in ("build", "build_ext", "install", "bdist_wheel", "develop")
)


def build_base() -> str:
    """setup.py's --build-base (colcon gives one under ros2_ws/build), else ./build."""
    for i, arg in enumerate(sys.argv):
        if arg == "--build-base" and i + 1 < len(sys.argv):
            return sys.argv[i + 1]
        if arg.startswith("--build-base="):
            return arg.split("=", 1)[1]
    return "build"


def compiled_model() -> list:
    if not BUILDING:  # colcon's metadata probe, egg_info: no compiler run, nothing on stdout
        return []
    if os.environ.get("RAIL_ABS_PURE_PYTHON") == "1":
        print("rail_abs_sim: RAIL_ABS_PURE_PYTHON=1, the model stays pure Python", file=sys.stderr)
        return []
    if mypycify is None:
        print(
            "rail_abs_sim: WARNING: mypyc (pip install mypy) not found; the model stays pure "
            "Python: the same results, several times slower",
            file=sys.stderr,
        )
        return []
    base = os.path.abspath(build_base())
    os.environ.setdefault("MYPY_CACHE_DIR", os.path.join(base, "mypy_cache"))
    return mypycify(
        ["--config-file", "setup.cfg"] + [f"{PACKAGE}/model/{name}.py" for name in COMPILED],
        target_dir=os.path.join(base, "mypyc"),
        group_name=f"{PACKAGE}_model",
    )


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/scenarios", glob("scenarios/*.yaml")),
        (f"share/{PACKAGE}/programmes", glob("programmes/*.yaml")),
        (f"share/{PACKAGE}/config", glob("config/*.xml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    ext_modules=compiled_model(),
    install_requires=["setuptools"],
    tests_require=["pytest"],  # colcon test runs test/ with pytest
    zip_safe=False,
    maintainer="rail-abs developers",
    maintainer_email="dev@rail-abs.example.org",
    description="Wheelset braking plant, driver, recorder, player and runner for rail-abs.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "plant = rail_abs_sim.entry:plant",
            "driver = rail_abs_sim.entry:driver",
            "recorder = rail_abs_sim.entry:recorder",
            "player = rail_abs_sim.entry:player",
            "live_view = rail_abs_sim.entry:live_view",
            "run_scenario = rail_abs_sim.runner:console_main",
            "replay_bag = rail_abs_sim.replay:replay_main",
            "report = rail_abs_sim.analysis.cli:report_main",
            "compare = rail_abs_sim.analysis.cli:compare_main",
            "reindex = rail_abs_sim.bag.reindex:main",
            "sweep = rail_abs_sim.entry:sweep",
            "wsp_test = rail_abs_sim.entry:wsp_test",
        ],
    },
)
