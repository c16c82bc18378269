"""Headless MuJoCo video of a run: frames posed from recorded samples, encoded to mp4.

A gait file is first walked in MuJoCo (recorded like any run); an MCAP recording is rendered from
its samples alone. EGL is tried first, then OSMesa; without either the error names the package.
"""
from __future__ import annotations

import os

import numpy as np

from walkover.common.files import atomic_output

GL_HELP = ("no OpenGL backend for headless rendering: install Debian's libegl1 (with Mesa: libegl-mesa0) "
           "and run with MUJOCO_GL=egl, or install libosmesa6 and run with MUJOCO_GL=osmesa")


class RenderError(RuntimeError):
    pass


def choose_backend() -> str:
    """Set MUJOCO_GL before mujoco creates a context: EGL, else OSMesa (only if the user did not choose)."""
    if "MUJOCO_GL" in os.environ:
        if os.environ["MUJOCO_GL"] not in ("egl", "osmesa", "glfw"):
            raise RenderError(f"MUJOCO_GL={os.environ['MUJOCO_GL']} is not one of egl, osmesa, glfw; {GL_HELP}")
        return os.environ["MUJOCO_GL"]
    import ctypes.util

    backend = "egl" if ctypes.util.find_library("EGL") else ("osmesa" if ctypes.util.find_library("OSMesa") else "egl")
    os.environ["MUJOCO_GL"] = backend
    return backend


def frames_from_samples(params, samples: dict, fps: float = 30.0, width: int = 640, height: int = 480):
    """Yield RGB frames of the robot posed at the recorded samples, fps frames per simulated second."""
    import mujoco

    from walkover.physics.scene import Walker

    w = Walker.create(params)
    try:
        renderer = mujoco.Renderer(w.model, height, width)
    except Exception as e:  # mujoco raises several types when no GL context can be made
        raise RenderError(f"{GL_HELP} ({type(e).__name__}: {e})") from None
    t = np.asarray(samples["t"], float)
    if len(t) == 0:
        raise RenderError("the run has no samples to render")
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
    cam.fixedcamid = mujoco.mj_name2id(w.model, mujoco.mjtObj.mjOBJ_CAMERA, "side")
    for ft in np.arange(t[0], t[-1], 1.0 / fps):
        i = int(np.searchsorted(t, ft))
        i = min(i, len(t) - 1)
        q = (samples["q1"][i], samples["q2"][i])
        w.place(q, (0.0, 0.0), int(samples["stance"][i]), foot_x=float(samples["stance_x"][i]))
        renderer.update_scene(w.data, camera="side")
        yield renderer.render()
    renderer.close()


def write_mp4(frames, path: str, fps: float = 30.0) -> int:
    import imageio.v2 as imageio

    n = 0
    with atomic_output(path, suffix=".part.mp4") as tmp, \
            imageio.get_writer(tmp, fps=fps, codec="libx264", quality=7, macro_block_size=8) as writer:
        for f in frames:
            writer.append_data(f)
            n += 1
    return n
