"""The README's Python example runs as printed (its files provided by the session's fixtures)."""
import os
import pathlib
import re
import subprocess
import sys

README = pathlib.Path(__file__).resolve().parents[3] / "README.md"


def readme_example():
    text = README.read_text()
    section = text[text.index("\n## Python\n"):]
    section = section[:section.index("\n## ", 1)]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_readme_example_runs(model_file, approach_capture, tmp_path):
    code = readme_example()
    assert len(code.strip().splitlines()) <= 12
    # The example's box.agm and samples/box_approach: the session's model and rendered approach.
    (tmp_path / "box.agm").symlink_to(model_file)
    (tmp_path / "samples").mkdir()
    (tmp_path / "samples" / "box_approach").symlink_to(approach_capture)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, check=True,
                         capture_output=True, text=True).stdout
    assert "camera_from_object" in out and "box" in out, out
