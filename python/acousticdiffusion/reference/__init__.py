"""Plain numpy implementations of the compiled algorithms: test oracles and benchmark references."""
