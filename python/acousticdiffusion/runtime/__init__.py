"""The robot runtime: ODAS + odometry in, a path out every replanning cycle (no torch, no transformers).

``core`` is the deterministic loop (observations in, plans out) shared by the live service, replay and
the closed-loop evaluation; ``service`` wraps it with sockets, threads, a watchdog and a run log.
"""
