"""Watch the NPC walk: re-simulate an individual, render it, export its motion (no ROS here).

    resimulate.py  load from a bag or genome file, re-simulate, check against the record
    render.py      headless software renderer: GIF, MP4, PNG strip of key frames
    bvh.py         BVH export (and a small parser for round trips)
    commands.py    the `npc-ga render`, `export-motion` and `play` subcommands

The ROS side (JointState, TF, markers) is npc_ga.nodes.play.
"""
