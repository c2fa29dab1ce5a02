# A worker that cannot rebuild a generation asks for its parents in full (topic
# /npc_ga/pool_requests): it joined late, or it missed the generation before.
# The coordinator answers on the worker's /npc_ga/worker/<name>/parent_pools with
# a ParentPool that carries the parents' genes.

string run_id                 # run of the generation
string worker                 # the worker that asks (its name)
uint32 generation             # the generation it needs
uint64 nonce                  # authenticated runs (npc_ga/nodes/auth.py): above the sender's last; 0 in an open run
uint8[] mac                   # HMAC-SHA256 of the serialized message up to this field; empty in an open run
