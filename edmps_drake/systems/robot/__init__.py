"""The robot as Drake systems: the Panda model, the Cartesian impedance controller, the gripper, the hand-pose
sensor, the external push, the arm's joint friction and the controller's model error."""
