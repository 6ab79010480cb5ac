"""A real ``odaslive`` in our own loop (``acousticdiffusion odas-loop``, ``acousticdiffusion odas-corpus``).

A reverberant shoebox room (pyroomacoustics image sources plus a diffuse tail) renders what a 4-mic
array on a simulated robot hears, block by block from the robot's actual pose; the audio is streamed
to a real ``odaslive`` over its raw socket input; ODAS's SSL, SST and separated streams pass through a
recording tee to the system under test (our runtime as a separate process, or the ODAS-goal baseline);
the robot follows the published paths and sends odometry back. The same loop without a controller
records the labelled corpus of real ODAS output.

Layers (each imports only the ones above it and the rest of the package below):
``array`` (geometry, our ODAS profile) -> ``scene`` (scene TOML) -> ``render`` (room audio) ->
``odaslive`` (finding and running the binary) -> ``sockets`` (raw feed, recording tee) ->
``robot`` (unicycle, controllers) -> ``score`` -> ``trial`` -> ``plots`` / ``table`` / ``corpus`` -> CLIs.
"""
