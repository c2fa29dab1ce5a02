# `make demo`: config/walk.yaml on a 3-minute budget, with a seed whose first 20 s
# walker comes within its first minute on 2 workers; then `make demo` renders the
# run's best validated controller (python -m npc_ga.demo). Every setting below is
# walk.yaml's but the seed and the wall time.
#
#     make demo        # or: python -m npc_ga.demo --config config/demo_walk.yaml --workers 2
/**:
  ros__parameters:
    seed: 77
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
      optimizer: cmaes
      population_size: 24      # CMA-ES's lambda
      initial_genes: 23        # the simbicon family's parameter count
      cma_sigma: 0.25
      cma_batch: 64            # the search starts at the best of 64 random controllers
      cma_stall: 1000          # no restarts: a walker found is refined, not thrown away
      target_fitness: null
      max_generations: 150
      wall_time: 180.0         # s: 3 minutes
    coordinator:
      in_flight_per_worker: 4  # long episodes: a short queue keeps a generation's tail short
      batch_size: 1
      bag_dir: runs
