"""stimuli: the muscle model deforms the face per frame, which is rendered and encoded.

Stages, in one-way import order (enforced by import-linter): ``muscles`` -> ``face`` ->
``render`` -> ``encode`` -> ``designs`` -> ``batch`` -> ``cli``.
"""
