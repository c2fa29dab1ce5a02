# Every parameter of the paper (Vynogradov, Shumova, Biloborodova 2021; summary in
# docs and ../shared/paper/SUMMARY.md), each with where the paper states it.
# Series 1 ran 11,458 generations, series 2 4,377: pass ga.max_generations with
# -p or `npc-ga evolve --config config/paper.yaml` after editing max_generations.
/**:
  ros__parameters:
    seed: 1
    genome:
      encoding: int          # "a random force in [-100, 100] for each of x, y, z" (Genome section)
      low: -100.0
      high: 100.0
      bodies: 12             # "12 rigid bodies" (experiment setup)
    sim:
      actuation: external_force   # forces on every body (eqs. 13-17)
      control_dt: 0.02       # "integration time step 0.02 s"; one gene per step
      physics_dt: 0.02
      total_mass: 60.0       # "total mass 60 kg"
      friction: 10.0         # "friction coefficient 10"
      gravity: -9.81         # "normal gravity"
      linear_drag: 0.0       # "no linear drag"
      joint_damping: 0.5     # stands for "angular drag 0.05": Unity's per-body decay rate has no
                             # DART equivalent; 0.05 x inertia blows up under random forces (docs/sim.md)
      max_genes: 500         # genomes grow while the NPC stands (dynamic length); the best had 197
    ga:
      population_size: 100   # "population 100"
      initial_genes: 50
      keep_best: 0.4         # "the 40 % best individuals are kept"
      keep_random: 0.1       # "and 10 % are picked at random from the rest"
      selection: {name: roulette}          # eq. 19, Pr_i = R_i / sum R
      crossover: {name: base, rate: 0.4}   # base chromosome of the most frequent values; rate 10-40 %
      mutation: {name: reset, rate: 0.04}  # rate 4-20 %
      target_fitness: 60.0   # "until the fitness reaches 60"
      max_generations: 4377  # series 2; series 1 ran 11458
    coordinator:
      bag_dir: runs
      storage: mcap
