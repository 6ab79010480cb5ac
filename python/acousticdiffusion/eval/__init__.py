"""``acousticdiffusion eval``: the paper's tables (II-V) from our code and data, with plots."""
