"""stimuli.designs: what experimenters order.  ``stimulus`` renders one stimulus end to end
(``sidecar`` records it, ``luminance`` equalises it); ``vcv`` lays out a/b/a sets."""
