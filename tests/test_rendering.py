import os
import subprocess
import sys

import pytest

from conftest import REPO, TINY
from pixel_b2pd.envs import rendering

pytestmark = pytest.mark.slow   # end-to-end: trains through train.py or the Workspace


def test_unset_mujoco_gl_tries_egl_then_osmesa_and_explains_what_to_install(monkeypatch):
    tried = []
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.delenv("PIXEL_B2PD_GL_CHECKED", raising=False)
    monkeypatch.setattr(rendering, "probe", lambda backend: tried.append(backend) or "no display")
    rendering.configure()
    assert tried == ["egl", "osmesa"]
    assert os.environ["MUJOCO_GL"] == "disable"
    with pytest.raises(rendering.RenderingUnavailable) as error:
        rendering.require()
    message = str(error.value)
    assert "libegl1" in message and "libgl1-mesa-dri" in message and "libosmesa6" in message
    assert "obs=state" in message


def test_a_users_mujoco_gl_is_honoured_and_checked(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    monkeypatch.delenv("PIXEL_B2PD_GL_CHECKED", raising=False)
    monkeypatch.setattr(rendering, "probe", lambda backend: None if backend == "egl" else "libOSMesa not found")
    rendering.configure()
    assert os.environ["MUJOCO_GL"] == "osmesa"
    with pytest.raises(rendering.RenderingUnavailable, match="MUJOCO_GL=osmesa.*libosmesa6"):
        rendering.require()


def _env_without_gl():
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PIXEL_B2PD_GL_CHECKED", "PYOPENGL_PLATFORM")}
    # glvnd finds no EGL vendor library, so EGL cannot create a display; OSMesa is not installed here,
    # or is made unfindable the same way.
    env["__EGL_VENDOR_LIBRARY_FILENAMES"] = "/nonexistent/egl_vendor.json"
    env["LD_PRELOAD"] = ""
    return env


def test_pixel_run_without_gl_fails_before_training_with_the_packages_to_install(tmp_path):
    env = _env_without_gl()
    if rendering.probe("osmesa") is None:
        pytest.skip("OSMesa works on this machine, so GL cannot be made unavailable this way")
    result = subprocess.run([sys.executable, str(REPO / "train.py"), f"hydra.run.dir={tmp_path}", *TINY],
                            cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode != 0
    assert "libegl1" in result.stderr and "libosmesa6" in result.stderr
    assert not (tmp_path / "eval.csv").exists()
    state = subprocess.run([sys.executable, str(REPO / "train.py"), f"hydra.run.dir={tmp_path}/state", *TINY,
                            "obs=state", "num_train_frames=60"],
                           cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert state.returncode == 0, state.stderr[-3000:]
    assert (tmp_path / "state" / "eval.csv").exists()


def test_an_unknown_mujoco_gl_disables_rendering_instead_of_breaking_imports(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "nonsense")
    monkeypatch.delenv("PIXEL_B2PD_GL_CHECKED", raising=False)
    rendering.configure()
    assert os.environ["MUJOCO_GL"] == "disable"   # a value MuJoCo's import accepts
    with pytest.raises(rendering.RenderingUnavailable, match="MUJOCO_GL=nonsense is not an OpenGL backend.*egl"):
        rendering.require()


def test_state_runs_train_and_pixel_runs_are_refused_under_an_unknown_mujoco_gl(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "PIXEL_B2PD_GL_CHECKED"}
    env["MUJOCO_GL"] = "nonsense"
    state = subprocess.run([sys.executable, str(REPO / "train.py"), f"hydra.run.dir={tmp_path}/state", *TINY,
                            "task=cartpole_swingup", "obs=state", "num_train_frames=60"],
                           cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert state.returncode == 0, state.stderr[-3000:]
    pixels = subprocess.run([sys.executable, str(REPO / "train.py"), f"hydra.run.dir={tmp_path}/pixels", *TINY],
                            cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert pixels.returncode == 64 and "MUJOCO_GL=nonsense" in pixels.stderr and "Traceback" not in pixels.stderr
