"""stimuli.cli: the ``lipstim`` command (``main``) and ``lipstim doctor`` (``doctor``)."""
