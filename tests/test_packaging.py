"""The package as a user installs it: a wheel into a fresh virtual environment imports
every public module; the metadata carries the version, the license and the type marker;
ALE is imported only when an ALE env is built."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import torchrl_mirror

ROOT = Path(__file__).resolve().parents[1]

IMPORT_ALL = """
import importlib, pkgutil, sys
import torchrl_mirror
names = [m.name for m in pkgutil.walk_packages(torchrl_mirror.__path__, "torchrl_mirror.")]
for name in names:
    importlib.import_module(name)
print(torchrl_mirror.__version__, len(names), "ale_py" in sys.modules)
"""


@pytest.mark.slow  # a fresh interpreter: 8 s of imports
def test_importing_every_module_and_building_a_classic_env_leaves_ale_unimported():
    code = IMPORT_ALL + """
from torchrl_mirror.envs import make_env
make_env("CartPole-v1", 2, seed=0).rollout(3)
print("ale_py" in sys.modules)
make_env("ALE/Breakout-v5", 1, seed=0)
print("ale_py" in sys.modules)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-2000:]
    lines = [line for line in out.stdout.splitlines() if line and "A.L.E" not in line
             and "Stella" not in line]
    version, count, ale_after_imports = lines[0].split()
    assert version == torchrl_mirror.__version__ and int(count) > 40
    assert lines[1:] == ["False", "True"] and ale_after_imports == "False"


@pytest.mark.slow
@pytest.mark.timeout(1200)  # a fresh venv installs torch and every dependency
def test_a_wheel_installs_into_a_fresh_venv_and_imports_every_public_module(tmp_path):
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                    "-q", "-w", str(tmp_path / "dist"), str(ROOT)], check=True, timeout=300)
    wheel = next((tmp_path / "dist").glob("torchrl_mirror-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    assert "torchrl_mirror/py.typed" in names
    assert any(name.endswith(".dist-info/licenses/LICENSE") for name in names)
    assert wheel.name.startswith(f"torchrl_mirror-{torchrl_mirror.__version__}-")
    subprocess.run([sys.executable, "-m", "venv", str(tmp_path / "venv")], check=True)
    python = tmp_path / "venv" / "bin" / "python"
    install = subprocess.run([str(python), "-m", "pip", "install", "-q", str(wheel)],
                             capture_output=True, text=True, timeout=1100)
    assert install.returncode == 0, install.stderr[-3000:]
    out = subprocess.run([str(python), "-c", IMPORT_ALL], capture_output=True, text=True,
                         timeout=300, cwd=tmp_path)  # not the checkout: the installed copy
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split()[0] == torchrl_mirror.__version__
