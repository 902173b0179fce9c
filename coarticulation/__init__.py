"""coarticulation: timed segments and their targets become continuous, graded tracks.

Modules: ``blending`` (registered methods, :func:`~coarticulation.blending.make_tracks`),
``waters_parke`` (the default method), ``tracks`` (the Tracks type and its files),
``timebase`` (exact frame times for fractional frame rates), ``blinks`` (natural eye blinks
kept clear of the consonants, in the eyelid channels).
"""
