# The evaluations of one GenomeBatch, published together by the worker (topic
# /npc_ga/evaluation_batches); a bag records each on its own (/npc_ga/evaluations).

Evaluation[] evaluations
