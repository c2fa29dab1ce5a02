# An ablation of series 2 at its full-length settings (config/paper_series2_full.yaml,
# seed 1) with one change: the best individual of each generation kept unchanged (ga.elitism 1;
# the paper names no elitism).
# 1,000 generations, beside the first 1,000 of the full run (docs/RESULTS.md,
# "The series at full length", "Ablations"). About 20 minutes on 2 workers.
# Every parameter of the paper, each with where the paper states it:
#   Vynogradov V.V., Shumova L.O., Biloborodova T.O., "Behavior model of an
#   intelligent agent based on a genetic algorithm", Herald of NTU "KhPI",
#   Informatics and Modeling, 2021, No. 2 (6), pp. 70-88 (Ukrainian;
#   summary: docs/paper.md). Sections are named as in the paper:
#   [NPC behaviour model] "Модель поведінки NPC"
#   [NPC parameters]      "Експеримент. Параметри моделі NPC"
#   [GA parameters]       "Параметри роботи генетичного алгоритму"
#   [Results]             "Результати експерименту" (series 1 and 2, Tables 1 and 2)
# Keys marked "(ours)" are not in the paper: the value is this project's choice.
# The two series as runnable files: config/paper_series1.yaml (11,458 generations)
# and config/paper_series2.yaml (4,377); results in docs/RESULTS.md.
/**:
  ros__parameters:
    seed: 1                  # (ours) the paper's runs are not seeded
    genome:
      encoding: int          # (ours) whole-number forces, so "the most frequent value" is defined
      low: -100.0            # [NPC behaviour model] "a random force in [-100, 100]" for each of x, y, z
      high: 100.0
      bodies: 12             # 12 rigid bodies (the paper's Fig. 2 model; docs/paper.md); one gene =
                             # the forces of all bodies at one time step, 12 x 3 values
    sim:
      actuation: external_force  # [NPC behaviour model] forces on every rigid body along x, y, z
                                 # (eqs. 13-17, F = m a, I = F dt); joint_torque is our alternative
      control_dt: 0.02       # [NPC parameters] "integration time step 0.02 s"; one gene per step
      physics_dt: 0.02       # [NPC parameters] the same 0.02 s for the physics step (default 0.01)
      total_mass: 60.0       # [NPC parameters] "total mass of the NPC object is 60 kg"
      friction: 10.0         # [NPC parameters] "friction coefficient 10"
      gravity: -9.81         # [NPC parameters] "normal gravity"
      linear_drag: 0.0       # [NPC parameters] no drag while it moves (translates)
      joint_damping: 0.5     # [NPC parameters] stands for "angular drag 0.05" (drag while it turns):
                             # Unity's per-body decay rate has no DART equivalent; 0.05 x inertia
                             # blows up under random forces, 0.5 N m s/rad does not (docs/sim.md)
      max_genes: 500         # [GA parameters]/[Fig. 1] gene list of dynamic length, "limited only by
                             # memory": genomes grow while the NPC stands; (ours) capped at 10 s
      fall_height: 0.55      # [GA parameters] the fall ends an episode: the torso touches the
                             # ground, or "certain parameters of the z axis" (pelvis below 0.55 m)
    ga:
      population_size: 100   # [GA parameters] "initial population of 100 objects"
      initial_genes: 50      # (ours) genes of a new random individual: 1 s at 0.02 s
      keep_best: 0.4         # [GA parameters] "40 % of the objects with the highest fitness"
      keep_random: 0.1       # [GA parameters] "and 10 % are chosen at random from the others"
      selection: {name: roulette}          # [NPC behaviour model] eq. 19, Pr_i = R_i / sum R
                                           # (fitness R = L * T, eq. 18, computed by sim)
      crossover: {name: base, rate: 0.4}   # [GA parameters] the most frequent parameters of the
                                           # selected form a base chromosome crossed with the others;
                                           # rate "from 10 % to 40 %": 0.4 here
      mutation: {name: reset, rate: 0.04}  # [GA parameters] mutation rate "from 4 % to 20 %": 0.04
                                           # here, per value (the paper does not say per what)
      elitism: 1             # (ours) the ablation: the best individual is kept unchanged
      target_fitness: null   # (ours) no stop at 60: the paper never reached it and ran its full count
      max_generations: 1000  # (ours) the ablation's length: the first 1,000 of series 2's 4,377
    coordinator:
      time_scale: 0.0        # [NPC parameters] time scale 1.0 to 3.0 ([Results]: series 1 at 2.0,
                             # series 2 at 1.0). Here it only paces the workers and never changes a
                             # result (docs/RESULTS.md), so 0 = unpaced
      bag_dir: runs
      storage: mcap
