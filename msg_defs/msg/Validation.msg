# A controller run's generation leader run on held-out episodes (topic /npc_ga/validation).
# A leader's training fitness is the mean over the episodes its generation drew, the
# same for every individual of that generation: a lucky draw can crown a controller
# that falls on others. The coordinator runs each leader whose training fitness ranks
# among the run's controller.validate_top best on the nominal episode and on
# controller.validate_episodes pushed episodes of a stream neither training nor
# `npc-ga gait --trials` uses, the same for every leader. The run's best is the
# leader with the best validation (nominal walked, then episodes walked, then their
# mean reward, then training fitness).

string run_id
uint32 generation             # the leader's generation
uint32 individual             # its individual
float64 training_fitness      # its fitness on its generation's training episodes
float64 nominal_seconds       # length of the nominal episode (no noise, no push)
bool nominal_walked           # it walked the whole nominal episode (no fall, >= half the target speed)
float64 nominal_distance      # m, forward, on the nominal episode
float64 nominal_time          # s the nominal episode lasted (nominal_seconds unless it fell)
uint32 episodes               # pushed validation episodes
uint32 walked                 # of them, the ones it walked to their end
float64 mean_reward           # its mean reward over the pushed validation episodes
float64 sim_time              # s simulated to validate it (the validation's cost)
builtin_interfaces/Time stamp
