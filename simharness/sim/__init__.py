"""The simulated world: the pybullet world of a scene, the robot and its tours, the gymnasium
environment, and rendering a scene into a dataset folder along those tours."""
