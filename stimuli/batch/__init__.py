"""stimuli.batch: running many stimuli (``local``: one after another on this machine)."""
