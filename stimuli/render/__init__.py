"""stimuli.render: headless OpenGL rendering of posed faces (pyrender behind one adapter).

Modules: ``platform`` (EGL / OSMesa choice), ``pyrender_adapter`` (:class:`FaceRenderer`,
view presets).
"""
