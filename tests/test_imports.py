import subprocess
import sys

BLOCK = """
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('gymnasium', 'torch', 'stable_baselines3'):
            raise ImportError('blocked: ' + name)
sys.meta_path.insert(0, Block())
"""


def test_the_physics_needs_neither_gymnasium_nor_torch():
    """Dependencies point one way: the model and simulator import with gymnasium and torch absent."""
    code = BLOCK + "import flexarm_env.model, flexarm_env.simulation; print('ok')"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_importing_the_package_registers_the_env_without_torch():
    code = "import sys, gymnasium as gym, flexarm_env; print('FlexArm-v0' in gym.registry, 'torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["True", "False"]


def test_the_version_is_written_once():
    import importlib.metadata

    import flexarm_env

    assert importlib.metadata.version("flexarm") == flexarm_env.__version__
