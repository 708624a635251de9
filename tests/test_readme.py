"""Every Python block of the README runs as written, and every link in it resolves inside the
repository."""

import pathlib
import re
import subprocess
import sys

import pytest

REPOSITORY = pathlib.Path(__file__).resolve().parents[1]
README = (REPOSITORY / "README.md").read_text()
BLOCKS = re.findall(r"```python\n(.*?)```", README, flags=re.S)


def test_the_readme_is_the_users_document():
    assert len(README.splitlines()) <= 250
    assert "make demo" in README and "make test" in README
    assert len(BLOCKS) >= 4


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_a_readme_python_block_runs_as_written(index, tmp_path):
    script = tmp_path / f"block_{index}.py"
    script.write_text(BLOCKS[index])
    result = subprocess.run(
        [sys.executable, str(script)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
        env={**__import__("os").environ, "MUJOCO_GL": "egl"},
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.strip(), "a block prints what it shows"


def test_the_new_object_block_moves_the_object(tmp_path):
    (block,) = [b for b in BLOCKS if "class Ball" in b]
    script = tmp_path / "ball.py"
    script.write_text(block)
    result = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=600
    )
    moved, left = map(float, re.findall(r"([\d.]+) m", result.stdout))
    assert moved > 0.05 and left < 0.05, result.stdout


def test_every_readme_link_resolves_inside_the_repository():
    targets = re.findall(r"\]\(([^)#]+)\)", README)
    assert targets
    for target in targets:
        assert not target.startswith(("http", "..")), target
        assert (REPOSITORY / target).exists(), target
