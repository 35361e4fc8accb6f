"""Every code example of the site and the README runs, at a tiny size, in page order (tests/docs/doc_examples.py)."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
import tomllib
from pathlib import Path

import doc_examples as examples
import pytest

CI_SCRIPT = (examples.ROOT / ".ci" / "run").read_text()
EXTRAS = tomllib.loads((examples.ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]


def _env() -> dict[str, str]:
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env['PATH']}"
    return env


def _run(args: list[str] | str, cwd: Path, what: str) -> None:
    done = subprocess.run(args, cwd=cwd, env=_env(), shell=isinstance(args, str), capture_output=True, text=True,
                          timeout=900)
    assert done.returncode == 0, f"{what} failed ({done.returncode}):\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"


def check_unrun(command: str, cwd: Path) -> None:
    """A command the docs show that the test does not run, checked another way; AssertionError if unknown."""
    words = shlex.split(command, comments=True)
    plain = " ".join(words)
    if plain in ("python3 -m venv .venv", ". .venv/bin/activate", "ruff check .", "mkdocs build --strict",
                   "python -m pytest -n 2"):
        assert plain in CI_SCRIPT, f"{plain!r} is not what .ci/run runs"
    elif words[:2] == ["pip", "install"]:
        target = words[-1]
        extras = re.fullmatch(r"\.(?:\[([\w,-]+)\])?", target)
        assert extras, f"unexpected install target {target!r}"
        for extra in filter(None, (extras.group(1) or "").split(",")):
            assert extra in EXTRAS, f"no extra {extra!r} in pyproject.toml"
    elif words[:3] == ["python", "-m", "pytest"]:
        assert words[3:] == ["-n", "2", "-m", "not slow"]  # the fast tier: the marker exists
        assert "slow:" in (examples.ROOT / "pyproject.toml").read_text()
    elif words[:2] == ["mkdocs", "serve"]:
        assert (examples.ROOT / "mkdocs.yml").exists()  # the strict build test serves the same site
    elif words[0] == "tensorboard":
        logdir = cwd / words[words.index("--logdir") + 1]
        assert list(logdir.rglob("events.out.tfevents.*")), f"no TensorBoard events in {logdir}"
    elif words[:2] == ["ray", "start"] or (words[0] == "gymlab" and "ray" in words):
        # a Ray cluster: tests/ray/ starts real ones (in a loopback-only network namespace)
        assert (examples.ROOT / "tests" / "ray").is_dir()
    elif words[0] == "python" and words[1].startswith("bench/"):
        assert (examples.ROOT / words[1]).exists(), f"no {words[1]}"
    else:
        raise AssertionError(f"an example the docs tests do not know how to run: {command!r}")


def run_page(page: Path, cwd: Path) -> int:
    """Run every example of `page` in `cwd`; the number of blocks run."""
    ran = 0
    (cwd / "docs").symlink_to(examples.DOCS)  # pages name the spec files under docs/tuning/
    for i, block in enumerate(examples.blocks(page)):
        if block.title and "not run" in block.title:
            continue  # a contract's signatures, marked so on the page
        if block.lang == "python":
            script = cwd / f"example_{i}.py"
            script.write_text(examples.shrink_python(block.code))
            _run([sys.executable, script.name], cwd, f"{page.name} block {i}:\n{block.code}")
        elif block.lang == "bash":
            for command in examples.commands(block):
                if command.startswith("gymlab") and "ray" not in shlex.split(command, comments=True):
                    _run(examples.shrink_gymlab(command), cwd, f"{page.name}: {command}")
                else:
                    check_unrun(command, cwd)
        elif block.lang == "yaml" and block.title:
            (cwd / block.title).write_text(block.code)
        else:
            continue
        ran += 1
    return ran


PAGES = [p for p in examples.pages()
         if any(b.lang in ("python", "bash") and "not run" not in (b.title or "") for b in examples.blocks(p))]


@pytest.mark.slow
@pytest.mark.parametrize("page", PAGES, ids=[p.relative_to(examples.ROOT).as_posix() for p in PAGES])
def test_the_examples_of_a_page_run(page, tmp_path):
    assert run_page(page, tmp_path) > 0


# What a module's docstring example expects to exist (the folder it loads).
DOCSTRING_SETUP = {
    "gymlab.store.results": "gymlab train dqn CartPole-v0 --runs 2 --episodes 3 --out results/dqn-CartPole-v0 -q",
}


@pytest.mark.slow
@pytest.mark.parametrize("module", ["gymlab.workflows.api", "gymlab.store.results"])
def test_the_docstring_examples_of_the_api_reference_run(module, tmp_path):
    assert module in examples.reference_script()["API_MODULES"]
    codes = examples.docstring_examples(module)
    assert codes
    if module in DOCSTRING_SETUP:
        _run(DOCSTRING_SETUP[module], tmp_path, f"setup of {module}")
    for i, code in enumerate(codes):
        (tmp_path / f"doc_{i}.py").write_text(examples.shrink_python(code))
        _run([sys.executable, f"doc_{i}.py"], tmp_path, f"{module} docstring example {i}:\n{code}")


def test_every_api_module_with_a_docstring_example_is_run():
    gen = examples.reference_script()
    with_examples = {m for m in gen["API_MODULES"] if examples.docstring_examples(m)}
    assert with_examples == {"gymlab.workflows.api", "gymlab.store.results"}


def test_the_shrinking_keeps_the_command_and_its_order():
    assert examples.shrink_gymlab("gymlab train dqn CartPole-v0 --runs 20 --episodes 400 --out x  # c") == (
        "gymlab train dqn CartPole-v0 --runs 2 --episodes 8 --out x")
    assert examples.shrink_gymlab("gymlab train dqn Acrobot-v1 --preset tuned") == (
        "gymlab train dqn Acrobot-v1 --preset tuned --episodes 4 --runs 2")
    assert examples.shrink_python('gymlab.train("dqn", "x", runs=20, episodes=1_000)') == (
        'gymlab.train("dqn", "x", runs=2, episodes=20)')
    # what tests/test_reproduce.py and tests/reference/ run whole is left out (the page's value still parsed)
    assert examples.shrink_gymlab("gymlab reproduce --out q --runs 3 --ablation-runs 2 --episodes 60") == (
        "gymlab reproduce --out q --runs 2 --ablation-runs 2 --episodes 2 --episodes 4 --ablation-runs 0 "
        "--no-faithfulness --no-searches")
    assert examples.shrink_gymlab("gymlab faithfulness --out faith") == "gymlab faithfulness --out faith --no-parity"


def test_an_unknown_kind_of_command_fails_the_page(tmp_path):
    with pytest.raises(AssertionError, match="do not know how to run"):
        check_unrun("curl http://example.org", tmp_path)
    with pytest.raises(AssertionError, match="no extra"):
        check_unrun('pip install -e ".[nonexistent]"', tmp_path)


def test_the_readme_test_command_is_what_ci_runs():
    readme = (examples.ROOT / "README.md").read_text()
    tests_block = [b for b in examples.blocks(examples.ROOT / "README.md") if "pytest" in b.code]
    assert tests_block and tests_block[0].code.strip() in CI_SCRIPT
    assert len(readme.splitlines()) <= 120
