"""`make demo`: evolve a walking controller for a few minutes, then show the walk.

    python -m npc_ga.demo [--config config/demo_walk.yaml] [--workers 2] [--runs runs]

It runs `npc-ga evolve` (a coordinator and the workers over ROS 2, with the
progress bar, into a bag under --runs), then renders the run's best (its best
validated controller) to <bag>/walk.gif and a strip of key frames <bag>/walk.png,
prints its `npc-ga gait` line, and names the files and the commands to go on
with. `make demo-paper` runs the paper's open-loop mode instead (under a minute).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import uuid
from pathlib import Path

DEFAULT_CONFIG = Path(__file__).resolve().parents[1] / "config" / "demo_walk.yaml"


def main(argv=None) -> int:
    from npc_ga.cli import main as npc_ga

    ap = argparse.ArgumentParser(prog="npc_ga.demo", description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(DEFAULT_CONFIG), help="the run config (default config/demo_walk.yaml)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--runs", default="runs", help="where the bag goes (default runs/)")
    args = ap.parse_args(argv)
    bag = Path(args.runs) / uuid.uuid4().hex[:12]
    code = npc_ga(["evolve", "--config", args.config, "--workers", str(args.workers), "--bag", str(bag)])
    if code != 0:
        return code
    gif, png = bag / "walk.gif", bag / "walk.png"
    with contextlib.redirect_stdout(io.StringIO()) as rendered:
        code = npc_ga(["render", str(bag), "--best", "-o", str(gif), "--strip", str(png)])
    if code != 0:
        return code
    with contextlib.redirect_stdout(io.StringIO()) as gait:
        code = npc_ga(["gait", str(bag), "--best", "--seconds", "20"])
    if code != 0:
        return code
    lines = gait.getvalue().splitlines()
    print("\n".join(lines[:-1]))  # the readable lines; the last is the same as JSON
    del rendered
    print(f"walk: {gif} (animation), {png} (key frames)")
    print("next:")
    print(f"    npc-ga play {bag} --best --loop                 # publish the walk for RViz and Foxglove")
    print(f"    npc-ga gait {bag} --best --trials 10            # and on 10 unseen pushed episodes")
    print(f"    npc-ga export-motion {bag} --best -o walk.bvh   # for animation tools")
    print(f"    npc-ga export {bag} --best -o best.json         # then evolve on from it:")
    print("    npc-ga evolve --config config/walk.yaml --initial-genome best.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
