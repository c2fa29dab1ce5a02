"""`npc-ga`: one command over the whole tool: evolve, inspect a live run, report, export, replay and watch."""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from npc_ga.argtypes import domain_id, positive_int
from npc_ga.errors import ConfigError


# -- evolve -----------------------------------------------------------------
def _evolve_config(args):
    """Return (config, parameter file or None, coordinator overrides, prior best) of `npc-ga evolve`'s
    arguments; prior best is (fitness, generation) recorded in the bag a run resumes, else None.

    Raises:
        ConfigError, BagError: a bad config, or a bag that cannot be resumed.
    """
    from npc_ga.config import RunConfig, read_parameters

    overrides = {}
    prior = None
    if args.resume:
        # The coordinator takes the run's config from the bag itself.
        from npc_ga.record import BagError, BagReader

        with BagReader(args.resume) as reader:
            config = RunConfig.from_json(reader.run_description()["config_json"])
            summaries = reader.summaries()
        if summaries and summaries[-1]["stop_reason"]:
            last = summaries[-1]
            raise BagError(
                args.resume,
                f"run {last['run_id']} already stopped ({last['stop_reason']}) at "
                f"generation {last['generation']}: nothing to resume",
            )
        if summaries:
            best = max(summaries, key=lambda s: s["best_fitness"])
            prior = best["best_fitness"], best["generation"]
        if args.config or args.seed is not None or args.initial_genome:
            print(
                "npc-ga evolve: --config, --seed and --initial-genome are ignored with --resume "
                "(the bag holds the run's config)",
                file=sys.stderr,
            )
            args.seed = args.initial_genome = None
        overrides["coordinator.resume_bag"] = str(args.resume)
        # A resumed run records to a bag of its own, never to the recorded run's.
        config = RunConfig.from_dict(
            {**config.to_dict(), "coordinator": {**config.to_dict()["coordinator"], "bag_path": ""}}
        )
        params_file = None
    else:
        if not args.config:
            raise ConfigError("--config", None, "a run config file (or --resume BAG)")
        params = read_parameters(args.config)
        config = RunConfig.from_dict(params)
        # rcl refuses a parameter file whose ros__parameters is empty; its config is all defaults
        params_file = args.config if params else None
    if args.seed is not None:
        overrides["seed"] = args.seed
        config = RunConfig.from_dict({**config.to_dict(), "seed": args.seed})
    if args.no_record:
        overrides["coordinator.record"] = False
    if args.initial_genome:
        overrides["coordinator.initial_genome"] = str(args.initial_genome)
    return config, params_file, overrides, prior


def _unwritable(folder: Path) -> str:
    """Return why a bag cannot be created in `folder` (made if missing), or '' if it can."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        return f"{folder}: {exc.strerror or exc}"
    return ""


def cmd_evolve(args) -> int:
    """Start a coordinator and N workers, show progress, stop them all at the end."""
    import uuid

    from npc_ga.affinity import cpu_for
    from npc_ga.launcher import RunProcesses, pick_domain_id, ros_env

    # prior: the best of the generations already recorded, so that a resumed run reports the run's best
    config, params_file, overrides, prior = _evolve_config(args)
    # The run id and its bag are chosen here, so that this process knows where the
    # run is recorded without asking the coordinator.
    run_id = uuid.uuid4().hex[:12]
    overrides["run_id"] = run_id
    bag = None
    if config.coordinator.record and not args.no_record:
        coord = config.coordinator
        bag = Path(args.bag or coord.bag_path or os.path.join(coord.bag_dir, run_id))
        if bag.exists():
            print(f"npc-ga evolve: {bag} exists (a bag is never overwritten)", file=sys.stderr)
            return 2
        unwritable = _unwritable(bag.parent)
        if unwritable:
            print(f"npc-ga evolve: cannot write the bag {bag}: {unwritable}", file=sys.stderr)
            return 2
        overrides["coordinator.bag_path"] = str(bag)
    domain = args.domain_id if args.domain_id is not None else pick_domain_id()
    env = ros_env(domain, localhost_only=not args.network)
    if args.secret_file:
        from npc_ga.nodes.auth import SECRET_FILE_ENV, load_secret

        secret_file = str(Path(args.secret_file).resolve())
        load_secret({SECRET_FILE_ENV: secret_file})  # a clear error now, not in every node
        env[SECRET_FILE_ENV] = secret_file
    log_dir = Path(args.log_dir or tempfile.mkdtemp(prefix="npc_ga_logs_"))
    total = config.ga.max_generations or 0
    print(
        f"npc-ga: run {run_id}, ROS_DOMAIN_ID={domain} ({'network' if args.network else 'this machine only'}), "
        f"logs in {log_dir}",
        file=sys.stderr,
    )

    # This process's own node (the progress bar) joins the run's domain as well.
    os.environ.clear()
    os.environ.update(env)
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from npc_ga.nodes.executor import make_executor
    from npc_ga.nodes.lifecycle import StopRequests
    from npc_ga.nodes.monitor import ProgressNode, progress_line

    procs = RunProcesses(env=env, log_dir=log_dir)
    # Ctrl-C, SIGTERM and SIGHUP (a closed terminal) stop the run as the nodes stop:
    # by a flag, never by an exception raised inside the progress node's callbacks.
    stop = StopRequests()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = ProgressNode(run_id)
    executor = make_executor(node.context)
    executor.add_node(node)
    stop.listen(executor.wake)
    code = 0
    try:
        procs.start_coordinator(params_file, overrides)
        for i in range(args.workers):
            procs.start_worker(f"w{i + 1}", cpu=cpu_for(i) if args.pin_workers else None, run_id=run_id)
        shown = 0
        run_best = None if prior is None else prior[0]
        while procs.coordinator.poll() is None and not stop.requested.is_set():
            executor.spin_once(timeout_sec=0.2)
            for summary in node.summaries[shown:]:
                run_best = summary.best_fitness if run_best is None else max(run_best, summary.best_fitness)
            if len(node.summaries) > shown and not args.quiet:
                line = progress_line(node.summaries[-1], total, node.workers_alive(), run_best)
                print("\r" + line, end="", file=sys.stderr, flush=True)
            shown = len(node.summaries)
        if stop.requested.is_set():
            print(f"\nnpc-ga evolve: interrupted ({stop.reason}), stopping the run", file=sys.stderr)
            return 130
        # Summaries still in flight when the coordinator exits.
        for _ in range(5):
            executor.spin_once(timeout_sec=0.1)
        if not args.quiet and node.summaries:
            print(file=sys.stderr)
        code = procs.coordinator.returncode
        if code != 0:
            print(f"npc-ga evolve: the coordinator exited with code {code}:", file=sys.stderr)
            print(_tail(log_dir / "coordinator.log"), file=sys.stderr)
        else:
            line = _done_line(bag, node.summaries, prior)
            if line:
                print(line)
        if bag is not None and bag.exists():
            print(f"bag: {bag}" if code == 0 else f"bag (incomplete, the run failed): {bag}")
    finally:
        stop.forget()
        procs.stop()
        node.destroy_node()
        rclpy.try_shutdown()
        stop.close()
    return code


def _done_line(bag: Path | None, heard: list, prior: tuple[float, int] | None) -> str:
    """Return the `done:` line of a finished run: its last generation and its best.

    The bag is the record: the progress node hears the summaries over DDS and may
    miss those sent before it matched the coordinator, or all of a short resumed
    run's. A resumed bag holds the whole run, so its summaries give the run's best.
    Without a bag, the summaries heard and the best recorded before a resume are all
    there is.
    """
    if bag is not None and bag.exists():
        from npc_ga.record import BagError, BagReader

        try:
            with BagReader(bag) as reader:
                summaries = reader.summaries()
                validated = reader.validated_best()
        except BagError as exc:
            print(f"npc-ga evolve: cannot read the bag for the run's outcome: {exc}", file=sys.stderr)
            summaries, validated = [], None
        if summaries:
            last = summaries[-1]
            best = max(summaries, key=lambda s: s["best_fitness"])
            line = _format_done(last["stop_reason"], last["generation"], best["best_fitness"], best["generation"])
            if validated is None:
                return line
            from npc_ga.record.report import validated_line

            return f"{line}\n{validated_line(validated)}"
    if not heard:
        return ""
    last = heard[-1]
    best = max(heard, key=lambda s: s.best_fitness)
    fitness, generation = best.best_fitness, best.generation
    if prior is not None and prior[0] > fitness:
        fitness, generation = prior  # recorded before the resume
    return _format_done(last.stop_reason, last.generation, fitness, generation)


def _format_done(stop_reason: str, last: int, fitness: float, generation: int) -> str:
    stopped = stop_reason or "stopped"
    return f"done: {stopped} after generation {last}, best fitness {fitness:.3f} (generation {generation})"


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
    from rclpy.executors import ExternalShutdownException

    from npc_ga.nodes.monitor import echo

    try:
        got = echo(args.topic, args.count, args.timeout)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 130  # Ctrl-C or a termination signal: what was printed stands
    finally:
        rclpy.try_shutdown()
    if args.count and got < args.count:
        print(
            f"npc-ga echo: {got} of {args.count} messages arrived on {args.topic} within {args.timeout} s",
            file=sys.stderr,
        )
        return 1
    return 0


# -- bags --------------------------------------------------------------------
def cmd_report(args) -> int:
    """Print a run's key generations and summary; write the fitness PNG and CSV."""
    from npc_ga.record import BagReader
    from npc_ga.record.report import (
        end_reason_counts,
        fitness_label,
        format_report,
        plot_fitness,
        write_csv,
        write_ends_csv,
    )

    reader = BagReader(args.bag)  # which checks every chunk: a report never vouches for changed bytes
    print(format_report(reader))
    summaries = reader.summaries()
    png = args.png or str(Path(args.bag).with_suffix("")) + "_fitness.png"
    plot_fitness(summaries, png, fitness_label(reader))
    print(f"fitness plot: {png}")
    if args.csv:
        write_csv(summaries, args.csv)
        print(f"per-generation table: {args.csv}")
    if args.ends_csv:
        write_ends_csv(end_reason_counts(reader), args.ends_csv)
        print(f"end reasons per generation: {args.ends_csv}")
    return 0


def cmd_export(args) -> int:
    """Write one recorded genome to a genome file."""
    from npc_ga.record import BagReader
    from npc_ga.record.genome_file import export_genome

    with BagReader(args.bag) as reader:
        doc = export_genome(reader, args.output, generation=args.generation, individual=args.individual, best=args.best)
    print(
        f"genome written to {args.output}: generation {doc['generation']} individual {doc['individual']}, "
        f"fitness {doc['fitness']}, {doc['gene_count']} genes"
    )
    return 0


def cmd_repair(args) -> int:
    """Make a bag left by a killed coordinator readable by every rosbag2 reader."""
    from npc_ga.record import repair_bag

    print(repair_bag(args.bag))
    return 0


def _say_where(command: str, topics) -> None:
    """Tell the user which domain and topics a publishing command uses (RViz and ros2 topic need both)."""
    domain = os.environ.get("ROS_DOMAIN_ID", "0")
    reach = "this machine only" if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") == "LOCALHOST" else "network"
    print(f"npc-ga {command}: publishing {', '.join(topics)} on ROS_DOMAIN_ID={domain} ({reach})", file=sys.stderr)


def cmd_replay(args) -> int:
    """Republish a bag's topics (see `npc_ga.nodes.replay`, which starts rclpy itself)."""
    _set_domain(args)
    from npc_ga.nodes.replay import run_replay

    # named once the bag is found readable: a bad bag gives one line, its error
    return run_replay(args, prog="npc-ga replay", announce=lambda topics: _say_where("replay", topics)) or 0


def cmd_play(args) -> int:
    """Publish an individual's walk for RViz (see `npc_ga.nodes.play`)."""
    _set_domain(args)
    from npc_ga.nodes.play import TOPIC_JOINTS, TOPIC_MARKERS, TOPIC_TF, run_play

    _say_where("play", [TOPIC_JOINTS, TOPIC_TF, TOPIC_MARKERS])
    return run_play(args, prog="npc-ga play") or 0


def cmd_teleop(args) -> int:
    """Publish keyboard commands on /cmd_vel (see `npc_ga.nodes.teleop`)."""
    _set_domain(args)
    from npc_ga.nodes.teleop import run_teleop

    return run_teleop(args, prog="npc-ga teleop") or 0


def _command(sub, name: str, summary: str, details: str = "") -> argparse.ArgumentParser:
    """Add subcommand `name`: `summary` in the list of commands, summary and details in its own --help."""
    return sub.add_parser(
        name, help=summary, description=summary[0].upper() + summary[1:] + "." + (f" {details}" if details else "")
    )


def build_parser() -> argparse.ArgumentParser:
    """Return the parser of every subcommand."""
    parser = argparse.ArgumentParser(prog="npc-ga", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    ev = _command(
        sub,
        "evolve",
        "run an evolution: a coordinator and N workers as ROS 2 processes",
        "Shows a progress bar, records every generation to a bag and stops every node it "
        "started at the end, on Ctrl-C or when it is killed.",
    )
    ev.add_argument("--config", metavar="FILE", help="run config (a ROS 2 parameter YAML, e.g. config/demo.yaml)")
    ev.add_argument("--workers", type=positive_int, default=2, help="worker processes on this machine (default 2)")
    ev.add_argument(
        "--pin-workers", action="store_true", help="pin worker i to the i-th CPU this process may use (in turn)"
    )
    ev.add_argument("--seed", type=int, help="override the config's seed")
    ev.add_argument("--resume", metavar="BAG", help="continue the run recorded in BAG (its config is used)")
    ev.add_argument("--bag", metavar="PATH", help="where to write the bag (default: <coordinator.bag_dir>/<run id>)")
    ev.add_argument("--no-record", action="store_true", help="do not write a bag")
    ev.add_argument("--initial-genome", metavar="FILE", help="seed the population from a genome file (npc-ga export)")
    ev.add_argument(
        "--network", action="store_true", help="let workers on other machines join (discovery beyond localhost)"
    )
    ev.add_argument("--domain-id", type=domain_id, help="ROS_DOMAIN_ID of the run (default: random)")
    ev.add_argument("--log-dir", metavar="DIR", help="where the nodes' logs go (default: a temporary folder)")
    ev.add_argument(
        "--secret-file",
        metavar="FILE",
        help="authenticate the run: every genome batch, answer and heartbeat carries an HMAC with this secret "
        "(also NPC_GA_SECRET_FILE; workers on other machines need the same)",
    )
    ev.add_argument("--quiet", action="store_true", help="no progress bar")
    ev.set_defaults(func=cmd_evolve)

    for name, summary in (("nodes", "list the nodes of a live run"), ("topics", "list the topics of a live run")):
        p = _command(sub, name, summary, "Give the run's --domain-id (npc-ga evolve prints it).")
        _live_options(p)
        p.add_argument("--wait", type=float, default=2.0, metavar="S", help="seconds of discovery (default 2)")
        p.set_defaults(func=cmd_graph)

    ec = _command(sub, "echo", "print messages of an npc_ga topic of a live run in readable form")
    ec.add_argument("topic", help="e.g. /npc_ga/generations, /npc_ga/workers, /npc_ga/run, /npc_ga/best")
    ec.add_argument("--count", type=int, default=1, help="messages to print (0: until Ctrl-C; default 1)")
    ec.add_argument("--timeout", type=float, default=30.0, metavar="S", help="give up after S seconds (default 30)")
    _live_options(ec)
    ec.set_defaults(func=cmd_echo)

    rp = _command(sub, "report", "print a bag's key generations and summary; write a fitness PNG and a CSV")
    rp.add_argument("bag", help="bag directory (or its .mcap / .db3 file)")
    rp.add_argument("--csv", metavar="FILE", help="write the per-generation table here")
    rp.add_argument("--png", metavar="FILE", help="fitness plot (default: BAG_fitness.png)")
    rp.add_argument("--ends-csv", metavar="FILE", help="write how many evaluations of each generation ended each way")
    rp.set_defaults(func=cmd_report)

    ex = _command(
        sub,
        "export",
        "write a recorded genome to a genome file",
        "Without --generation and --individual, the best individual of the run.",
    )
    ex.add_argument("bag", help="bag directory (or its .mcap / .db3 file)")
    ex.add_argument("--best", action="store_true", help="the best individual (of --generation, or of the run)")
    ex.add_argument("--generation", type=int, help="generation of the individual")
    ex.add_argument("--individual", type=int, help="index of the individual in --generation")
    ex.add_argument(
        "-o",
        "--output",
        default="best_genome.json",
        metavar="FILE",
        help="genome file to write (never overwritten; default best_genome.json)",
    )
    ex.set_defaults(func=cmd_export)

    rep = _command(sub, "repair", "make a bag left by a killed run readable by every rosbag2 tool")
    rep.add_argument("bag", help="bag directory (or its .mcap / .db3 file)")
    rep.set_defaults(func=cmd_repair)

    from npc_ga.watch.commands import add_watch_commands  # render, export-motion

    add_watch_commands(sub)
    from npc_ga.watch.model_cmd import add_model_command  # model: a robot description's map

    add_model_command(sub, _command)
    try:
        from npc_ga.nodes.play import add_play_arguments
        from npc_ga.nodes.replay import add_replay_arguments
    except ImportError:  # replay and play need rclpy; the rest of the CLI does not
        return parser
    pl = _command(sub, "replay", "republish the topics recorded in a bag, at the recorded pace or faster")
    add_replay_arguments(pl)
    _live_options(pl)
    pl.set_defaults(func=cmd_replay)
    pp = _command(
        sub,
        "play",
        "re-simulate an individual and publish its walk for RViz",
        "Publishes /joint_states, /tf and /npc_ga/markers.",
    )
    add_play_arguments(pp)
    _live_options(pp)
    pp.set_defaults(func=cmd_play)
    from npc_ga.nodes.teleop import add_teleop_arguments

    tp = _command(
        sub,
        "teleop",
        "drive from the keyboard: geometry_msgs/Twist on /cmd_vel at 10 Hz",
        "Arrows or WASD change the speed and the turn, space stops turning at the slowest speed, q quits.",
    )
    add_teleop_arguments(tp)
    _live_options(tp)
    tp.set_defaults(func=cmd_teleop)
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
