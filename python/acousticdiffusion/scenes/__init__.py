"""Scenes for synthetic training data: the seeded scene sampler, the source-audio library (with cached
recognizer outputs) and the robot's motion before a window. See docs/dataset.md."""
