"""The `npc-ga render`, `export-motion`, `gait` and `select` subcommands (argparse and wiring); no ROS here."""

from __future__ import annotations

import argparse
import sys

from npc_ga.argtypes import positive_float


def _source_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("source", help="bag, genome file (.json, npc-ga export) or trajectory (.npz)")
    p.add_argument("--best", action="store_true", help="the best individual (of --generation, or the run)")
    p.add_argument("--generation", type=int, help="generation of the individual (bag only)")
    p.add_argument("--individual", type=int, help="index of the individual in --generation (bag only)")


def _load(args):
    """Re-simulate the chosen individual (or read the .npz); print the reproduction check."""
    from npc_ga.watch.resimulate import load_trajectory

    traj, replay = load_trajectory(args.source, args.generation, args.individual, args.best)
    if replay is not None:
        print(f"{replay.individual.source}: {replay.check.describe()}")
    return traj, replay


def cmd_render(args) -> int:
    """Render an individual's walk headless: GIF or MP4, and/or a PNG strip of key frames."""
    from npc_ga.watch.render import Camera, write_animation, write_strip

    if not args.output and not args.strip:
        print("npc-ga render: give -o FILE.gif|FILE.mp4 and/or --strip FILE.png", file=sys.stderr)
        return 2
    traj, replay = _load(args)
    if args.output:
        cam = Camera(width=args.width, height=args.height)
        n = write_animation(traj, args.output, cam, fps=args.fps, time_scale=args.time_scale)
        print(f"animation: {args.output} ({n} frames, {args.width}x{args.height})")
    if args.strip:
        title = None
        if replay is not None:
            r = replay.result
            title = (
                f"run {replay.individual.run_id}, generation {replay.individual.generation}, "
                f"individual {replay.individual.individual}: fitness {r.fitness:.2f}, "
                f"{r.distance:.2f} m in {r.steps} steps, {r.end_reason.value}"
            )
        idx = write_strip(
            traj, args.strip, Camera(width=args.strip_width, height=args.strip_height), count=args.frames, title=title
        )
        print(f"key frames: {args.strip} (frames {idx})")
    return 0


def cmd_export_motion(args) -> int:
    """Write an individual's motion as a BVH file."""
    from npc_ga.watch.bvh import write_bvh

    traj, _ = _load(args)
    cycle = None
    if args.cycle:
        from npc_ga.watch.cycle import walk_cycle

        cycle = walk_cycle(traj)
        traj = cycle.trajectory
    info = write_bvh(traj, args.output, scale=args.scale, up=args.up)
    print(
        f"motion: {args.output} ({info['joints']} joints, {info['channels']} channels, "
        f"{info['frames']} frames, rotation order {info['order']})"
    )
    if cycle is not None:
        print(
            f"walk cycle: the stride from {cycle.start:.2f} s, {cycle.duration:.2f} s long, {cycle.stride:.3f} m "
            f"forward per loop; its ends differ by {cycle.mismatch:.3f} rad RMS"
        )
    return 0


def cmd_gait(args) -> int:
    """Re-simulate an individual and print its gait facts, and one JSON line."""
    from npc_ga.watch.gait import gait_report
    from npc_ga.watch.resimulate import load_individual

    ind = load_individual(args.source, args.generation, args.individual, args.best)
    for line in gait_report(ind, seconds=args.seconds, trials=args.trials).lines():
        print(line)
    return 0


def cmd_select(args) -> int:
    """Pick the most robust of a run's best controllers on held-out episodes; print the table, write the pick."""
    import json
    from pathlib import Path

    from npc_ga.config import RunConfig
    from npc_ga.record import BagReader
    from npc_ga.record.genome_file import export_genome
    from npc_ga.watch.select import select, table_lines

    if args.output and Path(args.output).exists():
        raise FileExistsError(f"{args.output} exists (never overwritten)")
    reader = BagReader(args.bag)
    config = RunConfig.from_json(reader.last_run_description()["config_json"])
    finalists = select(reader, config, top=args.top, episodes=args.episodes, seconds=args.seconds, jobs=args.jobs)
    for line in table_lines(finalists, args.episodes, args.seconds):
        print(line)
    pick = finalists[0]
    if args.output:
        export_genome(reader, args.output, generation=pick.generation, individual=pick.individual)
        print(f"wrote {args.output}")
    print(json.dumps({"bag": str(args.bag), "episodes": args.episodes, **pick.__dict__}, sort_keys=True))
    return 0


def cmd_audit(args) -> int:
    """Re-simulate a bag's recorded evaluations; print those that do not match their genome (exit 1 if any)."""
    from npc_ga.record import BagReader
    from npc_ga.watch.audit import audit

    with BagReader(args.bag) as reader:
        report = audit(reader, sample=args.sample, seed=args.seed)
    for line in report.lines():
        print(line)
    return 1 if report.mismatches else 0


def add_watch_commands(sub) -> None:
    """Add `render`, `export-motion` and `gait` to the `npc-ga` subparsers `sub`."""
    rd = sub.add_parser(
        "render",
        help="render an individual's walk to a GIF or MP4 and a PNG strip",
        description="Render an individual's walk headless, re-simulated from a bag or a "
        "genome file: a GIF or MP4 and/or a PNG strip of key frames. "
        "Without --generation and --individual, the best of the run.",
    )
    _source_options(rd)
    rd.add_argument("-o", "--output", help="animation: FILE.gif or FILE.mp4 (never overwritten)")
    rd.add_argument("--strip", metavar="FILE.png", help="also write a PNG strip of key frames")
    rd.add_argument("--frames", type=int, default=6, help="key frames in the strip (default 6)")
    rd.add_argument("--width", type=int, default=640, help="animation width in pixels (default 640)")
    rd.add_argument("--height", type=int, default=480, help="animation height in pixels (default 480)")
    rd.add_argument("--strip-width", type=int, default=320, help="width of one strip tile (default 320)")
    rd.add_argument("--strip-height", type=int, default=400, help="height of the strip (default 400)")
    rd.add_argument(
        "--fps",
        type=positive_float,
        default=25.0,
        help="frames per second of simulated time (default 25: every 2nd control step)",
    )
    rd.add_argument(
        "--time-scale",
        type=positive_float,
        default=1.0,
        help="playback speed of the animation: 1.0 real time, 2.0 twice as fast",
    )
    rd.set_defaults(func=cmd_render)

    ex = sub.add_parser(
        "export-motion",
        help="export an individual's motion as BVH",
        description="Export an individual's motion as a BVH file for animation tools "
        "(Blender, MotionBuilder). Without --generation and --individual, "
        "the best of the run.",
    )
    _source_options(ex)
    ex.add_argument("-o", "--output", default="walk.bvh", help="BVH file (never overwritten)")
    ex.add_argument(
        "--scale", type=positive_float, default=1.0, help="length unit factor: 1 metres (default), 100 centimetres"
    )
    ex.add_argument(
        "--up", choices=("y", "z"), default="y", help="up axis: y (BVH convention, default) or z (the simulator's axes)"
    )
    ex.add_argument(
        "--cycle",
        action="store_true",
        help="export one loopable walk cycle (a stride, left touchdown to left touchdown) instead of the whole episode",
    )
    ex.set_defaults(func=cmd_export_motion)

    gt = sub.add_parser(
        "gait",
        help="re-simulate an individual and print its gait (and a controller's robustness)",
        description="Re-simulate an individual from a bag or a genome file and print its gait: "
        "survival time, forward distance and mean speed, alternating left/right "
        "touchdowns, the largest torso tilt, the highest pelvis and the time in flight; "
        "then the same as one JSON line. Without --generation and --individual, the "
        "best of the run.",
    )
    _source_options(gt)
    gt.add_argument(
        "--seconds",
        type=positive_float,
        default=20.0,
        help="length of a controller's nominal episode (default 20; a force tape runs its own episode)",
    )
    gt.add_argument(
        "--trials",
        type=int,
        default=0,
        metavar="K",
        help="also run a controller on K unseen randomized episodes with pushes and count those that "
        "walk 10 s (default 0)",
    )
    gt.set_defaults(func=cmd_gait)

    sl = sub.add_parser(
        "select",
        help="pick the most robust of a controller run's best individuals, on held-out episodes",
        description="Run the K best distinct controllers of a run on their nominal episode and on V "
        "randomized episodes with pushes (a stream that training and `gait --trials` never use); "
        "print them ranked by walking the nominal episode, then by validation episodes walked "
        "10 s, then by mean reward; write the pick as a genome file with -o.",
    )
    sl.add_argument("bag", help="the run's bag")
    # 20 and 30: 10 validation episodes cannot tell a controller that walks 9 pushed
    # episodes in 10 from one that walks 7 (docs/WALKING.md, "A wider selection")
    sl.add_argument("--top", type=int, default=20, metavar="K", help="best distinct controllers to try (default 20)")
    sl.add_argument(
        "--episodes", type=int, default=30, metavar="V", help="validation episodes of 10 s each (default 30)"
    )
    sl.add_argument("--seconds", type=positive_float, default=20.0, help="length of the nominal episode (default 20)")
    sl.add_argument(
        "--jobs", type=int, default=1, metavar="N", help="processes that run the finalists side by side (default 1)"
    )
    sl.add_argument("-o", "--output", help="write the pick as a genome file (.json, never overwritten)")
    sl.set_defaults(func=cmd_select)

    au = sub.add_parser(
        "audit",
        help="re-simulate a bag's recorded evaluations and name those that do not match their genome",
        description="Re-simulate every recorded evaluation of a bag (or a share of each generation's, "
        "always with its best) and compare fitness, distance, steps, ending and growth with the record. "
        "Prints each mismatch with the worker that sent it, a count per worker, and the total; exits 1 "
        "if any evaluation does not match its genome.",
    )
    au.add_argument("bag", help="the run's bag")
    au.add_argument(
        "--sample",
        type=positive_float,
        default=1.0,
        metavar="F",
        help="share of each generation's evaluations to re-simulate, in (0, 1] (default 1: all)",
    )
    au.add_argument("--seed", type=int, default=0, help="seed of the sample's draw (default 0)")
    au.set_defaults(func=cmd_audit)
