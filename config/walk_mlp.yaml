# Evolve the neural-network policy (controller.family 'mlp', npc_ga/sim/controller/mlp.py):
# config/walk.yaml's reward, pushes and 15-minute budget on 2 training episodes of 6 s
# (walk_ep6.yaml's), with a network of 252 weights in place of SIMBICON's 23
# parameters, searched by CMA-ES from the zero network (every gene 0.5). Results:
# docs/WALKING.md, "The neural-network family".
#
#     npc-ga evolve --config config/walk_mlp.yaml --workers 2
#     npc-ga gait runs/<run id> --best --seconds 20 --trials 10
/**:
  ros__parameters:
    seed: 2
    genome:
      kind: controller         # 252 network parameters, each a gene in [0, 1] of its documented range
    sim:
      max_airborne_time: 0.2   # s with no foot down ends an episode as flight
    controller:
      family: mlp
      episodes: 2              # N of E(b): the fitness is the mean over 2 episodes per generation
      episode_time: 6.0        # s of a training episode (it ends earlier at a fall)
      physics_dt: 0.005        # s per DART step, as config/walk.yaml
      control_dt: 0.02         # s between policy steps, the paper's 0.02 s
      target_speed: 1.0        # m/s the reward tracks
      push_impulse: 20.0       # N s, one push on the torso per training episode (100 N for 0.2 s) ...
      push_from_generation: 25 # ... from this generation on (first learn to walk) ...
      push_ramp_generations: 20 # ... growing to its full impulse over 20 generations
    ga:
      optimizer: cmaes
      population_size: 24      # CMA-ES's lambda
      initial_genes: 252       # the mlp family's parameter count
      cma_sigma: 0.1           # 0.2 in weight units: a random network of weights of +-1 only flails
      cma_mean: center         # the search starts at the zero network, the standing servo
      cma_stall: 1000          # no restarts: a walker found is refined, not thrown away
      target_fitness: null
      max_generations: 5000    # the wall time binds: short episodes make many generations
      wall_time: 900.0         # s: the walking target's budget of 15 minutes
    coordinator:
      in_flight_per_worker: 4  # long episodes: a short queue keeps a generation's tail short
      batch_size: 1
      bag_dir: runs
