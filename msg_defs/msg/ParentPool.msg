# What a generation is bred from (topic /npc_ga/parent_pools, and a worker's
# /npc_ga/worker/<name>/parent_pools on request): with the run seed, a worker
# rebuilds every genome of the generation with the engine's own operators
# (npc_ga/ga/breed.py), so that each then travels as a recipe (RecipeBatch).
# A bag with coordinator.record_genomes: recipes holds one per generation in place
# of its genomes, and its readers rebuild them likewise.

string run_id                 # run of the generation
uint32 generation             # the generation this rebuilds
string kind                   # 'random': generation 0, drawn from the run seed (every array empty);
                              # 'bred': the children of the parents below, of generation - 1
uint32 count                  # genomes in the generation (the population size)
uint32 uniform_length         # genes of every genome of generation - 1 when all are equally long, else 0
uint32[] indices              # the possible parents: their indices in generation - 1, ascending
uint32[] genes_appended       # per parent: the genes its episode appended (drawn from its growth seed)
uint32[] pool                 # the selection pool: positions in `indices`, in selection order
uint32[] elite                # the elite: positions in `indices`, best first
uint32[] lengths              # per parent, its genes after growth, when `genes` carries them
uint8[] genes                 # empty: the parents are generation - 1 as rebuilt before, grown by
                              # genes_appended; else their genes after growth, back to back, in the
                              # run's codes (int8 or int16 for the int encoding, else float32; little-endian)
uint64[] hashes               # in bags: per genome of the generation, the hash of its genes (npc_ga/ga/genome_hash.py),
                              # so that a reader checks its rebuild; empty on the wire, where each recipe has its own
float64[] fitness             # per parent: its fitness (after the hashes: an empty float64[] is
                              # then followed by an 8-byte field, where ROS 2's CDR and rosbags agree)
uint64 nonce                  # authenticated runs (npc_ga/nodes/auth.py): above the sender's last; 0 in an open run
uint8[] mac                   # HMAC-SHA256 of the serialized message up to this field; empty in an open run
