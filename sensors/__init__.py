"""sensors: cameras, frames, off-screen renderers, noise models and dataset folders.

Built by issue 4 ("Sensors and the robot"); imports nothing else of this project.
"""
