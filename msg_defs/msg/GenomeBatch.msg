# Several genomes for one worker in one sample (topic /npc_ga/worker/<name>/genomes).
# Batching costs one DDS sample and one executor wake-up per batch instead of per
# genome; a bag records every genome on its own (/npc_ga/genomes, Genome).

Genome[] genomes              # each with its own run, generation, individual, worker and attempt
uint32[] episodes             # empty: each genome runs all of its run's episodes; else one per
                              # genome (coordinator.episode_tasks): the one episode it runs, so
                              # that a controller's N episodes can go to N workers
GenomeRef[] revoked           # genomes sent to this worker earlier and taken back: at a generation's
                              # tail the coordinator moves some of a busy worker's queue to an idle
                              # worker; the busy one skips those it has not begun (a batch may hold
                              # only revocations)
uint64 nonce                  # authenticated runs (npc_ga/nodes/auth.py): above the sender's last; 0 in an open run
uint8[] mac                   # HMAC-SHA256 of the serialized message up to this field; empty in an open run
