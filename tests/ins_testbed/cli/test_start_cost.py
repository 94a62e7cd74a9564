"""What a command's start loads: ``ins-testbed align`` draws nothing, so it loads no OpenGL backend (MuJoCo's import
would load GLFW and its library) and no ``numpy.ma``; a ``MUJOCO_GL`` the user set is left as it is.  numpy's BLAS
starts no threads of its own unless the user asked for them."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

#: Run the command line on ``sys.argv[1:]``; print its exit code, the modules it loaded and ``MUJOCO_GL`` after it.
_PROBE = """
import contextlib, io, json, os, sys
from ins_testbed.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    code = main(sys.argv[1:])
print(json.dumps({"code": code, "modules": sorted(sys.modules), "gl": os.environ.get("MUJOCO_GL")}))
"""

ALIGN = ["align", "--duration", "1", "--settle", "0", "--json"]


def _run(argv: list[str], gl: str | None) -> dict:
    """What ``ins-testbed ARGV`` loads in a fresh interpreter whose ``MUJOCO_GL`` is ``gl`` (None: unset)."""
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    if gl is not None:
        env["MUJOCO_GL"] = gl
    done = subprocess.run([sys.executable, "-c", _PROBE, *argv], capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.splitlines()[-1])


def test_align_loads_no_opengl_and_no_masked_arrays():
    out = _run(ALIGN, None)
    assert out["code"] == 0
    assert "mujoco" in out["modules"]  # it did simulate
    loaded = [m for m in ("glfw", "mujoco.glfw", "mujoco.egl", "mujoco.osmesa", "numpy.ma") if m in out["modules"]]
    assert loaded == [], f"align loaded {loaded}"
    assert out["gl"] is None  # MUJOCO_GL is not left set behind the command


def test_a_mujoco_gl_the_user_set_is_kept():
    """``MUJOCO_GL=glfw`` set by the user: MuJoCo loads the backend it names, and the variable stays."""
    out = _run(ALIGN, "glfw")
    assert out["code"] == 0
    assert "mujoco.glfw" in out["modules"]
    assert out["gl"] == "glfw"


#: Run ``ins-testbed ARGV``; print its exit code, its threads after it and ``OPENBLAS_NUM_THREADS`` after it.
_THREADS = """
import contextlib, io, json, os, sys
from ins_testbed.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    code = main(sys.argv[1:])
blas = os.environ.get("OPENBLAS_NUM_THREADS")
print(json.dumps({"code": code, "threads": len(os.listdir("/proc/self/task")), "blas": blas}))
"""


def _threads(env_blas: str | None) -> dict:
    env = {
        k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")
    }
    if env_blas is not None:
        env["OPENBLAS_NUM_THREADS"] = env_blas
    done = subprocess.run(
        [sys.executable, "-c", _THREADS, *ALIGN], capture_output=True, text=True, timeout=120, env=env
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.splitlines()[-1])


def _openblas() -> bool:
    """numpy's BLAS is OpenBLAS (the wheels' own; an MKL or Accelerate numpy reads other variables)."""
    import numpy as np

    try:
        return "openblas" in np.show_config(mode="dicts")["Build Dependencies"]["blas"]["name"].lower()
    except (KeyError, TypeError, AttributeError):
        return False


@pytest.mark.skipif(
    (os.cpu_count() or 1) < 2 or not os.path.isdir("/proc/self/task") or not _openblas(),
    reason="needs 2 cores, Linux and numpy on OpenBLAS",
)
def test_numpys_blas_runs_on_the_calling_thread_unless_the_user_set_a_thread_count():
    """OpenBLAS starts a thread per further core at ``import numpy`` (0.1 s CPU of every start on 2 cores, and
    threads that spin after the products that reach them); the command line asks it for none, and a count the
    user set is kept."""
    own, theirs = _threads(None), _threads("2")
    assert own["code"] == theirs["code"] == 0
    assert own["blas"] is None and theirs["blas"] == "2"  # the command's setting is not left behind it
    assert theirs["threads"] == own["threads"] + 1  # OpenBLAS's second thread, where the user asked for two
