"""Scenes for synthetic training data: the seeded scene sampler (``scene``) and the source-audio
library with cached recognizer outputs (``library``). The robot's motion before a window is the
expert's (``expert.motion``). See docs/dataset.md."""
