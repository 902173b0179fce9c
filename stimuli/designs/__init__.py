"""stimuli.designs: what experimenters order.  ``stimulus`` renders one stimulus end to end;
``vcv`` lays out a/b/a sets."""
