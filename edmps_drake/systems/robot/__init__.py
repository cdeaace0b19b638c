"""The robot as Drake systems: the Panda model, the Cartesian impedance controller, the gripper, the hand-pose
sensor and the external push."""
