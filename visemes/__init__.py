"""visemes: the first stage.  Everything a user starts from becomes timed phoneme
:class:`~visemes.segments.Segment` s, and every phoneme gets an articulatory target.

Modules: ``inventory`` (the ARPAbet/IPA phoneme table), ``shorthand`` (``"a/b/a"``),
``durations`` (default timing model), ``targets`` (viseme targets), ``parse`` (one entry point
for any input), ``datafiles`` (TOML loading), ``errors``.
"""
