"""stimuli.face: face meshes with their rigs, posed from track values.

Modules: ``builtin`` (the generated parametric head), ``rig`` (muscles placed at landmarks),
``face`` (:class:`~stimuli.face.face.Face`, :func:`~stimuli.face.face.load_face`),
``mesh`` (parts and normals).
"""
