import subprocess
import sys


def test_model_imports_neither_gymnasium_nor_torch():
    code = "import sys, flexarm_env.model, flexarm_env.simulate; print('gymnasium' in sys.modules, 'torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]
