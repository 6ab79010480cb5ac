"""Synthetic training data: episodes (scene -> simulated ODAS stream), windows through the shared
builder, sharded on-disk datasets (``acousticdiffusion synth``). See docs/dataset.md."""
