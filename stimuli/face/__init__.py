"""stimuli.face: face meshes with their rigs, posed from track values.

Built-in faces (``load_face("child")``) are generated from a face TOML (``data/*.toml``):
``conformation`` (the landmark plan), ``head`` (the base surface), ``features``, ``eyes``,
``lips`` (slit, lining, cavity), ``teeth``, ``tongue``, ``ears``, ``paint``, put together by
``builtin``; ``rig`` places the muscles, ``contact`` keeps lips off each other and the teeth,
``assemble`` makes the :class:`~stimuli.face.face.Face`.  A researcher's mesh goes through
``usermesh`` (landmarks -> rig TOML -> Face) and ``checkrig``; ``export`` writes a face out;
``expressions`` holds the FACS action units and emotions; ``geometry`` has the mesh checks;
``params`` reads the TOMLs.  See docs/faces.md.
"""
