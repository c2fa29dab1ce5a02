"""Robot descriptions (URDF, SDF) as simulated bodies: reading, preparing, checking and mapping a biped.

Importing this package loads no DART: description.build_skeleton and model.RobotModel
do, on first use, so that the config's checks stay light.
"""
