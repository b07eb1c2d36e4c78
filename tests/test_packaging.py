"""The package as a user installs it: a wheel, outside the checkout.

Both tests build the wheel once (``pip wheel --no-deps``; the build backend is the installed
setuptools, so no network is needed) and are ``slow`` (subprocesses, ~1 minute):

- the import-linter contracts of ``pyproject.toml`` on the package as the wheel lays it out
  (the checkout's own run is ``tests/test_layout.py``);
- a fresh virtual environment (the dependencies come from this interpreter's site-packages,
  ``--system-site-packages``; tether-gym itself only from the wheel), driven from a directory
  outside the checkout: every registered env is made and stepped, ``tether-gym evaluate`` runs
  two episodes, a shipped agent loads and acts, and no generic top-level name is installed.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
import venv
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    build_dir_existed = (REPO / "build").exists()
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                           "--no-build-isolation", "-w", str(out), str(REPO)],
                          capture_output=True, text=True, timeout=300,
                          cwd=tmp_path_factory.mktemp("build-cwd"))
    if not build_dir_existed:  # setuptools stages the build in the source tree
        shutil.rmtree(REPO / "build", ignore_errors=True)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    (path,) = out.glob("tether_gym-*.whl")
    return path


def _clean_env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env.update(extra)
    return env


def test_wheel_contents(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    top = {n.split("/")[0] for n in names if not n.startswith("tether_gym-")}
    assert top == {"tether_gym"}, top  # no top-level `agents` or `configs`
    for required in ("tether_gym/configs/scenarios/halo_retrieval.yaml",
                     "tether_gym/configs/train/ppo.yaml",
                     "tether_gym/agents/evaluate.py",
                     "tether_gym/agents/pretrained/halo_retrieval_ppo_residual.zip",
                     "tether_gym/agents/pretrained/halo_retrieval_ppo_residual.json",
                     "tether_gym/training/run.py"):
        assert required in names, required


def test_import_contracts(wheel, tmp_path):
    stage = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(stage)
    # run from the staged tree (lint-imports puts the working directory first on sys.path)
    proc = subprocess.run([sys.executable, "-c", "from importlinter.cli import "
                           "lint_imports_command; lint_imports_command()",
                           str(REPO / "pyproject.toml")],
                          cwd=stage, env=_clean_env(PYTHONPATH=str(stage)),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert "Contracts: 6 kept, 0 broken." in proc.stdout, proc.stdout[-4000:]


USER_SCRIPT = textwrap.dedent("""
    import json, sys
    import tether_gym.physics.eom  # the physics alone does not import Gymnasium
    no_gym = "gymnasium" not in sys.modules
    import gymnasium as gym
    import numpy as np
    import tether_gym
    from tether_gym.envs import SCENARIOS
    from tether_gym.resources import pretrained_dir

    steps = {}
    for env_id in SCENARIOS:
        env = gym.make(env_id)
        obs, info = env.reset(seed=0)
        obs, reward, term, trunc, info = env.step(env.action_space.sample() * 0.0)
        size = 10 + 10 * env.unwrapped.config.n_tethers
        steps[env_id] = [obs.shape == env.observation_space.shape == (size,),
                         bool(np.all(np.isfinite(obs))), type(reward).__name__]
        env.close()
    venv_ = gym.make_vec("TetherGym/HaloRetrieval-v1", 3, vectorization_mode="vector_entry_point")
    venv_.reset(seed=0)
    vobs = venv_.step(np.zeros((3, 5)))[0]

    from tether_gym.agents.sb3_policy import SB3Policy
    shipped = sorted(p.name for p in pretrained_dir().glob("*.zip"))
    policy = SB3Policy.load(pretrained_dir() / shipped[0])
    from tether_gym.envs import TetherFormationEnv
    obs, _ = TetherFormationEnv(config=policy.cfg).reset(seed=10000)
    action, _ = policy.predict(obs)
    try:
        import agents  # noqa: F401
        generic = True
    except ImportError:
        generic = False
    print(json.dumps({"file": tether_gym.__file__, "no_gym": no_gym, "steps": steps,
                      "vec": list(vobs.shape), "shipped": shipped,
                      "action": [float(a) for a in action], "generic_agents": generic}))
""")


def test_wheel_works_outside_the_checkout(wheel, tmp_path):
    env_dir = tmp_path / "venv"
    venv.create(env_dir, system_site_packages=True, with_pip=True)
    bindir = env_dir / ("Scripts" if os.name == "nt" else "bin")
    python = bindir / "python"
    # --force-reinstall: this interpreter may have tether-gym installed (editable) already;
    # the venv gets its own copy from the wheel, and its site-packages come first
    proc = subprocess.run([str(python), "-m", "pip", "install", "--no-deps", "--force-reinstall",
                           "--no-index", str(wheel)], capture_output=True, text=True, timeout=300,
                          env=_clean_env())
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    proc = subprocess.run([str(python), "-c", USER_SCRIPT], cwd=elsewhere, capture_output=True,
                          text=True, timeout=600, env=_clean_env())
    assert proc.returncode == 0, proc.stderr[-4000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert Path(out["file"]).is_relative_to(env_dir), out["file"]  # the wheel's copy
    assert out["no_gym"]
    assert not out["generic_agents"]
    # every id the checkout registers, and the wheel registers no other
    from tether_gym.registration import SCENARIOS

    assert set(out["steps"]) == set(SCENARIOS)
    assert {"TetherGym/HaloStationkeeping-v1", "TetherGym/HaloDeployment-v1",
            "TetherGym/HaloRetrieval-v1", "TetherGym/L2StaticReconfiguration-v1",
            "TetherGym/Formation-v1", "TetherGym/HaloStationkeepingSRP-v1"} <= set(SCENARIOS)
    for env_id, (size_ok, finite, reward_type) in out["steps"].items():
        assert size_ok and finite and reward_type == "float", env_id
    assert out["vec"] == [3, 30]  # HaloRetrieval: N = 2
    assert out["shipped"] and all(abs(a) <= 1.0 for a in out["action"])
    # the console script, with the shipped scenarios and controller, two held-out episodes
    proc = subprocess.run([str(bindir / "tether-gym"), "evaluate", "--scenario", "HaloRetrieval",
                           "--episodes", "2", "--policies", "zero", "classical"],
                          cwd=elsewhere, capture_output=True, text=True, timeout=600,
                          env=_clean_env())
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "classical" in proc.stdout and "100 %" in proc.stdout
