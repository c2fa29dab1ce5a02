# One evolution run, published latched (transient local) on /npc_ga/run so that a
# worker that joins late configures its simulator exactly like the others.

string run_id                 # unique id of this run (hex); every other message carries it
uint64 seed                   # the run seed: every random draw derives from it
string config_json            # the full validated run config (genome, sim, ga, coordinator) as JSON
string parent_run_id          # the run this one resumes, '' for a fresh run
uint32 start_generation       # first generation this run evaluates (0, or where a resume starts)
uint32 body_count             # rigid bodies of the NPC (12 in the paper)
uint32 gene_size              # values per gene: body_count * 3
string npc_ga_version         # version of the npc_ga package that wrote it
builtin_interfaces/Time stamp # wall-clock time the run started
