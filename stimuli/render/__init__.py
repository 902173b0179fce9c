"""stimuli.render: headless OpenGL rendering of posed faces.

Modules: ``platform`` (EGL / OSMesa choice), ``pyrender_adapter`` (contexts from pyrender,
PyOpenGL helpers), ``renderer`` (:class:`FaceRenderer`, lipstim's draw path), ``outputs``
(what it reads back, in which encoding), ``shaders`` (GLSL), ``scene`` (views, framing,
lights, backgrounds), ``materials`` (Blinn-Phong per part), ``baselines`` (the benchmark's
floor and naive renderers).
"""
