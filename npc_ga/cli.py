"""`npc-ga`: one command over the whole tool (evolve, inspect, report, export, replay)."""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from npc_ga.errors import ConfigError


def positive_int(text: str) -> int:
    """Parse a positive integer for argparse, refusing anything else by name."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: value must be a positive integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: value must be a positive integer")
    return value


def domain_id(text: str) -> int:
    """Parse a ROS domain id (0..232)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: domain id must be an integer in [0, 232]") from None
    if not 0 <= value <= 232:
        raise argparse.ArgumentTypeError(f"{text!r}: domain id must be an integer in [0, 232]")
    return value


# -- evolve -----------------------------------------------------------------
def cmd_evolve(args) -> int:
    """Start a coordinator and N workers, show progress, stop them all at the end."""
    from npc_ga.config import RunConfig, load_yaml
    from npc_ga.affinity import cpu_for
    from npc_ga.launcher import RunProcesses, pick_domain_id, ros_env

    overrides = {}
    if args.resume:
        # The coordinator takes the run's config from the bag itself.
        from npc_ga.record import BagReader

        reader = BagReader(args.resume)
        config = RunConfig.from_json(reader.run_description()["config_json"])
        if args.config or args.seed is not None or args.initial_genome:
            print("npc-ga evolve: --config, --seed and --initial-genome are ignored with --resume "
                  "(the bag holds the run's config)", file=sys.stderr)
            args.seed = args.initial_genome = None
        params_file = None
        overrides["coordinator.resume_bag"] = str(args.resume)
    else:
        if not args.config:
            print("npc-ga evolve: give --config FILE (or --resume BAG)", file=sys.stderr)
            return 2
        config = load_yaml(args.config)
        params_file = args.config
    if args.seed is not None:
        overrides["seed"] = args.seed
        config = RunConfig.from_dict({**config.to_dict(), "seed": args.seed})
    if args.bag:
        overrides["coordinator.bag_path"] = str(args.bag)
    if args.no_record:
        overrides["coordinator.record"] = False
    if args.initial_genome:
        overrides["coordinator.initial_genome"] = str(args.initial_genome)
    domain = args.domain_id if args.domain_id is not None else pick_domain_id()
    env = ros_env(domain, localhost_only=not args.network)
    log_dir = Path(args.log_dir or tempfile.mkdtemp(prefix="npc_ga_logs_"))
    total = config.ga.max_generations or 0
    print(f"npc-ga: ROS_DOMAIN_ID={domain} ({'network' if args.network else 'this machine only'}), "
          f"logs in {log_dir}", file=sys.stderr)

    # This process's own node (the progress bar) joins the run's domain as well.
    os.environ.clear()
    os.environ.update(env)
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from npc_ga.nodes.executor import make_executor
    from npc_ga.nodes.monitor import ProgressNode, progress_line

    procs = RunProcesses(env=env, log_dir=log_dir)
    rclpy.init()
    node = ProgressNode()
    # The nodes' executor: rclpy's Python one could be hit by Ctrl-C halfway through
    # building a Task and then print an ignored-exception traceback at exit.
    executor = make_executor(node.context)
    executor.add_node(node)
    code = 0
    try:
        procs.start_coordinator(params_file, overrides)
        for i in range(args.workers):
            procs.start_worker(f"w{i + 1}", cpu=cpu_for(i) if args.pin_workers else None)
        shown = 0
        while procs.coordinator.poll() is None:
            executor.spin_once(timeout_sec=0.2)
            if len(node.summaries) > shown and not args.quiet:
                shown = len(node.summaries)
                line = progress_line(node.summaries[-1], total, node.workers_alive())
                print("\r" + line, end="", file=sys.stderr, flush=True)
        # Summaries still in flight when the coordinator exits.
        for _ in range(5):
            executor.spin_once(timeout_sec=0.1)
        if not args.quiet and node.summaries:
            print(file=sys.stderr)
        code = procs.coordinator.returncode
        if code != 0:
            print(f"npc-ga evolve: the coordinator exited with code {code}:", file=sys.stderr)
            print(_tail(log_dir / "coordinator.log"), file=sys.stderr)
        elif node.summaries:
            last = node.summaries[-1]
            print(f"done: {last.stop_reason or 'stopped'} after generation {last.generation}, "
                  f"best fitness {max(s.best_fitness for s in node.summaries):.3f}")
        coord_log = (log_dir / "coordinator.log").read_text(errors="replace")
        for line in coord_log.splitlines():
            if "recording to" in line:
                print("bag: " + line.split("recording to", 1)[1].strip())
    except (KeyboardInterrupt, ExternalShutdownException):
        # rclpy turns Ctrl-C into a shutdown of this process's context.
        print("\nnpc-ga evolve: interrupted, stopping the run", file=sys.stderr)
        code = 130
    finally:
        procs.stop()
        node.destroy_node()
        rclpy.try_shutdown()
    return code


def _tail(path: Path, lines: int = 15) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
    except OSError:
        return "(no log)"


# -- live inspection ---------------------------------------------------------
def _set_domain(args) -> None:
    """Join the run's domain (set before rclpy starts; discovery on this machine by default)."""
    if args.domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    if not args.network:
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"


def _with_domain(args):
    _set_domain(args)
    import rclpy

    rclpy.init()
    return rclpy


def cmd_graph(args) -> int:
    """List the nodes and topics of the run's domain."""
    rclpy = _with_domain(args)
    from npc_ga.nodes.monitor import graph

    try:
        nodes, topics = graph(args.wait)
    finally:
        rclpy.try_shutdown()
    if args.command == "nodes":
        print("\n".join(nodes) if nodes else "(no nodes)")
    else:
        print("\n".join(f"{name} [{types}]" for name, types in topics) if topics else "(no topics)")
    return 0


def cmd_echo(args) -> int:
    """Print messages of one npc_ga topic in readable form."""
    rclpy = _with_domain(args)
    from npc_ga.nodes.monitor import echo

    from rclpy.executors import ExternalShutdownException

    try:
        got = echo(args.topic, args.count, args.timeout)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 130  # Ctrl-C or a termination signal: what was printed stands
    finally:
        rclpy.try_shutdown()
    if args.count and got < args.count:
        print(f"npc-ga echo: {got} of {args.count} messages arrived on {args.topic} "
              f"within {args.timeout} s", file=sys.stderr)
        return 1
    return 0


# -- bags --------------------------------------------------------------------
def cmd_report(args) -> int:
    """Print a run's key generations and summary; write the fitness PNG and CSV."""
    from npc_ga.record import BagReader
    from npc_ga.record.report import format_report, plot_fitness, write_csv

    reader = BagReader(args.bag)
    print(format_report(reader))
    summaries = reader.summaries()
    png = args.png or str(Path(args.bag).with_suffix("")) + "_fitness.png"
    plot_fitness(summaries, png)
    print(f"fitness plot: {png}")
    if args.csv:
        write_csv(summaries, args.csv)
        print(f"per-generation table: {args.csv}")
    return 0


def cmd_export(args) -> int:
    """Write one recorded genome to a genome file."""
    from npc_ga.record import BagReader
    from npc_ga.record.genome_file import export_genome

    reader = BagReader(args.bag)
    if not args.best and (args.generation is None or args.individual is None):
        print("npc-ga export: give --best, or both --generation and --individual", file=sys.stderr)
        return 2
    export_genome(reader, args.output, generation=args.generation, individual=args.individual,
                  best=args.best)
    print(f"genome written to {args.output}")
    return 0


def cmd_repair(args) -> int:
    """Make a bag left by a killed coordinator readable by every rosbag2 reader."""
    from npc_ga.record import repair_bag

    print(repair_bag(args.bag))
    return 0


def cmd_replay(args) -> int:
    """Republish a bag's topics (see `npc_ga.nodes.replay`, which starts rclpy itself)."""
    _set_domain(args)
    from npc_ga.nodes.replay import run_replay

    return run_replay(args) or 0


def build_parser() -> argparse.ArgumentParser:
    """Return the parser of every subcommand."""
    parser = argparse.ArgumentParser(prog="npc-ga", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    ev = sub.add_parser("evolve", help="run an evolution: a coordinator and N workers")
    ev.add_argument("--config", help="run config (a ROS 2 parameter YAML, e.g. config/demo.yaml)")
    ev.add_argument("--workers", type=positive_int, default=2, help="worker processes on this machine")
    ev.add_argument("--pin-workers", action="store_true",
                    help="pin worker i to the i-th CPU this process may use (in turn)")
    ev.add_argument("--seed", type=int, help="override the config's seed")
    ev.add_argument("--resume", metavar="BAG", help="continue the run recorded in BAG")
    ev.add_argument("--bag", metavar="PATH", help="where to write the bag (default runs/<run id>)")
    ev.add_argument("--no-record", action="store_true", help="do not write a bag")
    ev.add_argument("--initial-genome", metavar="FILE", help="seed the population from an exported genome")
    ev.add_argument("--network", action="store_true",
                    help="let workers on other machines join (discovery beyond localhost)")
    ev.add_argument("--domain-id", type=domain_id, help="ROS_DOMAIN_ID of the run (default: random)")
    ev.add_argument("--log-dir", help="where the nodes' logs go (default: a temporary folder)")
    ev.add_argument("--quiet", action="store_true", help="no progress bar")
    ev.set_defaults(func=cmd_evolve)

    for name, helptext in (("nodes", "list the nodes of a live run"), ("topics", "list its topics")):
        p = sub.add_parser(name, help=helptext)
        _live_options(p)
        p.add_argument("--wait", type=float, default=2.0, help="seconds of discovery")
        p.set_defaults(func=cmd_graph)

    ec = sub.add_parser("echo", help="print messages of an npc_ga topic in readable form")
    ec.add_argument("topic")
    ec.add_argument("--count", type=int, default=1, help="messages to print (0 = until Ctrl-C)")
    ec.add_argument("--timeout", type=float, default=30.0, help="give up after this many seconds")
    _live_options(ec)
    ec.set_defaults(func=cmd_echo)

    rp = sub.add_parser("report", help="key generations, summary, fitness PNG and CSV of a bag")
    rp.add_argument("bag")
    rp.add_argument("--csv", help="write the per-generation table here")
    rp.add_argument("--png", help="fitness plot path (default BAG_fitness.png)")
    rp.set_defaults(func=cmd_report)

    ex = sub.add_parser("export", help="write a recorded genome to a genome file")
    ex.add_argument("bag")
    ex.add_argument("--best", action="store_true", help="the best individual of the run")
    ex.add_argument("--generation", type=int)
    ex.add_argument("--individual", type=int)
    ex.add_argument("-o", "--output", default="best_genome.json")
    ex.set_defaults(func=cmd_export)

    rep = sub.add_parser("repair", help="make a bag left by a killed run readable")
    rep.add_argument("bag")
    rep.set_defaults(func=cmd_repair)

    try:
        from npc_ga.nodes.replay import add_replay_arguments
    except ImportError:  # replay needs rclpy; the rest of the CLI does not
        add_replay_arguments = None
    if add_replay_arguments is not None:
        pl = sub.add_parser("replay", help="republish the topics recorded in a bag")
        add_replay_arguments(pl)
        _live_options(pl)
        pl.set_defaults(func=cmd_replay)

    from npc_ga.watch.commands import add_watch_commands  # render, export-motion, play

    add_watch_commands(sub, _live_options)
    return parser


def _live_options(p) -> None:
    p.add_argument("--domain-id", type=domain_id, help="ROS_DOMAIN_ID of the run (npc-ga evolve prints it)")
    p.add_argument("--network", action="store_true", help="discover beyond this machine")


def main(argv=None) -> int:
    """Run `npc-ga`; bad input ends with a one-line error, not a traceback."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ConfigError as exc:
        print(f"npc-ga {args.command}: bad config: {exc}", file=sys.stderr)
        return 2
    except (ValueError, OSError) as exc:  # BagError is a ValueError
        print(f"npc-ga {args.command}: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
