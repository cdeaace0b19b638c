"""The EDMP as Drake systems: the canonical system (the clock), the transformation systems it drives, the pose
assembler and the stiffness schedule over the phase."""
