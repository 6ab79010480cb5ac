"""Audio synthesis and labelled audio, below both ``scenes`` and ``recognizer``: non-speech sounds in
numpy (``sounds``), espeak-ng speech (``speech``), the synthesized labelled set (``labelled``) and
the loaders of local labelled corpora (``corpora``). Nothing is downloaded.
"""
