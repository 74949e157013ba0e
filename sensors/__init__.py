"""sensors: cameras, frames, off-screen renderers, noise models and dataset folders.

Imports nothing else of this project.
"""
