# Names one genome sent to a worker: what a GenomeBatch's `revoked` entries take back.
# The worker is the one whose topic carries it; the attempt makes a re-send of the
# same individual (attempt + 1) a genome of its own, never covered by the revocation.

string run_id                 # run of the genome
uint32 generation             # its generation
uint32 individual             # its index in that generation
uint32 attempt                # the attempt taken back, as in Genome.attempt
uint32 episode                # the episode task taken back (0 where genomes run all their episodes)
