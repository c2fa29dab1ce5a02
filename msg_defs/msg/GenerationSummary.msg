# Statistics of one completed generation (topic /npc_ga/generations).

string run_id
uint32 generation
float64 best_fitness
float64 mean_fitness
float64 median_fitness
float64 worst_fitness
uint32 best_individual        # index of the best individual of this generation
float64 best_distance         # L of the best individual, m
uint32 best_steps             # T of the best individual
float64 diversity             # mean per-value standard deviation across the population
float64 genes_mean            # genome length statistics (genes)
uint32 genes_min
uint32 genes_max
uint64 evaluations_total      # evaluations counted by the engine since the run began
uint32 resent                 # genomes re-sent this generation because a worker went silent
uint32 dropped                # duplicate, stale or foreign evaluations dropped this generation
uint32 workers_alive          # workers that sent a heartbeat recently
float64 wall_time             # seconds this generation took (dispatch to last evaluation)
float64 evaluations_per_s     # this generation's evaluations / wall_time
string stop_reason            # '' while running; why the run stopped on its last generation
