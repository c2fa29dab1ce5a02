# Heartbeat of one worker (topic /npc_ga/workers), every coordinator.heartbeat_period (0.5 s by default).

string name                   # unique worker name (also its genome topic: /npc_ga/worker/<name>/genomes)
string host                   # host name of the machine it runs on
uint32 pid                    # process id on that host
string run_id                 # run it is configured for, '' before a run description arrived
string state                  # 'waiting' (no run), 'idle' or 'busy'
uint32 capacity               # genomes it wants in flight at once
uint32 queued                 # genomes received but not yet evaluated
uint64 evaluated              # genomes evaluated since it started
uint64 rejected               # bad or foreign messages rejected since it started
uint64 refused_rebuilds       # recipes refused since it started: the genome rebuilt here had another hash
float64 episodes_per_s        # recent throughput
builtin_interfaces/Time stamp
uint64 nonce                  # authenticated runs (npc_ga/nodes/auth.py): above the sender's last; 0 in an open run
uint8[] mac                   # HMAC-SHA256 of the serialized message up to this field; empty in an open run
