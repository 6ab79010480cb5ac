"""Fitting the recognizer's heads and thresholds on labelled clips (``acousticdiffusion
fit-recognizer``): ``embedded`` and ``ast`` fits, the numpy logistic regression they share, the CLI.
"""
