"""stimuli.encode: frames become files.

Modules: ``colour`` (colour-science lookup tables, luminance), ``ffmpeg`` (H.264 video),
``frames`` (OpenImageIO stills), ``files`` (atomic writes, checksums).
"""
