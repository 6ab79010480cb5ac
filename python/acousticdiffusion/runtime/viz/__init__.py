"""The live Foxglove view and MCAP recording of a run (the ``viz`` extra: foxglove-sdk, mcap).

``topics`` names the channels (no Foxglove import); ``messages`` builds Foxglove messages from what
the core reports; ``sink.FoxgloveSink`` is the core's observer (``runtime/observer.py``) that serves
them over WebSocket and writes MCAP; ``options`` adds ``--foxglove`` / ``--mcap`` to the commands and
imports the sink only when one is given; ``export_cli`` is ``acousticdiffusion export-mcap``;
``layout`` builds the committed Foxglove layout (``layout.json``). Nothing imports this package
unless a run asks for it (tests/runtime/viz/test_imports.py).
"""
