# A worker's result for one genome (topic /npc_ga/evaluations).

string run_id                 # run of the evaluated genome
uint32 generation             # generation of the evaluated genome
uint32 individual             # index of the evaluated genome in its generation
string worker                 # name of the worker that simulated it
uint32 attempt                # attempt number copied from the Genome
float64 fitness               # R = L * T (the paper's eq. 18)
float64 distance              # L: forward pelvis displacement in m before the fall, clamped at 0
uint32 steps                  # T: control steps of 0.02 s survived
uint32 genes_appended         # random genes appended after the genome ran out (regenerated from growth_seed)
string end_reason             # 'fall', 'flight', 'unstable' or 'max_length'
float64 sim_time              # simulated seconds
float64 wall_time             # seconds the worker spent simulating
