"""Headless OpenGL selection. Imported before ``mujoco`` anywhere in this package.

MuJoCo reads ``MUJOCO_GL`` once, at ``import mujoco``. If it is unset we choose
EGL when libEGL can be loaded, else OSMesa when libOSMesa can be; a bogus
value, or no usable library, gives one clear line instead of MuJoCo's
GLFW/X11 error. ``LP_NUM_THREADS=0`` (single-threaded llvmpipe) is set when
unset: on two cores it was faster and lets worker processes scale
(docs/ARCHITECTURE.md, "Rendering").
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys

ALLOWED = ("egl", "osmesa", "glfw")
_LIBS = {"egl": ("EGL", "libEGL.so.1"), "osmesa": ("OSMesa", "libOSMesa.so.8")}

INSTALL_HINT = (
    "install Debian's libegl-mesa0 (then MUJOCO_GL=egl) or libosmesa6 (then MUJOCO_GL=osmesa)"
)


class GLError(RuntimeError):
    """No headless OpenGL platform could be used."""


class NoLibraryError(GLError):
    """Neither libEGL nor libOSMesa could be loaded."""


def _loadable(backend: str) -> bool:
    short, soname = _LIBS[backend]
    for name in (ctypes.util.find_library(short), soname):
        if not name:
            continue
        try:
            ctypes.CDLL(name)
            return True
        except OSError:
            continue
    return False


def _match_pyopengl(backend: str) -> None:
    """PyOpenGL must use the same platform as MuJoCo (an inherited mismatch fails at the first renderer)."""
    if backend in _LIBS:
        os.environ["PYOPENGL_PLATFORM"] = backend


def choose_backend() -> str:
    """Set ``MUJOCO_GL`` if unset and return it; raise :class:`GLError` if unusable."""
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if chosen:
        if chosen not in ALLOWED:
            raise GLError(f"MUJOCO_GL={chosen!r} is not allowed; choose from {', '.join(ALLOWED)} (headless: egl or osmesa)")
        _match_pyopengl(chosen)
        return chosen
    for backend in ("egl", "osmesa"):
        if _loadable(backend):
            os.environ["MUJOCO_GL"] = backend
            _match_pyopengl(backend)
            return backend
    raise NoLibraryError(f"no headless OpenGL library found (tried EGL, OSMesa): {INSTALL_HINT}")


def render_error(exc: BaseException) -> GLError:
    """A one-line error for a failure to create an offscreen context."""
    backend = os.environ.get("MUJOCO_GL")
    if backend is None:
        return GLError(
            "could not create an offscreen OpenGL context: MUJOCO_GL is unset and mujoco was imported "
            "before watermaze_mj; set MUJOCO_GL=egl (or osmesa) or import watermaze_mj first"
        )
    return GLError(
        f"could not create an offscreen OpenGL context with MUJOCO_GL={backend} "
        f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}); {INSTALL_HINT}"
    )


os.environ.setdefault("LP_NUM_THREADS", "0")
if "mujoco" not in sys.modules:
    try:
        BACKEND = choose_backend()  # a bogus MUJOCO_GL raises here: `import mujoco` would fail cryptically
    except NoLibraryError as _exc:  # physics still works; rendering will raise this error
        BACKEND = None
        STARTUP_ERROR: GLError | None = _exc
    else:
        STARTUP_ERROR = None
else:  # mujoco was imported first: its choice stands
    BACKEND = os.environ.get("MUJOCO_GL")
    STARTUP_ERROR = None
