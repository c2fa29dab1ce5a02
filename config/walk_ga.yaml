# config/walk.yaml with the paper's GA operators in place of CMA-ES, on the same
# budget (15 minutes, 150 generations of 24): the comparison of docs/WALKING.md.
#
#     npc-ga evolve --config config/walk_ga.yaml --workers 2
/**:
  ros__parameters:
    seed: 2
    genome:
      kind: controller         # 23 policy parameters, each a gene in [0, 1] of its documented range
    sim:
      max_airborne_time: 0.2   # s with no foot down ends an episode as flight
    controller:
      family: simbicon
      episodes: 2              # N of E(b): the fitness is the mean over 2 episodes per generation
      episode_time: 10.0       # s of a training episode (it ends earlier at a fall), as long as a trial
      physics_dt: 0.005        # s per DART step; stable for this policy (bench/experiments/controller_dt.py)
      control_dt: 0.02         # s between policy steps, the paper's 0.02 s
      target_speed: 1.0        # m/s the reward tracks
      push_impulse: 20.0       # N s, one push on the torso per training episode (100 N for 0.2 s) ...
      push_from_generation: 25 # ... from this generation on (first learn to walk) ...
      push_ramp_generations: 20 # ... growing to its full impulse over 20 generations
    ga:
      optimizer: ga
      population_size: 24      # as CMA-ES's lambda in config/walk.yaml
      initial_genes: 23        # the simbicon family's parameter count
      keep_best: 0.4           # the paper's selection: the best 40 % ...
      keep_random: 0.1         # ... and 10 % of the others at random
      selection: {name: roulette}                  # the paper's eq. 19 (negative fitness weighs 0)
      crossover: {name: uniform, rate: 0.7}        # on the float genes
      mutation: {name: gaussian, rate: 0.2, sigma: 0.1}  # per gene, clipped to [0, 1]
      elitism: 2               # the two best kept unchanged
      target_fitness: null
      max_generations: 150
      wall_time: 900.0         # s: the walking target's budget of 15 minutes
    coordinator:
      in_flight_per_worker: 4  # long episodes: a short queue keeps a generation's tail short
      batch_size: 1
      bag_dir: runs
