"""stimuli.designs: what experimenters order, by concept.

``pipeline`` renders one stimulus end to end and records it; ``sets`` plans VCV sets, continua
and McGurk sets; ``speech`` makes and reads their speech; ``video`` degrades, decodes and
measures rendered video; ``quality`` validates a set and writes its review pages and trial
lists.  The data tables they read are in ``data/``.
"""
