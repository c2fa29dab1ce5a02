# An answer that the coordinator's own simulation of its genome does not reproduce
# (topic /npc_ga/audit). An episode is a pure function of (config, genome, growth
# seed, generation, episode), so a differing answer was not computed by this
# physics from this genome: a lying worker, a different build, or a forgery under
# a worker's name. The run uses `found`, never `claimed`.

string run_id                 # run of the audited answer
uint32 generation             # its generation
uint32 individual             # its individual
uint32 episode                # its episode task (0 where genomes run all their episodes)
string worker                 # the worker whose name the answer carries
string reason                 # why it was checked: 'best' (a new best of the run), 'failed' (NaN),
                              # 'sample', 'untrusted' (its worker sent a false answer before), or
                              # 'check' (it was a second worker's answer, checking another's)
Evaluation claimed            # the answer as received
Evaluation found              # the coordinator's simulation of the same task
builtin_interfaces/Time stamp
