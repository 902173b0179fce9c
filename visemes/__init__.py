"""visemes: the first stage.  Everything a user starts from becomes timed phoneme
:class:`~visemes.segments.Segment` s, and every phoneme gets an articulatory target.

Modules: ``inventory`` (the ARPAbet/IPA phoneme table), ``notation`` (ARPAbet and IPA both
ways), ``shorthand`` (``"a/b/a"``), ``text``, ``numbers`` and ``dictionary`` (English text
through CMUdict), ``durations`` (default timing model), ``textgrid`` / ``textgrid_scan`` /
``labels`` (forced-aligner TextGrids), ``segment_files`` (CSV/JSON segment lists),
``espeak`` / ``espeak_phonemes`` (espeak-ng letter-to-sound and speech with timing),
``targets`` (viseme targets), ``viseme_sets`` (MPEG-4, Preston Blair, Rhubarb exports),
``parse`` (one entry point for any input), ``datafiles`` (TOML loading), ``errors``.
Every input format is described in ``docs/inputs.md``.
"""
