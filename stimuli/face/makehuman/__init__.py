"""The MakeHuman hm08 base mesh and its targets (CC0), read from the ``anny`` distribution.

``asset`` finds and checks the files, ``obj`` reads the mesh with its groups and UVs,
``target`` reads shape targets, ``head`` cuts the head and shoulders out of the body.
"""
