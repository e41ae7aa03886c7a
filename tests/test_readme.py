"""The README's Python examples run as written, and print what the text says they print."""

import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_the_readme_examples_run_and_say_what_they_claim():
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) == 3  # the env, a controller on any arm, a shipped agent
    out = subprocess.run([sys.executable, "-c", "\n".join(blocks)], cwd=ROOT, capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[-2:] == ["FlexArm-v0 CompositeControl True", "FlexArm2-v0 ChainComposite True"], out.stdout
    time, tip = map(float, lines[0].split())  # the random episode (unseeded actions): at most its 3 s horizon
    assert 0.0 < time <= 3.0 and abs(tip) < 0.25


def test_the_readme_is_a_front_page():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 250
    assert not re.search(r"\b[Ii]ssues? \d+", text)
    history = r"\b[Ii]ssues?[ -]\d+|[Tt]he issue's|earlier day|\b(this|one) (2-core )?session\b"
    for page in sorted((ROOT / "docs").rglob("*.md")):  # the documentation site's pages too
        assert not re.search(history, page.read_text()), page
