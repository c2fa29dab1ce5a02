# Genomes for one worker as recipes (topic /npc_ga/worker/<name>/recipes), in
# runs with coordinator.genomes_on_wire: recipes. A recipe names a genome of a
# generation that the worker rebuilds from its ParentPool; the hash checks the
# rebuild, and a genome whose rebuild differs is refused, never simulated.

string run_id                 # run of the genomes
uint32 generation             # their generation
uint32[] individuals          # each genome's index in its generation
uint32[] attempts             # per genome: its attempt, as in Genome.attempt
uint32[] episodes             # empty: each genome runs all of its run's episodes; else the one
                              # episode task of each (coordinator.episode_tasks)
uint64[] hashes               # per genome: the 64-bit hash of its genes (npc_ga/ga/genome_hash.py)
uint64 nonce                  # authenticated runs (npc_ga/nodes/auth.py): above the sender's last; 0 in an open run
uint8[] mac                   # HMAC-SHA256 of the serialized message up to this field; empty in an open run
