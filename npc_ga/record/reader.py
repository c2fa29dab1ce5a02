"""BagReader: the run, the summaries and whole generations of an npc_ga bag."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ruamel.yaml import YAML
from ruamel.yaml.error import YAMLError

from npc_ga.errors import yaml_problem
from npc_ga.record import metadata as bagmeta
from npc_ga.record.errors import BagError, IncompatibleBag
from npc_ga.record.msgtypes import decode, get_npc_typestore
from npc_ga.record.rebuild import GenerationChain
from npc_ga.record.storage import McapStore, SqliteStore
from npc_ga.record.topics import (
    TOPIC_AUDIT,
    TOPIC_EVALUATIONS,
    TOPIC_GENERATIONS,
    TOPIC_GENOMES,
    TOPIC_PARENT_POOLS,
    TOPIC_ROBOT_DESCRIPTION,
    TOPIC_RUN,
    TOPIC_VALIDATION,
    TOPICS,
)


def validation_rank(v: dict) -> tuple:
    """Larger is better, of a recorded Validation: the nominal walk, then the pushed episodes walked,
    their mean reward, the training fitness, then the earlier leader (as `npc-ga select` ranks)."""
    return (v["nominal_walked"], v["walked"], v["mean_reward"], v["training_fitness"], -v["generation"])


@dataclass
class Generation:
    """One complete generation: its summary, genomes and evaluations (each sorted by individual)."""

    generation: int
    summary: dict
    genomes: list[dict] = field(default_factory=list)
    evaluations: list[dict] = field(default_factory=list)


@dataclass(frozen=True)
class RecordedIndividual:
    """One recorded individual: its genome, its evaluation (None if none was recorded) and its run."""

    generation: int
    individual: int
    genome: dict
    evaluation: dict | None
    run: dict | None  # the RunDescription of its run; None in a bag that holds none


def read_metadata(meta_file: Path) -> tuple[dict, int, str, list]:
    """Return (rosbag2_bagfile_information, version, storage id, file paths) of a metadata.yaml.

    Raises:
        BagError: in one line, naming the file and what is wrong with it.
    """

    def bad(problem: str):
        return BagError(meta_file, f"not a readable rosbag2 metadata file: {problem}")

    try:
        data = YAML(typ="safe").load(meta_file.read_text(encoding="utf8"))
    except OSError as exc:
        raise bad(exc.strerror or str(exc)) from None
    except UnicodeDecodeError as exc:
        raise bad(f"not UTF-8 text (byte {exc.start})") from None
    except YAMLError as exc:
        raise bad(f"not valid YAML ({yaml_problem(exc)})") from None
    info = data.get("rosbag2_bagfile_information") if isinstance(data, dict) else None
    if not isinstance(info, dict):
        raise bad("it holds no 'rosbag2_bagfile_information' mapping" + ("" if data else " (it is empty)"))
    try:
        version = int(info["version"])
        storage = str(info["storage_identifier"])
        files = list(info["relative_file_paths"])
    except KeyError as exc:
        raise bad(f"'rosbag2_bagfile_information' has no {exc.args[0]!r}") from None
    except (TypeError, ValueError) as exc:
        raise bad(f"a field has the wrong type ({exc})") from None
    return info, version, storage, files


def find_storage(path: Path) -> tuple[Path, dict | None]:
    """Return (storage file, rosbag2 metadata or None) of the bag at `path`."""
    if not path.exists():
        raise BagError(path, "does not exist")
    if path.is_file():
        if path.suffix in (".mcap", ".db3"):
            return path, None
        raise BagError(path, "not a bag: expected a bag directory, a .mcap or a .db3 file")
    meta_file = path / "metadata.yaml"
    if meta_file.exists():
        info, version, storage, files = read_metadata(meta_file)
        if version > bagmeta.ROSBAG2_VERSION:
            raise IncompatibleBag(
                meta_file, f"incompatible: rosbag2 metadata version {version}, this npc_ga reads <= 9"
            )
        if storage not in ("mcap", "sqlite3"):
            raise IncompatibleBag(
                meta_file, f"incompatible: storage {storage!r}, this npc_ga reads 'mcap' and 'sqlite3'"
            )
        if len(files) != 1:
            raise IncompatibleBag(meta_file, f"incompatible: {len(files)} storage files, npc_ga bags have exactly 1")
        if (info.get("compression_mode") or "").lower() == "file":
            raise IncompatibleBag(meta_file, "incompatible: file compression (npc_ga writes none or per chunk/message)")
        custom = info.get("custom_data") or {}
        if custom.get("format") == bagmeta.BAG_FORMAT:
            fmt = int(custom.get("format_version", 0))
            if fmt > bagmeta.BAG_FORMAT_VERSION:
                raise IncompatibleBag(
                    meta_file,
                    f"incompatible: npc_ga bag format {fmt}, this npc_ga {bagmeta.__version__} "
                    f"reads <= {bagmeta.BAG_FORMAT_VERSION}",
                )
        file = path / Path(files[0]).name
        if not file.exists():
            raise BagError(file, "missing: metadata.yaml lists it but it does not exist")
        return file, info
    found = sorted(list(path.glob("*.mcap")) + list(path.glob("*.db3")))
    if len(found) != 1:
        raise BagError(path, f"not a bag: no metadata.yaml and {len(found)} .mcap/.db3 files (expected 1)")
    return found[0], None


class BagReader:
    """Read an npc_ga bag: a directory written by BagWriter, or its .mcap / .db3 file alone.

    A bag left by a killed writer is read as it is: everything up to its last
    finished generation (`needs_repair` tells whether other tools need
    `repair_bag` first). Usable as a context manager.

    Raises:
        BagError: missing, not a bag, truncated, corrupt, foreign (no npc_ga
            topics) or incompatible (other message types or versions).
    """

    def __init__(self, path):
        self.path = Path(path)
        file, self.metadata = find_storage(self.path)
        mode = ((self.metadata or {}).get("compression_mode") or "").lower()
        if file.suffix == ".mcap" or (self.metadata or {}).get("storage_identifier") == "mcap":
            self._store = McapStore(file, self.path)
        else:
            self._store = SqliteStore(file, self.path, message_compression=(mode == "message"))
        try:
            self._check()
            # Every chunk is checked once at open, not only those a query reads: a command must not
            # report, export or replay a bag whose bytes changed elsewhere as if it were whole.
            self._store.verify()
            self._load()
        except BaseException:
            self._store.close()
            raise

    # -- opening -------------------------------------------------------------

    def _check(self) -> None:
        store = get_npc_typestore()
        digests = {}
        for t in (self.metadata or {}).get("topics_with_message_count", []) or []:
            md = t.get("topic_metadata", {})
            digests[md.get("name")] = (md.get("type_description_hash") or "", int(t.get("message_count", 0)))
        self.conns = {}
        for c in self._store.conns:
            spec = TOPICS.get(c.topic)
            if spec is None:
                continue
            if c.msgtype != spec.msgtype:
                raise BagError(
                    self.path, f"incompatible: topic {c.topic} has type {c.msgtype}, npc_ga expects {spec.msgtype}"
                )
            digest = c.digest or digests.get(c.topic, ("", 0))[0]
            expected = store.hash_rihs01(spec.msgtype)
            if digest and digest != expected and not spec.required:
                # a topic no reader needs (heartbeats) whose message grew: read the bag without it
                continue
            if digest and digest != expected:
                raise BagError(
                    self.path,
                    f"incompatible: {spec.msgtype} in the bag has type hash {digest}, this npc_ga's is {expected}"
                    " (the message definition changed)",
                )
            self.conns[c.topic] = c
        if not any(t in self.conns for t in (TOPIC_RUN, TOPIC_GENOMES, TOPIC_GENERATIONS)):
            found = sorted({c.topic for c in self._store.conns})
            raise BagError(self.path, f"foreign: no npc_ga topics in this bag (it holds {found or 'no topics'})")
        counts = self._store.counts()
        self.counts = {t: counts.get(c.id, 0) for t, c in self.conns.items()}
        for topic, (_, committed) in digests.items():
            if topic in self.conns and self.counts[topic] < committed:
                raise BagError(
                    self.path,
                    f"truncated or corrupt: metadata.yaml records {committed} messages on {topic}, "
                    f"the storage holds only {self.counts[topic]}",
                )
        custom = (self.metadata or {}).get("custom_data") or {}
        if isinstance(self._store, McapStore) and not self._store.clean and "committed_bytes" in custom:
            committed = int(custom["committed_bytes"])
            if self._store.readable_bytes < committed:
                raise BagError(
                    self._store.file,
                    f"truncated or corrupt: {self._store.readable_bytes} readable bytes, {committed} were committed "
                    f"({self._store.scan.problem})",
                )
        self.needs_repair = self.metadata is None or not self._store.clean or custom.get("closed") != "true"

    def _decode(self, data: bytes, topic: str) -> dict:
        try:
            return decode(data, TOPICS[topic].msgtype)
        except Exception as exc:  # noqa: BLE001 - any failure here means corrupt bytes
            raise BagError(self.path, f"corrupt message on {topic}: {type(exc).__name__}: {exc}") from None

    def _iter(self, topic, start=None, stop=None):
        for _, t, data in self._iter_topics((topic,), start, stop):
            yield t, data

    def _iter_topics(self, topics, start=None, stop=None):
        """Yield (topic, t, data) of several topics in one pass over the storage, in time order."""
        names = {self.conns[t].id: t for t in topics if t in self.conns}
        if not names:
            return
        for cid, t, data in self._store.messages(list(names), start, stop):
            yield names[cid], t, data

    def _load(self) -> None:
        self._runs = [self._decode(d, TOPIC_RUN) for _, d in self._iter(TOPIC_RUN)]
        by_gen: dict[int, tuple[int, dict]] = {}
        for t, d in self._iter(TOPIC_GENERATIONS):
            s = self._decode(d, TOPIC_GENERATIONS)
            by_gen[s["generation"]] = (t, s)  # a repeated summary: the later one wins
        self._summaries = {g: s for g, (_, s) in sorted(by_gen.items())}
        self._chain = None  # the GenerationChain of generations recorded as recipes, once one is read
        # generation g's messages are stamped after the previous summary and up to its own
        times = sorted((t, g) for g, (t, _) in by_gen.items())
        self._window = {}
        previous = None
        for t, g in times:
            self._window[g] = (None if previous is None else previous + 1, t + 1)
            previous = t

    # -- queries -------------------------------------------------------------

    def runs(self) -> list[dict]:
        """Return every RunDescription in the bag, in time order."""
        return list(self._runs)

    def run_description(self, run_id: str | None = None) -> dict:
        """Return the (first, or the one with `run_id`) RunDescription as a dict."""
        for run in self._runs:
            if run_id is None or run["run_id"] == run_id:
                return run
        what = "no run description" if run_id is None else f"no run description with run_id={run_id!r}"
        raise BagError(self.path, f"{what} (truncated before the run started?)")

    def last_run_description(self) -> dict:
        """Return the last RunDescription: the run that a resume chain's bag continues last.

        Raises:
            BagError: the bag has none.
        """
        if not self._runs:
            self.run_description()  # raises the BagError that says so
        return self._runs[-1]

    def summaries(self) -> list[dict]:
        """Return the GenerationSummary of every complete generation, ordered by generation."""
        return list(self._summaries.values())

    def complete_generations(self) -> list[int]:
        """Return the generations whose summary was written, ascending."""
        return list(self._summaries)

    def generation(self, g: int) -> Generation:
        """Return complete generation `g` with genomes ('forces' as (gene_count, body_count*3) float32)."""
        summary = self._summaries.get(g)
        if summary is None:
            have = self.complete_generations()
            span = f"{have[0]}..{have[-1]}" if have else "none"
            raise BagError(self.path, f"generation {g} is not complete in this bag (complete: {span})")
        start, stop = self._window[g]
        try:
            genomes, evaluations = self._collect(g, summary["run_id"], start, stop)
            if not genomes and start is not None:  # stamped outside the expected window: look everywhere
                genomes, evaluations = self._collect(g, summary["run_id"], None, None)
        except BagError as exc:
            raise BagError(exc.path, f"generation {g} is corrupt: {exc.problem}") from None
        return Generation(g, summary, genomes, evaluations)

    def individual(
        self, generation: int | None = None, individual: int | None = None, best: bool = False
    ) -> RecordedIndividual:
        """Return one recorded individual: the one named, or a best one.

        Args:
            generation: its generation; with best=True or without `individual`, the
                generation whose best is taken (None: the best of the whole run).
            individual: its index in `generation`.
            best: take the best individual (of `generation`, or of the run).

        Raises:
            BagError: the bag has no complete generation, or the one named is not there.
        """
        if not self._summaries:
            raise BagError(self.path, "holds no complete generation")
        if best or individual is None:
            validated = self.validated_best() if generation is None else None
            if validated is not None:
                # a controller run: its best is its best validated leader, not its luckiest
                generation, individual = validated["generation"], validated["individual"]
            else:
                pool = self.summaries() if generation is None else [self.generation(generation).summary]
                top = max(pool, key=lambda s: s["best_fitness"])
                generation, individual = top["generation"], top["best_individual"]
        elif generation is None:
            raise BagError(self.path, f"individual={individual} needs a generation")
        gen = self.generation(generation)
        genome = next((x for x in gen.genomes if x["individual"] == individual), None)
        if genome is None:
            raise BagError(
                self.path,
                f"individual {individual} is not in generation {generation} (it has {len(gen.genomes)} genomes)",
            )
        evaluation = next((x for x in gen.evaluations if x["individual"] == individual), None)
        run = next((r for r in self._runs if r["run_id"] == genome["run_id"]), None)
        return RecordedIndividual(generation, individual, genome, evaluation, run)

    def _collect(self, g, run_id, start, stop):
        genomes, evaluations, recipes = {}, {}, False
        # one pass over the window's chunks for all topics: each is decompressed once
        topics = (TOPIC_GENOMES, TOPIC_EVALUATIONS, TOPIC_PARENT_POOLS)
        for topic, _, data in self._iter_topics(topics, start, stop):
            m = self._decode(data, topic)
            if m["generation"] != g or m["run_id"] != run_id:
                continue
            if topic == TOPIC_EVALUATIONS:
                evaluations[m["individual"]] = m
                continue
            if topic == TOPIC_PARENT_POOLS:
                recipes = len(m["hashes"]) > 0  # recorded in place of the genomes (a live one has no hashes)
                continue
            width = m["body_count"] * 3 or 1  # body_count 0: a controller, one parameter per gene
            if m["forces"].size != m["gene_count"] * width:
                raise BagError(
                    self.path,
                    f"corrupt genome {g}/{m['individual']}: {m['forces'].size} forces for "
                    f"gene_count={m['gene_count']} x body_count={m['body_count']} x 3",
                )
            m["forces"] = m["forces"].reshape(m["gene_count"], width)
            m["parents"] = [int(p) for p in m["parents"]]
            genomes[m["individual"]] = m  # a re-sent genome: the later copy wins
        evaluations = [evaluations[i] for i in sorted(evaluations)]
        if recipes and not genomes:
            return self._recipe_chain().genomes(g, run_id, evaluations), evaluations
        return [genomes[i] for i in sorted(genomes)], evaluations

    def _recipe_chain(self) -> GenerationChain:
        """Return the chain that rebuilds generations recorded as recipes (record/rebuild.py)."""
        if self._chain is None:
            pools = {}
            for _, data in self._iter(TOPIC_PARENT_POOLS):
                m = self._decode(data, TOPIC_PARENT_POOLS)
                summary = self._summaries.get(m["generation"])
                if summary is not None and m["run_id"] == summary["run_id"] and len(m["hashes"]):
                    pools[m["generation"]] = m
            self._chain = GenerationChain(self.path, pools, self._recorded_genomes, self._run_of_generation)
        return self._chain

    def _recorded_genomes(self, g: int) -> list[dict]:
        """Return the genomes the bag holds in full of complete generation g (none if it has none)."""
        summary = self._summaries.get(g)
        if summary is None:
            return []
        start, stop = self._window[g]
        genomes, _ = self._collect(g, summary["run_id"], start, stop)
        return genomes

    def _run_of_generation(self, g: int) -> dict:
        summary = self._summaries.get(g)
        if summary is None:
            raise BagError(self.path, f"generation {g} is needed to rebuild a later one, and it is not complete here")
        return self.run_description(summary["run_id"])

    def evaluations(self):
        """Yield every recorded Evaluation as a dict, in time order (any generation, any run)."""
        for _, data in self._iter(TOPIC_EVALUATIONS):
            yield self._decode(data, TOPIC_EVALUATIONS)

    def audit_findings(self) -> list[dict]:
        """Return every recorded AuditFinding (answers the live audit found false) as dicts, in time order."""
        if TOPIC_AUDIT not in self.conns:
            return []  # a bag of an older run, or of a run whose audit found nothing
        return [self._decode(data, TOPIC_AUDIT) for _, data in self._iter(TOPIC_AUDIT)]

    def robot_description(self) -> str | None:
        """Return the URDF text of the robot the run simulated (the last recorded), or None for a bag
        recorded before runs carried one."""
        if TOPIC_ROBOT_DESCRIPTION not in self.conns:
            return None
        texts = [self._decode(data, TOPIC_ROBOT_DESCRIPTION)["data"] for _, data in self._iter(TOPIC_ROBOT_DESCRIPTION)]
        return texts[-1] if texts else None

    def validations(self) -> list[dict]:
        """Return every recorded Validation of a complete generation's leader, in time order, one per leader."""
        if TOPIC_VALIDATION not in self.conns:
            return []  # not a controller run, or one recorded before runs validated their leaders
        out = {}
        for _, data in self._iter(TOPIC_VALIDATION):
            v = self._decode(data, TOPIC_VALIDATION)
            if v["generation"] in self._summaries:
                out.setdefault((v["generation"], v["individual"]), v)
        return list(out.values())

    def validated_best(self) -> dict | None:
        """Return the best recorded Validation (`validation_rank`), or None if the bag has none."""
        validations = self.validations()
        return max(validations, key=validation_rank) if validations else None

    def messages(self, topics=None):
        """Yield (topic, msgtype, t_ns, cdr_bytes) of `topics` (default: all npc_ga topics) in time order."""
        if topics is None:
            conns = list(self.conns.values())
        else:
            missing = [t for t in topics if t not in self.conns]
            if missing:
                raise BagError(self.path, f"topics {missing} are not in this bag (it has {sorted(self.conns)})")
            conns = [self.conns[t] for t in topics]
        by_id = {c.id: c for c in conns}
        for cid, t, data in self._store.messages(list(by_id)):
            c = by_id[cid]
            yield c.topic, c.msgtype, t, data

    @property
    def storage(self) -> str:
        """'mcap' or 'sqlite3'."""
        return self._store.storage

    def close(self) -> None:
        """Release the storage file."""
        self._store.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
