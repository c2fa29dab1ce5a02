# Evolve a walking controller for a human model from its own robot description
# (example-robot-data's human.urdf, built y-up: the map turns it z-up): the 'biped' family drives it
# through its inferred biped map (docs/models.md), searched by CMA-ES from
# random parameters.
#
#     npc-ga model package://example-robot-data/robots/human_description/robots/human.urdf
#     npc-ga evolve --config config/walk_human.yaml --workers 2
#     npc-ga gait runs/<run id> --best --seconds 20 --trials 10
/**:
  ros__parameters:
    seed: 1
    genome:
      kind: controller
    model:
      urdf: package://example-robot-data/robots/human_description/robots/human.urdf
      # every joint but the hips, knees and ankles held at its rest pose: 12 leg joints walk
      lock: ["(?!(left|right)_(hip|knee|ankle)_).*"]
      collision: feet          # the feet have no collision geometry: their visual meshes' boxes
    sim:
      friction: 1.0            # rubber soles on a floor
    controller:
      family: biped
      episodes: 1              # one 20 s episode per candidate
      episode_time: 20.0
      physics_dt: 0.002        # s; stable for the human model's light feet
      control_dt: 0.002        # the policy acts at every physics step
      push_impulse: 20.0       # N s per 60 kg (24.9 N s on the 74.7 kg model), for the held-out trials
      push_from_generation: 1000000  # training episodes have no push
      friction_low: 0.8
      friction_high: 1.2
    ga:
      optimizer: cmaes
      population_size: 14      # CMA-ES's lambda
      initial_genes: 24        # the biped family's parameter count
      cma_sigma: 0.25
      cma_batch: 0             # the search starts at one random mean
      cma_stall: 50            # a restart after 50 generations (700 episodes) without gain
      target_fitness: null
      max_generations: 1000
      wall_time: 600.0         # s: the walking target's budget of 10 minutes
    coordinator:
      in_flight_per_worker: 2  # long episodes: a short queue keeps a generation's tail short
      batch_size: 1
      bag_dir: runs
