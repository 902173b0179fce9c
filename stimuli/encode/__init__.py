"""stimuli.encode: frames become files.

Modules: ``colour`` (colour-science transfer tables, luminance weights, equalising
exposures), ``ffmpeg`` (H.264 MP4 and VP9 WebM with audio), ``audio`` (placing audio on the
video's timeline, WAV I/O), ``frames`` (OpenImageIO stills: PNG, TIFF, EXR), ``background``
(the writer threads), ``files`` (atomic writes, checksums).
"""
