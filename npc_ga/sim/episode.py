"""Run episodes: one kept DART world per simulator, reset to the standing pose each time."""

from __future__ import annotations

import time

import dartpy as dart
import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.genes import GeneSpec
from npc_ga.sim import model
from npc_ga.sim.config import SimConfig
from npc_ga.sim.recorder import PoseRecorder
from npc_ga.sim.result import EndReason, EpisodeResult

# |q| above this (metres / radians) is a blown-up state, like a huge velocity.
MAX_POSITION_NORM = 1e4
_F32, _F64 = np.dtype(np.float32), np.dtype(np.float64)
_FAST_DTYPES = frozenset((_F32, _F64, np.dtype(np.int8), np.dtype(np.int16)))  # the GA's genome dtypes


def _new_detector():
    """Return a fresh FCL collision detector.

    FCL keeps state between episodes (its broadphase tree), so a reset world with
    the old detector is not bit-identical to a fresh one; a new detector per
    episode is (docs/sim.md, "Determinism"), costs ~0.1 ms, and FCL is the fastest
    detector for boxes.
    """
    return dart.collision.FCLCollisionDetector()


class Simulator:
    """The biped in its world; evaluate genomes one episode at a time.

    Build one per process and reuse it: building costs a millisecond, a reset
    microseconds, and episodes do not influence each other (each is a pure
    function of config, genome and growth seed).
    """

    def __init__(self, cfg: SimConfig | None = None, gene_spec: GeneSpec | None = None):
        """Build the world.

        Args:
            cfg: the simulator settings; SimConfig() if None.
            gene_spec: gene shape and range; GeneSpec() if None. Must have 12 bodies.

        Raises:
            ConfigError: cfg or gene_spec are of the wrong type, or gene_spec.bodies != 12.
        """
        cfg = SimConfig() if cfg is None else cfg
        gene_spec = GeneSpec() if gene_spec is None else gene_spec
        if not isinstance(cfg, SimConfig):
            raise ConfigError("sim", type(cfg).__name__, "a SimConfig")
        if not isinstance(gene_spec, GeneSpec):
            raise ConfigError("genome", type(gene_spec).__name__, "a GeneSpec")
        if gene_spec.bodies != len(model.BODY_NAMES):
            raise ConfigError("genome.bodies", gene_spec.bodies, f"{len(model.BODY_NAMES)} (the biped's bodies)")
        self.cfg = cfg
        self.gene_spec = gene_spec
        self._skel, coms = model.build_biped(cfg)
        self._ground = model.build_ground(cfg)
        self._world = dart.simulation.World()
        self._world.setTimeStep(cfg.physics_dt)
        self._world.setGravity(np.array([0.0, 0.0, cfg.gravity]))
        self._world.addSkeleton(self._skel)
        self._world.addSkeleton(self._ground)
        self._q0 = model.standing_positions(self._skel, coms)
        self._v0 = np.zeros(self._skel.getNumDofs())
        self._nodes = [self._skel.getBodyNode(name) for name in model.BODY_NAMES]
        self._feet = [self._skel.getBodyNode(n) for n in model.FOOT_BODIES]
        # Contacts come back as a set of BodyNode wrappers, compared by identity:
        # dartpy hands out the same wrapper object for a BodyNode while one is alive,
        # so these references (the ground's too, or it gets a new one every step) matter.
        self._fall_set = frozenset(self._skel.getBodyNode(n) for n in model.FALL_BODIES)
        self._ground_nodes = [self._ground.getBodyNode(i) for i in range(self._ground.getNumBodyNodes())]
        self._dof_names = tuple(self._skel.getDof(i).getName() for i in range(self._skel.getNumDofs()))
        self._torque_map = self._build_torque_map()
        # _prepare's shortcut repeats GeneSpec.validate: only for GeneSpec's own validate
        self._fast_validate = type(gene_spec).validate is GeneSpec.validate

    @property
    def max_genes(self) -> int:
        """Maximum episode length in control steps; a longer genome is refused."""
        return self.cfg.max_genes

    @property
    def dof_names(self) -> tuple:
        """Names of the skeleton's generalized coordinates, in DART's order."""
        return self._dof_names

    @property
    def skeleton(self) -> dart.dynamics.Skeleton:
        """The biped skeleton (for baselines and inspection; do not modify)."""
        return self._skel

    @property
    def world(self) -> dart.simulation.World:
        """The kept world (for baselines and inspection; do not modify)."""
        return self._world

    def torque_mapping(self) -> list[tuple[int, str, float]]:
        """List (gene value index, DoF name, N*m at value 100) of 'joint_torque' mode."""
        cols, dofs, scale = self._torque_map
        return [(int(c), self._dof_names[d], float(s) * 100.0) for c, d, s in zip(cols, dofs, scale)]

    def _build_torque_map(self):
        """Map gene values to DoFs: body i's values (3i, 3i+1, 3i+2) drive its parent joint's DoFs in order."""
        cols, dofs, scale = [], [], []
        for i, spec in enumerate(model.BODY_SPECS):
            if spec.torque_group is None:
                continue  # the root: no actuator, its 3 values are unused
            first = self._skel.getDof(spec.dof_names[0]).getIndexInSkeleton()
            limit = self.cfg.torque_limit(spec.torque_group)
            for k in range(len(spec.dof_names)):
                cols.append(3 * i + k)
                dofs.append(first + k)
                scale.append(limit / 100.0)  # gene value 100 is the full torque
        return np.array(cols), np.array(dofs), np.array(scale)

    def reset(self) -> None:
        """Put the world back into the standing pose at time 0, bit for bit."""
        world, skel = self._world, self._skel
        world.reset()
        world.setTime(0.0)
        skel.setPositions(self._q0)
        skel.setVelocities(self._v0)
        skel.resetAccelerations()
        skel.clearExternalForces()
        skel.clearInternalForces()
        skel.resetCommands()
        skel.clearConstraintImpulses()
        world.setCollisionDetector(_new_detector())

    def _prepare(self, genome) -> np.ndarray:
        """Return the genome as (n, 36) float64 rows for DART, or raise ConfigError.

        Fast path for the common case, an array of the right shape in a dtype the GA
        hands out (float32, or int8/int16 for the int encoding) or float64: cast to
        float32 as GeneSpec.validate does (a no-op but for float64), then one min and
        one max (NaN makes both range tests fail). Anything else, or any doubt, goes
        through GeneSpec.validate, which names the fault.
        """
        spec = self.gene_spec
        if (
            self._fast_validate
            and type(genome) is np.ndarray
            and genome.dtype in _FAST_DTYPES
            and (genome.ndim == 2 or genome.ndim == 3)
            and 1 <= len(genome) <= self.cfg.max_genes
            and genome.size == len(genome) * spec.size
            and (genome.ndim == 2 or genome.shape[1:] == (spec.bodies, 3))
        ):
            arr = genome.astype(_F32, copy=False) if genome.dtype == _F64 else genome
            if spec.low <= arr.min() and arr.max() <= spec.high:
                return arr.astype(_F64)
        genes = spec.validate(genome)
        if len(genes) > self.cfg.max_genes:
            raise ConfigError("genome.shape", tuple(genes.shape), f"at most sim.max_genes={self.cfg.max_genes} genes")
        return genes.astype(_F64)

    def evaluate(self, genome, growth_seed: int = 0, record: bool = False, generation: int = 0) -> EpisodeResult:
        """Simulate one episode of `genome` from the standing pose.

        Args:
            genome: (n, 36) or (n, 12, 3) gene values, one gene per control step,
                1 <= n <= max_genes, every value finite and within the GeneSpec range.
            growth_seed: seed of the genes appended once the genome runs out
                (GeneSpec.growth_stream); an integer >= 0.
            record: also return the trajectory of every body.
            generation: unused: an episode of forces has no randomized conditions
                (the controller kind's BehaviourSimulator draws them per generation).

        Returns:
            The episode's result.

        Raises:
            ConfigError: the genome or the seed is invalid; nothing was simulated.
        """
        genes = self._prepare(genome)
        if isinstance(growth_seed, bool) or not isinstance(growth_seed, (int, np.integer)) or growth_seed < 0:
            raise ConfigError("growth_seed", growth_seed, "an integer >= 0")
        start = time.perf_counter()
        self.reset()
        return self._run(genes, int(growth_seed), record, start)

    def _genes(self, genes: np.ndarray, growth_seed: int):
        """Yield the control steps' genes as (bodies, 3) float64 rows: the genome, then growth, up to max_genes."""
        rows = genes.reshape(len(genes), len(self._nodes), 3)
        yield from rows
        if len(rows) < self.cfg.max_genes:
            shape = rows.shape[1:]
            for _, gene in zip(range(self.cfg.max_genes - len(rows)), self.gene_spec.growth_stream(growth_seed)):
                yield gene.astype(np.float64).reshape(shape)

    def _run(self, genes: np.ndarray, growth_seed: int, record: bool, start: float) -> EpisodeResult:
        # This loop runs once per control step of every episode of a run: a line in
        # it costs 0.1-1 % of the simulator's speed (bench/sim_throughput.py).
        # Hence locals for everything, numbers as Python floats, and the steps
        # survived and distance read off the loop index and the last q afterwards.
        cfg = self.cfg
        world, skel = self._world, self._skel
        step = world.step
        substeps = range(cfg.substeps)
        nodes = self._nodes
        foot_l, foot_r = self._feet
        fall_nodes = self._fall_set
        get_positions, get_velocities = skel.getPositions, skel.getVelocities
        last_collisions = world.getLastCollisionResult
        external = cfg.actuation == "external_force"
        cols, dofs, scale = self._torque_map
        tau = np.zeros(skel.getNumDofs())
        max_speed2 = cfg.max_speed**2
        max_pos2 = MAX_POSITION_NORM**2
        fall_height = cfg.fall_height
        flight_height = model.STANDING_PELVIS_HEIGHT + cfg.flight_margin
        airborne_limit = cfg.max_airborne_time / cfg.control_dt
        recorder = PoseRecorder(world, skel, self._nodes, self._dof_names) if record else None
        if record:
            recorder.take()

        end = EndReason.MAX_LENGTH
        t = -1
        last_q = ground_q = self._q0  # q after the last survived step / the last one with a foot down
        ground_t = -1  # index of the last survived step with a foot on the ground
        airborne = 0
        for t, gene in enumerate(self._genes(genes, growth_seed)):
            if external:
                # DART stores an external force in the body's frame, converted when it
                # is set, and step() clears it: set it again before every physics step
                # so that it stays a world-frame force while the body turns.
                for _ in substeps:
                    for node, force in zip(nodes, gene):
                        node.setExtForce(force)
                    step(False)
            else:
                # joint forces are in joint coordinates: step(False) keeps them for all substeps
                tau[dofs] = gene.reshape(-1)[cols] * scale
                skel.setForces(tau)
                for _ in substeps:
                    step(False)
            q = get_positions()
            v = get_velocities()
            # NaN fails both comparisons; DART may also hide NaN behind huge values
            if not (v.dot(v) < max_speed2 and q.dot(q) < max_pos2):
                end = EndReason.UNSTABLE
                break
            if record:
                recorder.take()
            z = q.item(5)
            # one call for every body in contact, instead of one call per body asked about
            touching = last_collisions().getCollidingBodyNodes()
            if z < fall_height or not fall_nodes.isdisjoint(touching):
                end = EndReason.FALL
                break
            if z > flight_height:
                end = EndReason.FLIGHT
                break
            if foot_l in touching or foot_r in touching:
                airborne = 0
                ground_t, ground_q = t, q
            else:
                airborne += 1
                if airborne > airborne_limit:
                    # Held up by forces, or falling with the legs folded? A body that
                    # sank more than half as far as a free fall would have is falling.
                    air_time = airborne * cfg.control_dt
                    sunk = ground_q.item(5) - z
                    end = EndReason.FALL if sunk > 0.25 * abs(cfg.gravity) * air_time * air_time else EndReason.FLIGHT
                    break
            last_q = q

        simulated = t + 1
        if end is EndReason.MAX_LENGTH:
            survived = simulated
        elif end is EndReason.FLIGHT or airborne > airborne_limit:
            # the airborne part never scores: count up to the last step on the ground
            survived, last_q = ground_t + 1, ground_q
        else:
            survived = t  # the step in which the ending was seen does not count
        distance = max(0.0, last_q.item(3) - self._q0.item(3))
        if end is EndReason.UNSTABLE:
            fitness = 0.0
        else:
            fitness = distance * survived if cfg.fitness == "distance_x_steps" else distance
        trajectory = recorder.trajectory() if record else None
        return EpisodeResult(
            fitness=fitness,
            distance=distance,
            steps=survived,
            end_reason=end,
            genes_appended=max(0, simulated - len(genes)),
            sim_time=simulated * cfg.control_dt,
            wall_time=time.perf_counter() - start,
            trajectory=trajectory,
        )
