# A quick demonstration run (`make demo`): the paper's GA and NPC on a smaller
# population, for a few seconds. Same form as every npc_ga config: a ROS 2
# parameter file, usable as `--ros-args --params-file config/demo.yaml`.
/**:
  ros__parameters:
    seed: 2021
    genome:
      encoding: int          # whole-number forces in [-100, 100] N (the paper's range)
      low: -100.0
      high: 100.0
    sim:
      actuation: external_force
      max_genes: 250         # at most 5 s of simulated time per episode
    ga:
      population_size: 40
      initial_genes: 50
      keep_best: 0.4
      keep_random: 0.1
      crossover: {name: base, rate: 0.4}
      mutation: {name: reset, rate: 0.04}
      target_fitness: 60.0
      max_generations: 30
    coordinator:
      in_flight_per_worker: 12 # genomes queued per worker
      batch_size: 6          # genomes per message (0: half the window)
      bag_dir: runs
      storage: mcap
