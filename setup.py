"""ament_python package npc_ga (colcon builds it; pip installs it into the venv)."""

from glob import glob

from setuptools import Extension, find_packages, setup

PACKAGE = "npc_ga"

# The controller's per-step kernels. -ffp-contract=off: no fused multiply-add, so
# that they compute the IEEE double operations their Python forms would, bit for bit.
KERNEL_FLAGS = ["-O2", "-ffp-contract=off", "-fno-fast-math"]
KERNELS = [
    Extension(
        f"{PACKAGE}.sim.controller.{n}",
        [f"{PACKAGE}/sim/controller/{n}.c"],
        depends=[f"{PACKAGE}/sim/controller/{h}" for h in ("_buffers.h", "_act_args.h", "_pelvis.h")],
        extra_compile_args=KERNEL_FLAGS,
    )
    for n in ("_servo", "_simbicon", "_episode", "_mlp")
] + [
    # The base chromosome's level counts: integers, the same whatever the flags.
    Extension(
        f"{PACKAGE}.ga.operators._levels",
        [f"{PACKAGE}/ga/operators/_levels.c"],
        depends=[f"{PACKAGE}/ga/_arrays.h"],
        extra_compile_args=["-O2"],
    ),
    # The genome hash's word sums: integers modulo 2^64, the same whatever the flags.
    Extension(
        f"{PACKAGE}.ga._hash",
        [f"{PACKAGE}/ga/_hash.c"],
        depends=[f"{PACKAGE}/ga/_arrays.h"],
        extra_compile_args=["-O2"],
    ),
    # The coordinator's reader of answers: bytes in, the same numbers out.
    Extension(f"{PACKAGE}.nodes._evaluations", [f"{PACKAGE}/nodes/_evaluations.c"], extra_compile_args=["-O2"]),
]

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=["npc_ga", "npc_ga.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.py")),
    ],
    ext_modules=KERNELS,
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="npc_ga developers",
    maintainer_email="dev@npc-ga.invalid",
    description="Evolve walking for a DART-simulated biped NPC with a GA, distributed over ROS 2.",
    license="Apache-2.0",
    python_requires=">=3.11",
    entry_points={
        "console_scripts": [
            "coordinator = npc_ga.nodes.coordinator:main",
            "worker = npc_ga.nodes.worker:main",
            "replay = npc_ga.nodes.replay:main",
            "play = npc_ga.nodes.play:main",
            "teleop = npc_ga.nodes.teleop:main",
            "npc-ga = npc_ga.cli:main",
        ],
    },
)
