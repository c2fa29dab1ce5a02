# Several genomes for one worker in one sample (topic /npc_ga/worker/<name>/genomes).
# Batching costs one DDS sample and one executor wake-up per batch instead of per
# genome; a bag records every genome on its own (/npc_ga/genomes, Genome).

Genome[] genomes              # each with its own run, generation, individual, worker and attempt
GenomeRef[] revoked           # genomes sent to this worker earlier and taken back: at a generation's
                              # tail the coordinator moves some of a busy worker's queue to an idle
                              # worker; the busy one skips those it has not begun (a batch may hold
                              # only revocations)
