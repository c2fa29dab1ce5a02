# One individual sent by the coordinator to one worker (topic /npc_ga/worker/<name>/genomes).

string run_id                 # run this genome belongs to; workers drop foreign runs
uint32 generation             # generation index, 0 = the initial population
uint32 individual             # index of the individual within its generation
string worker                 # name of the worker that must evaluate it
uint32 attempt                # 0 on first dispatch, +1 each time it is re-sent after a worker went silent
uint32 gene_count             # genes (control steps of 0.02 s) in this genome
uint32 body_count             # bodies per gene; forces has gene_count * body_count * 3 values
uint64 growth_seed            # seed of the genes appended if the NPC outlives its genome
float32[] forces              # row-major (gene, body, axis): N in external_force mode, scaled torques in joint_torque mode
int32[] parents               # indices of the parents in the previous generation (empty for generation 0)
string origin                 # how it was made, e.g. 'random', 'elite', 'base_chromosome+mutate_reset'
