"""Every tutorial runs as written: its TOML blocks marked ``# file: NAME`` are written, its
``console`` lines (``$ ...``) run in a shell and must succeed, its Python blocks run in order in
one namespace, asserting what the page shows. They run in a fresh folder holding a copy of
``examples/``, with the installed ``pantosim`` first on the PATH."""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

TUTORIALS = sorted(page for page in (ROOT / "docs" / "tutorials").glob("*.md") if page.stem != "index")
BLOCK = re.compile(r"^```(\w+)\n(.*?)^```$", re.MULTILINE | re.DOTALL)


def blocks(page: Path) -> list[tuple[str, str]]:
    return [(match.group(1), match.group(2)) for match in BLOCK.finditer(page.read_text(encoding="utf-8"))]


def run_page(page: Path, folder: Path) -> None:
    shutil.copytree(ROOT / "examples", folder / "examples")
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    namespace: dict = {}
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        for language, text in blocks(page):
            if language == "toml" and text.startswith("# file: "):
                name = text.splitlines()[0].removeprefix("# file: ").strip()
                (folder / name).write_text(text, encoding="utf-8")
            elif language == "console":
                for line in text.splitlines():
                    if line.startswith("$ "):
                        done = subprocess.run(line[2:], shell=True, cwd=folder, env=env, capture_output=True,
                                              text=True, timeout=600)
                        assert done.returncode == 0, f"{page.name}: {line}\n{done.stdout}\n{done.stderr}"
            elif language == "python":
                exec(compile(text, f"{page.name}:python", "exec"), namespace)  # noqa: S102 (the page's own code)
    finally:
        os.chdir(cwd)


def test_every_tutorial_has_something_to_run_and_to_check():
    assert {page.stem for page in TUTORIALS} >= {"paper", "rigid-line", "flexible", "monte-carlo", "stepping"}
    for page in TUTORIALS:
        python = [text for language, text in blocks(page) if language == "python"]
        assert python and any("assert " in text for text in python), page.name


@pytest.mark.slow
@pytest.mark.parametrize("page", TUTORIALS, ids=lambda p: p.stem)
def test_tutorial_runs_as_written(page, tmp_path):
    run_page(page, tmp_path)


@pytest.mark.slow
def test_the_readmes_case_and_python_work_as_written(tmp_path):
    """The README's ten-line case runs with ``pantosim run``, and its Python example runs."""
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    found = dict(blocks(ROOT / "README.md"))
    (tmp_path / "line.toml").write_text(found["toml"], encoding="utf-8")
    done = subprocess.run([Path(sys.executable).parent / "pantosim", "run", "line.toml", "--quiet"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "results" / "line" / "forces.png").exists()
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        namespace: dict = {}
        exec(compile(found["python"], "README.md:python", "exec"), namespace)  # noqa: S102
    finally:
        os.chdir(cwd)
    assert namespace["result"].success and 120 < namespace["leading"]["mean"] < 140  # F0 of the paper's law at 200
