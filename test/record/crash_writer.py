"""Child process of the crash test: write generations forever, report each finished one on stdout."""

import sys

from bagdata import write_run

from npc_ga.record import BagWriter


def main():
    path, storage, population, genes = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    w = BagWriter(path, storage=storage)
    write_run(w, 0)
    print("open", flush=True)
    g = 0
    while True:
        write_run(w, 1, population=population, genes=genes, start=g)
        print(f"ended {g}", flush=True)
        g += 1


if __name__ == "__main__":
    main()
