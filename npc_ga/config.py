"""The whole run config: seed, genome encoding, simulator, GA and coordinator settings.

One YAML file is both a ROS 2 parameter file (`--ros-args --params-file`) and the
input of `npc-ga evolve --config`: its `ros__parameters` hold nested sections
(`genome`, `sim`, `ga`, `coordinator`), which ROS flattens to dotted parameter
names (`ga.population_size`). Whatever the source, the values go through
`RunConfig.from_dict` once, which refuses a bad value with its name and range.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import yaml

from npc_ga.errors import ConfigError, raise_all, yaml_problem
from npc_ga.ga.config import GAConfig
from npc_ga.genes import ENCODINGS, GeneSpec
from npc_ga.sim.config import SimConfig
from npc_ga.sim.controller.config import ControllerConfig
from npc_ga.sim.robot.model import ModelConfig

# controller families that drive any biped through its map (npc_ga/sim/robot/biped_map.py)
MAPPED_FAMILIES = ("biped",)

STORAGES = ("mcap", "sqlite3")
AUDIT_BY = ("workers", "coordinator")
SECTIONS = ("seed", "genome", "sim", "ga", "coordinator", "controller", "model")


GENOMES_ON_WIRE = ("full", "recipes")
# Genomes one GenomeBatch may carry, and recipes one RecipeBatch may: a recipe is a
# few bytes where a genome is kilobytes, so fast episodes can go in far larger batches.
MAX_GENOMES_PER_MESSAGE = 64
MAX_RECIPES_PER_MESSAGE = 1024


@dataclass(frozen=True)
class CoordinatorConfig:
    """How the coordinator dispatches, times out and records."""

    in_flight_per_worker: int = 12  # genomes queued at a worker so it never waits on the network
    # Genomes per message to a worker (one DDS sample, one wake-up each); 0 = half
    # the in-flight window, so that one batch is simulated while the next travels.
    batch_size: int = 0
    heartbeat_period: float = 0.5  # s between WorkerStatus messages of a worker
    worker_timeout: float = 3.0  # s without a heartbeat before a worker's genomes go elsewhere
    eval_deadline: float = 60.0  # s one genome may stay unanswered before it is sent again
    record: bool = True
    bag_dir: str = "runs"  # each run writes <bag_dir>/<run_id> unless bag_path is given
    bag_path: str = ""
    storage: str = "mcap"
    compression: str = ""  # '' or 'zstd'
    initial_genome: str = ""  # genome file (npc-ga export) that seeds the first population
    resume_bag: str = ""  # a bag whose run this one continues
    publish_best: bool = True  # republish each generation's best genome for live watching
    exit_when_done: bool = True
    # The paper's time scale: 1.0 paces every episode at real time, 2.0 twice as
    # fast, 0 as fast as the machine goes. Workers pace; results never change.
    time_scale: float = 0.0
    # A controller genome's N episodes as N tasks, each on whichever worker is free,
    # so that a generation's tail is one episode long, not N; results never change.
    episode_tasks: bool = False
    # Answers the coordinator simulates again before the run uses them (nodes/audit.py):
    # the one that would be the run's new best (each generation's leader), and this share of the others, drawn
    # from the run seed. An answer its genome does not reproduce is replaced by the
    # coordinator's own result, and its worker's answers are all checked from then on.
    audit_best: bool = True
    audit_rate: float = 0.01
    # Who checks: 'workers' sends the task to a second trusted worker (the coordinator
    # simulates only where the two disagree, or where no second worker is free), so the
    # coordinator's cost stays what it is with thousands of workers; 'coordinator'
    # simulates every check itself.
    audit_by: str = "workers"
    # How genomes travel to workers: 'full', each genome's genes in its Genome; or
    # 'recipes', each generation's parents once (ParentPool) and then each genome as
    # its index and hash (RecipeBatch), which workers rebuild with the engine's own
    # operators (npc_ga/ga/recipes.py). A generation the GA did not breed (the first
    # of a run seeded from a genome file, any CMA-ES generation) travels in full.
    genomes_on_wire: str = "full"
    # What the bag holds of each generation's genomes: 'full', every genome; or 'recipes',
    # the ParentPool it was bred from and each genome's hash, which every reader of the
    # bag rebuilds and checks (record/rebuild.py). Generations the GA did not breed are
    # recorded in full either way.
    record_genomes: str = "full"

    def __post_init__(self):
        # the wire first: it sets how large the window and batches may be
        if self.genomes_on_wire not in GENOMES_ON_WIRE:
            raise ConfigError("coordinator.genomes_on_wire", self.genomes_on_wire, f"one of {GENOMES_ON_WIRE}")
        most = MAX_RECIPES_PER_MESSAGE if self.genomes_on_wire == "recipes" else MAX_GENOMES_PER_MESSAGE
        _check_int(self, "in_flight_per_worker", 1, most, f" with coordinator.genomes_on_wire: {self.genomes_on_wire}")
        _check_int(self, "batch_size", 0, most, f" with coordinator.genomes_on_wire: {self.genomes_on_wire}")
        if self.batch_size > self.in_flight_per_worker:
            raise ConfigError(
                "coordinator.batch_size",
                self.batch_size,
                f"at most coordinator.in_flight_per_worker ({self.in_flight_per_worker})",
            )
        for name in ("heartbeat_period", "worker_timeout", "eval_deadline"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not 0.01 <= value <= 3600:
                raise ConfigError(f"coordinator.{name}", value, "a number of seconds in [0.01, 3600]")
        if self.worker_timeout <= self.heartbeat_period:
            raise ConfigError(
                "coordinator.worker_timeout",
                self.worker_timeout,
                f"greater than coordinator.heartbeat_period ({self.heartbeat_period})",
            )
        ts = self.time_scale
        if not isinstance(ts, (int, float)) or isinstance(ts, bool) or not (ts == 0 or 0.01 <= ts <= 1000):
            raise ConfigError("coordinator.time_scale", ts, "0 (unpaced) or a factor in [0.01, 1000]")
        if self.storage not in STORAGES:
            raise ConfigError("coordinator.storage", self.storage, f"one of {STORAGES}")
        if self.compression not in ("", "zstd"):
            raise ConfigError("coordinator.compression", self.compression, "'' or 'zstd'")
        rate = self.audit_rate
        if not isinstance(rate, (int, float)) or isinstance(rate, bool) or not 0 <= rate <= 1:
            raise ConfigError("coordinator.audit_rate", rate, "a share of the answers in [0, 1]")
        if self.audit_by not in AUDIT_BY:
            raise ConfigError("coordinator.audit_by", self.audit_by, f"one of {AUDIT_BY}")
        if self.record_genomes not in GENOMES_ON_WIRE:
            raise ConfigError("coordinator.record_genomes", self.record_genomes, f"one of {GENOMES_ON_WIRE}")
        for name in ("record", "publish_best", "exit_when_done", "episode_tasks", "audit_best"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"coordinator.{name}", getattr(self, name), "true or false")
        for name in ("bag_dir", "bag_path", "initial_genome", "resume_bag"):
            if not isinstance(getattr(self, name), str):
                raise ConfigError(f"coordinator.{name}", getattr(self, name), "a path string")

    @property
    def batch(self) -> int:
        """Return the batch size in force (batch_size, or half the window if 0)."""
        return self.batch_size or max(1, self.in_flight_per_worker // 2)


@dataclass(frozen=True)
class RunConfig:
    """Everything that defines a run; equal configs and seeds give identical runs."""

    seed: int = 0
    genome: GeneSpec = field(default_factory=GeneSpec)
    sim: SimConfig = field(default_factory=SimConfig)
    ga: GAConfig = field(default_factory=GAConfig)
    coordinator: CoordinatorConfig = field(default_factory=CoordinatorConfig)
    # How a controller genome is scored (genome.kind 'controller'); forces runs ignore it.
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    # Which robot is simulated (npc_ga/sim/robot): the paper's NPC unless a description is named.
    model: ModelConfig = field(default_factory=ModelConfig)

    @classmethod
    def from_dict(cls, data: dict) -> RunConfig:
        """Build and validate a config from nested dicts (missing keys take defaults).

        Raises:
            ConfigError: naming the unknown or invalid key; ConfigErrors (a
                ConfigError) naming each of them when there are several.
        """
        if not isinstance(data, dict):
            raise ConfigError("config", type(data).__name__, "a mapping of sections")
        errors = [
            ConfigError(str(key), data[key], f"a known section, one of {SECTIONS}")
            for key in data
            if key not in SECTIONS
        ]
        seed = data.get("seed", 0)
        if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed < 2**63:
            errors.append(ConfigError("seed", seed, "an integer in [0, 2**63)"))
        builders = {
            "genome": lambda v: _section(v, "genome", GeneSpec),
            "sim": SimConfig.from_dict,
            "ga": GAConfig.from_dict,
            "coordinator": lambda v: _section(v, "coordinator", CoordinatorConfig),
            "controller": ControllerConfig.from_dict,
            "model": ModelConfig.from_dict,
        }
        sections = {}
        for name, build in builders.items():
            try:
                values = _mapping(data, name)
            except ConfigError as exc:
                errors.append(exc)
                continue
            sections[name] = _build_reporting_all(name, values, build, errors)
        if not errors:
            errors += _cross_checks(sections)
        raise_all(errors)
        return cls(seed=seed, **sections)

    def to_dict(self) -> dict:
        """Return the config as plain nested dicts (JSON- and YAML-safe)."""
        return {
            "seed": self.seed,
            "genome": asdict(self.genome),
            "sim": self.sim.to_dict(),
            "ga": self.ga.to_dict(),
            "coordinator": asdict(self.coordinator),
            "controller": self.controller.to_dict(),
            "model": self.model.to_dict(),
        }

    def to_json(self) -> str:
        """Return the canonical JSON text carried by the RunDescription message."""
        return json.dumps(self.to_dict(), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> RunConfig:
        """Parse the JSON of a RunDescription; ConfigError if it is not valid."""
        try:
            data = json.loads(text)
        except (TypeError, ValueError) as exc:
            raise ConfigError("config_json", str(text)[:60], f"valid JSON ({exc})") from None
        return cls.from_dict(data)


class _Loader(yaml.SafeLoader):
    """YAML 1.1 as PyYAML reads it, but with YAML 1.2 floats: `1e9` and `1.0e9` are
    numbers, as ROS 2's own parameter parser reads them, not strings."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"^[-+]?(?:[0-9][0-9_]*)?(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)$|^[-+]?[0-9][0-9_]*\.[0-9_]*$"
        r"|^[-+]?\.(?:inf|Inf|INF)$|^\.(?:nan|NaN|NAN)$"
    ),
    list("-+0123456789."),
)


def load_yaml(path) -> RunConfig:
    """Read a config YAML in ROS 2 parameter-file form, or plain nested form.

    Raises:
        ConfigError: the file is missing, not YAML, or holds a bad value.
    """
    return RunConfig.from_dict(read_parameters(path))


def read_parameters(path) -> dict:
    """Return the parameters a config YAML sets (its `ros__parameters`, or the plain mapping).

    Raises:
        ConfigError: the file is missing, not UTF-8, or not YAML.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf8")
    except OSError as exc:
        raise ConfigError("config file", str(path), f"a readable file ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise ConfigError("config file", str(path), f"UTF-8 text (byte {exc.start} is not)") from None
    return ros_parameters(parse_yaml(text, str(path)), str(path))


MAX_YAML_DEPTH = 100  # nesting deeper than any config: a deeper one exhausts the parser's recursion


def parse_yaml(text: str, source: str):
    """Return the data of a YAML text; ConfigError in one line naming `source`, the problem and its line."""
    depth = 0
    try:
        for event in yaml.parse(text, Loader=_Loader):
            if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                depth += 1
                if depth > MAX_YAML_DEPTH:
                    line = event.start_mark.line + 1
                    raise ConfigError("config file", source, f"YAML nested at most {MAX_YAML_DEPTH} deep (line {line})")
            elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                depth -= 1
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise ConfigError("config file", source, f"valid YAML ({yaml_problem(exc)})") from None


def ros_parameters(data, source: str = "config") -> dict:
    """Return the `ros__parameters` mapping of a parameter file, or `data` itself."""
    if not isinstance(data, dict):
        raise ConfigError(source, type(data).__name__, "a YAML mapping")
    for node_params in data.values():
        if isinstance(node_params, dict) and "ros__parameters" in node_params:
            return node_params["ros__parameters"] or {}
    return data


def unflatten(params: dict) -> dict:
    """Turn dotted ROS parameter names ({'ga.population_size': 10}) into nested dicts."""
    nested: dict = {}
    for name, value in params.items():
        node = nested
        parts = name.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    return nested


def _mapping(data: dict, name: str) -> dict:
    value = data.get(name, {}) or {}
    if not isinstance(value, dict):
        raise ConfigError(name, value, "a mapping of keys to values")
    return value


def _cross_checks(sections: dict) -> list:
    """Return the errors of values that are valid alone but not together."""
    errors = []
    genome, ga = sections["genome"], sections["ga"]
    if genome.kind == "controller":
        from npc_ga.sim.controller.policies import family

        table, _policy = family(sections["controller"].family)
        if ga.initial_genes != len(table):
            errors.append(
                ConfigError(
                    "ga.initial_genes",
                    ga.initial_genes,
                    f"{len(table)}, the parameter count of controller family "
                    f"{sections['controller'].family!r} (genome.kind 'controller')",
                )
            )
    else:
        errors += _force_tape_checks(genome, ga, sections["sim"])
        if sections["coordinator"].episode_tasks:
            errors.append(
                ConfigError(
                    "coordinator.episode_tasks",
                    True,
                    "false for genome.kind 'forces' (a force tape has one episode to split)",
                )
            )
    errors += _model_checks(genome, sections["controller"], sections["model"])
    errors += _memory_check(genome, ga, sections["sim"])
    return errors


def _model_checks(genome, controller, model) -> list:
    """Return the errors of a model that the run's genome or controller family cannot drive."""
    if model.builtin:
        return []
    if genome.kind != "controller":
        why = "the built-in NPC (no urdf, sdf or mjcf) for genome.kind 'forces': a tape holds one force per NPC body"
        return [ConfigError(f"model.{model.format}", model.path, why)]
    if controller.family not in MAPPED_FAMILIES:
        return [
            ConfigError(
                "controller.family",
                controller.family,
                f"one of {MAPPED_FAMILIES} for a model from a robot description (model.{model.format}); "
                f"{controller.family!r} is written for the built-in NPC's joints",
            )
        ]
    return []


def _force_tape_checks(genome, ga, sim) -> list:
    """Return the errors of a force-tape run that every worker would refuse or never finish."""
    from npc_ga.sim.body import BODY_NAMES

    errors = []
    if ga.optimizer == "cmaes":
        errors.append(
            ConfigError(
                "ga.optimizer",
                ga.optimizer,
                "'ga' for genome.kind 'forces' (CMA-ES searches fixed-length controller genomes)",
            )
        )
    if genome.bodies != len(BODY_NAMES):
        errors.append(
            ConfigError(
                "genome.bodies", genome.bodies, f"{len(BODY_NAMES)}, the bodies of the biped, for kind 'forces'"
            )
        )
    if ga.initial_genes > sim.max_genes:
        errors.append(
            ConfigError(
                "ga.initial_genes",
                ga.initial_genes,
                f"at most sim.max_genes = {sim.max_genes} (longer genomes are refused)",
            )
        )
    return errors


# The GA keeps about three generations of genomes at once (parents, children, the
# candidates sent); a run needing more than half of this machine's memory for them
# would fail minutes in.
GENOME_COPIES = 3


def physical_memory() -> int | None:
    """Return this machine's memory in bytes, or None where the OS does not say."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, OSError, ValueError):
        return None


def _memory_check(genome, ga, sim) -> list:
    """Return an error if the population's genomes cannot fit in this machine's memory."""
    longest = ga.initial_genes if genome.kind == "controller" else max(ga.initial_genes, sim.max_genes)
    need = GENOME_COPIES * ga.population_size * longest * genome.size * 4  # float32 values
    have = physical_memory()
    if have is not None and need > have // 2:
        return [
            ConfigError(
                "ga.population_size",
                ga.population_size,
                f"a population whose genomes fit in half of this machine's memory ({need / 2**30:.1f} GiB needed "
                f"for {GENOME_COPIES} copies of {ga.population_size} genomes of up to {longest} genes, "
                f"{have / 2**30:.1f} GiB here)",
            )
        ]
    return []


def _build_reporting_all(name: str, values: dict, build, errors: list):
    """Return build(values), or None after adding every bad value of the section to `errors`.

    A section's check stops at its first fault; the key it names is dropped and
    the rest checked again, until the rest passes, so that one run of the config
    check names every bad key. A fault that names no key of `values` (a default
    that clashes with a given value) ends the search.
    """
    values = dict(values)
    while True:
        try:
            return build(values)
        except ConfigError as exc:
            errors.append(exc)
            key = re.split(r"[.+/\[]", exc.field.removeprefix(f"{name}."), maxsplit=1)[0]
            if key not in values:
                return None
            del values[key]


def _section(values: dict, name: str, cls):
    known = {f.name for f in fields(cls)}
    for key in values:
        if key not in known:
            raise ConfigError(f"{name}.{key}", values[key], f"a known key, one of {sorted(known)}")
    if cls is GeneSpec:
        values = dict(values)
        if values.get("kind") == "controller":
            # A controller's genes are fractions of its parameters' ranges: these are the only valid values.
            values.setdefault("encoding", "float")
            values.setdefault("low", 0.0)
            values.setdefault("high", 1.0)
        if "encoding" in values and values["encoding"] not in ENCODINGS:
            raise ConfigError("genome.encoding", values["encoding"], f"one of {ENCODINGS}")
        for key in ("low", "high"):
            if key in values and not _is_number(values[key]):
                raise ConfigError(f"genome.{key}", values[key], "a number")
            if key in values:
                values[key] = float(values[key])
    return cls(**values)


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _check_int(obj, name: str, low: int, high: int, where: str = "") -> None:
    value = getattr(obj, name)
    if not isinstance(value, int) or isinstance(value, bool) or not low <= value <= high:
        raise ConfigError(f"coordinator.{name}", value, f"an integer in [{low}, {high}]{where}")
