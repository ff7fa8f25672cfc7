"""Off-screen OpenGL backend selection for MuJoCo rendering.

MuJoCo (and dm_control) read ``MUJOCO_GL`` once, when they are first imported,
so the backend has to be chosen before any simulator module is imported. A
user's ``MUJOCO_GL`` is honoured; unset, EGL is tried, then OSMesa. Each probe
creates a real context in a subprocess, because a backend whose library loads
can still fail to create a context, and a failed attempt cannot be undone
in-process.
"""

from __future__ import annotations

import os
import subprocess
import sys

from pixel_b2pd.errors import ConfigError

CANDIDATES = ("egl", "osmesa")
# The MUJOCO_GL values that both MuJoCo and dm_control accept on Linux; anything else makes their import fail.
KNOWN_VALUES = ("egl", "osmesa", "glfw", "disable", "disabled", "off", "false", "0")

# Set in the environment so that child processes (sweep workers, tests) inherit
# the decision instead of probing again.
_DECISION_VAR = "PIXEL_B2PD_GL_CHECKED"
_DISABLED = "disable"

_PROBE = """
import os, sys
os.environ["MUJOCO_GL"] = sys.argv[1]
os.environ["PYOPENGL_PLATFORM"] = sys.argv[1]
import mujoco
model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
data = mujoco.MjData(model)
with mujoco.Renderer(model, 8, 8) as renderer:
    renderer.update_scene(data)
    renderer.render()
"""

INSTALL_HINT = {
    "egl": "libegl1 libgl1-mesa-dri (EGL with Mesa's drivers; NVIDIA's driver provides its own libEGL)",
    "osmesa": "libosmesa6 (Mesa's off-screen software renderer)",
    "glfw": "libglfw3 and a display (glfw needs an X server; use MUJOCO_GL=egl on headless machines)",
}


class RenderingUnavailable(ConfigError):
    """No OpenGL backend can create an off-screen context on this machine."""


def probe(backend: str, timeout: float = 60.0) -> str | None:
    """Try to render one frame with ``backend`` in a subprocess; the error text, or None if it works."""
    env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
    try:
        result = subprocess.run(
            [sys.executable, "-c", _PROBE, backend],
            env=env, capture_output=True, text=True, timeout=timeout,
        )
    except subprocess.TimeoutExpired:
        return f"creating a {backend} context took more than {timeout:.0f} s"
    if result.returncode == 0:
        return None
    lines = [line for line in result.stderr.strip().splitlines() if line.strip()]
    return lines[-1] if lines else f"exit status {result.returncode}"


def configure() -> None:
    """Choose ``MUJOCO_GL`` before any simulator import; never raises.

    If nothing works, rendering is disabled so that state-only runs still go
    ahead; :func:`require` then raises the explanation for runs that render.
    """
    if os.environ.get(_DECISION_VAR):
        return
    requested = os.environ.get("MUJOCO_GL")
    if requested and requested.strip().lower() not in KNOWN_VALUES:
        # MuJoCo's import would raise on it, even for runs that never render: disable rendering instead and
        # let require() explain it to the runs that do.
        os.environ["MUJOCO_GL"] = _DISABLED
        os.environ[_DECISION_VAR] = f"invalid: {requested}"
        return
    if requested:
        if requested in CANDIDATES:
            os.environ.setdefault("PYOPENGL_PLATFORM", requested)
        os.environ[_DECISION_VAR] = "user"
        return
    failures = []
    for backend in CANDIDATES:
        error = probe(backend)
        if error is None:
            os.environ["MUJOCO_GL"] = backend
            os.environ["PYOPENGL_PLATFORM"] = backend
            os.environ[_DECISION_VAR] = backend
            return
        failures.append(f"{backend}: {error}")
    os.environ["MUJOCO_GL"] = _DISABLED
    os.environ[_DECISION_VAR] = "failed: " + " | ".join(failures)


def require() -> str:
    """The backend in use; raises :class:`RenderingUnavailable` with what to install if none works."""
    configure()
    decision = os.environ[_DECISION_VAR]
    backend = os.environ.get("MUJOCO_GL", "")
    if decision == "user":
        error = probe(backend)
        if error is None:
            os.environ[_DECISION_VAR] = backend
            return backend
        hint = INSTALL_HINT.get(backend, "a working OpenGL library")
        raise RenderingUnavailable(
            f"MUJOCO_GL={backend} is set but MuJoCo cannot create an off-screen {backend} context "
            f"({error}). Rendering pixels needs it: on Debian/Ubuntu install {hint} "
            f"(apt-get install ...), or set MUJOCO_GL to another backend (egl or osmesa), "
            f"or unset it to let pixel_b2pd try EGL then OSMesa. State-only runs (obs=state) need no OpenGL."
        )
    if decision.startswith("invalid: "):
        raise RenderingUnavailable(
            f"MUJOCO_GL={decision[len('invalid: '):]} is not an OpenGL backend MuJoCo knows, and this run renders "
            "pixels. Set MUJOCO_GL=egl (headless machines, GPUs), MUJOCO_GL=osmesa (software) or MUJOCO_GL=glfw "
            "(a display), or unset it to let pixel_b2pd try EGL then OSMesa. Runs with obs=state and "
            "save_video=false need no OpenGL and go ahead with any value."
        )
    if decision.startswith("failed"):
        raise RenderingUnavailable(
            "No off-screen OpenGL backend works on this machine, and this run renders pixels "
            f"(tried {', '.join(CANDIDATES)}: {decision[len('failed: '):]}). On Debian/Ubuntu install "
            f"EGL with `apt-get install {INSTALL_HINT['egl'].split(' (')[0]}` or OSMesa with "
            f"`apt-get install {INSTALL_HINT['osmesa'].split(' (')[0]}`, then rerun (or set MUJOCO_GL=egl "
            "or MUJOCO_GL=osmesa explicitly). Runs with obs=state and save_video=false need no OpenGL."
        )
    return backend
