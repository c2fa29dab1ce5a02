# The evaluations of one GenomeBatch, published together by the worker (topic
# /npc_ga/evaluation_batches); a bag records each on its own (/npc_ga/evaluations).

Evaluation[] evaluations
uint32[] episodes             # empty: each evaluation scores a whole genome; else one per evaluation:
                              # the episode task it answers, with that episode's fitness, signed
                              # distance, steps, end and sim time (the coordinator records their mean)
uint64 nonce                  # authenticated runs (npc_ga/nodes/auth.py): above the sender's last; 0 in an open run
uint8[] mac                   # HMAC-SHA256 of the serialized message up to this field; empty in an open run
