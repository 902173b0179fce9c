"""Choosing the headless OpenGL platform: EGL (surfaceless/device: Mesa llvmpipe, or a GPU)
first, OSMesa as the fallback; overridable with ``--gl`` or ``LIPSTIM_GL``.

PyOpenGL binds its platform when ``OpenGL`` is first imported, from ``PYOPENGL_PLATFORM``, so
the choice must be made before anything imports OpenGL, and one process keeps one platform.
Probing uses plain ctypes, never PyOpenGL, so it does not bind anything.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys

from visemes.errors import LipstimError

BACKENDS = ("egl", "osmesa")
ENV_VAR = "LIPSTIM_GL"
_EGL_FIX = "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0"
_OSMESA_FIX = "apt-get install libosmesa6"


def egl_probe() -> str | None:
    """None if an EGL device display can be initialised (as pyrender's EGL platform needs),
    else a one-line reason."""
    try:
        egl = ctypes.CDLL("libEGL.so.1")
    except OSError:
        return f"libEGL.so.1 not found ({_EGL_FIX})"
    egl.eglGetProcAddress.restype = ctypes.c_void_p
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    query_ptr = egl.eglGetProcAddress(b"eglQueryDevicesEXT")
    display_ptr = egl.eglGetProcAddress(b"eglGetPlatformDisplayEXT")
    if not query_ptr or not display_ptr:
        return "EGL lacks EGL_EXT_device_enumeration / EGL_EXT_platform_device"
    query = ctypes.CFUNCTYPE(
        ctypes.c_uint, ctypes.c_int, ctypes.POINTER(ctypes.c_void_p), ctypes.POINTER(ctypes.c_int)
    )(query_ptr)
    devices = (ctypes.c_void_p * 16)()
    count = ctypes.c_int(0)
    if not query(16, devices, ctypes.byref(count)) or count.value < 1:
        return "EGL reports no devices"
    get_display = ctypes.CFUNCTYPE(
        ctypes.c_void_p, ctypes.c_uint, ctypes.c_void_p, ctypes.c_void_p
    )(display_ptr)
    index = int(os.environ.get("EGL_DEVICE_ID", "0"))
    if not 0 <= index < count.value:
        return f"EGL_DEVICE_ID={index} but EGL has {count.value} device(s)"
    display = get_display(0x313F, devices[index], None)  # EGL_PLATFORM_DEVICE_EXT
    if not display:
        return "eglGetPlatformDisplayEXT failed"
    egl.eglInitialize.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    egl.eglTerminate.argtypes = [ctypes.c_void_p]
    major, minor = ctypes.c_int(), ctypes.c_int()
    if not egl.eglInitialize(display, ctypes.byref(major), ctypes.byref(minor)):
        return "eglInitialize failed on the EGL device"
    egl.eglTerminate(display)
    return None


def osmesa_probe() -> str | None:
    """None if libOSMesa can be loaded, else a one-line reason."""
    for name in ("libOSMesa.so.8", "libOSMesa.so.6", ctypes.util.find_library("OSMesa")):
        if name:
            try:
                ctypes.CDLL(name)
                return None
            except OSError:
                continue
    return f"libOSMesa not found ({_OSMESA_FIX})"


def choose_backend(requested: str | None = None) -> str:
    """Pick and bind the OpenGL platform for this process; returns ``"egl"`` or ``"osmesa"``.

    ``requested`` (or ``$LIPSTIM_GL``) may be ``egl``, ``osmesa`` or ``auto`` (default: EGL if
    it initialises, else OSMesa).  Sets ``PYOPENGL_PLATFORM``.  Raises LipstimError if the
    backend is unavailable, or if OpenGL was already bound to a different platform.
    """
    want = (requested or os.environ.get(ENV_VAR) or "auto").lower()
    if want not in ("auto", *BACKENDS):
        raise LipstimError(
            f"unknown OpenGL backend '{want}'; valid: auto, {', '.join(BACKENDS)} "
            f"(--gl or ${ENV_VAR})"
        )
    bound = os.environ.get("PYOPENGL_PLATFORM") if "OpenGL" in sys.modules else None
    if bound:
        if want not in ("auto", bound):
            raise LipstimError(
                f"OpenGL is already bound to '{bound}' in this process; '{want}' needs a new "
                "process (set LIPSTIM_GL before starting)"
            )
        return bound
    if want == "auto":
        egl_reason = egl_probe()
        if egl_reason is None:
            want = "egl"
        elif osmesa_probe() is None:
            want = "osmesa"
        else:
            raise LipstimError(
                f"no headless OpenGL: EGL: {egl_reason}; OSMesa: {osmesa_probe()}. "
                "Run ./run setup, or install the packages named."
            )
    else:
        reason = egl_probe() if want == "egl" else osmesa_probe()
        if reason is not None:
            raise LipstimError(f"OpenGL backend '{want}' is unavailable: {reason}")
    os.environ["PYOPENGL_PLATFORM"] = want
    return want
