# Several genomes for one worker in one sample (topic /npc_ga/worker/<name>/genomes).
# Batching costs one DDS sample and one executor wake-up per batch instead of per
# genome; a bag records every genome on its own (/npc_ga/genomes, Genome).

Genome[] genomes              # each with its own run, generation, individual, worker and attempt
