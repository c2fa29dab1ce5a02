# Evolve a walking controller for the Unitree G1 from its own robot description
# (example-robot-data's g1_29dof_rev_1_0.urdf): the 'biped' family drives it
# through its inferred biped map (docs/models.md), searched by CMA-ES from
# random parameters.
#
#     npc-ga model package://example-robot-data/robots/g1_description/urdf/g1_29dof_rev_1_0.urdf
#     npc-ga evolve --config config/walk_g1.yaml --workers 2
#     npc-ga gait runs/<run id> --best --seconds 20 --trials 10
/**:
  ros__parameters:
    seed: 1
    genome:
      kind: controller
    model:
      urdf: package://example-robot-data/robots/g1_description/urdf/g1_29dof_rev_1_0.urdf
      # waist, arms and hands held at their rest pose: 12 leg joints and the root walk
      lock: ["waist_.*", ".*_shoulder_.*", ".*_elbow_joint", ".*_wrist_.*"]
      collision: feet          # only the 4 sole spheres of each foot touch the ground
    sim:
      friction: 1.0            # rubber soles on a floor
    controller:
      family: biped
      episodes: 1              # one 20 s episode per candidate
      episode_time: 20.0
      physics_dt: 0.002        # s; stable for the G1's light ankle links
      control_dt: 0.002        # the policy acts at every physics step
      push_impulse: 20.0       # N s per 60 kg (12.4 N s on the G1), for the held-out trials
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
