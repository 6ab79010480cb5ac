"""Benchmarks: each target compares against a reference measured in the same run."""
