"""The documentation: the site builds strictly, every code example runs, the README stays short.

Code examples: every ```python fenced block of README.md and of the site's pages (docs/*.md,
docs/api/*.md; not docs/results/**, which holds result records the site does not build) runs.
The blocks of one page run in order in one namespace, in a fresh interpreter started in the
repository's root, so a page reads like a notebook. A line ``--8<-- "path"`` (the site's snippet
include) is replaced by that file. A block that must not run is marked by an HTML comment on the
line right before its fence, with the reason:

    <!-- no-run: why this block cannot run in the tests -->

Keep those rare. Snippets never write into the package: the files a snippet may write (the
shipped collision spheres, which docs/whole_arm.md shows how to refit) are redirected to copies
in a temporary folder, and a test checks that running the examples leaves every tracked file of
the repository unchanged.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
README_MAX_LINES = 200
FENCE = re.compile(r"^```python\s*$")
NO_RUN = re.compile(r"^<!--\s*no-run:\s*(?P<reason>\S.*?)\s*-->\s*$")
INCLUDE = re.compile(r'^--8<--\s+"(?P<path>[^"]+)"\s*$')


def pyproject() -> dict[str, Any]:
    try:
        import tomllib
    except ImportError:  # Python 3.10
        tomllib = pytest.importorskip("tomli", reason="Python 3.10 without tomli: cannot read pyproject.toml")
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def doc_pages() -> list[Path]:
    """README.md and the pages the site builds, with code examples."""
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "docs" / "api").glob("*.md"))]
    return [p for p in pages if p.is_file()]


def python_blocks(path: Path) -> list[tuple[int, str, str | None]]:
    """(first code line, code, no-run reason or None) of every ```python block of a Markdown file."""
    lines = path.read_text(encoding="utf-8").splitlines()
    out, i = [], 0
    while i < len(lines):
        if FENCE.match(lines[i]):
            start = i + 1
            j = start
            while j < len(lines) and not lines[j].startswith("```"):
                j += 1
            if j == len(lines):
                raise AssertionError(f"{path.name}:{i + 1}: unclosed ```python block")
            marker = NO_RUN.match(lines[i - 1].strip()) if i > 0 else None
            body = []
            for line in lines[start:j]:
                inc = INCLUDE.match(line.strip())
                body.append((ROOT / inc["path"]).read_text(encoding="utf-8") if inc else line)
            out.append((start + 1, "\n".join(body) + "\n", marker["reason"] if marker else None))
            i = j
        i += 1
    return out


def test_python_blocks_parse_the_markers() -> None:
    """The extractor finds blocks, resolves includes and reads the no-run marker with its reason."""
    import tempfile

    text = ("intro\n```python\nx = 1\n```\n<!-- no-run: needs a robot -->\n```python\nraise SystemExit\n```\n"
            '```python\n--8<-- "examples/plain_mujoco_loop.py"\n```\n```bash\nnot python\n```\n')
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "page.md"
        p.write_text(text, encoding="utf-8")
        blocks = python_blocks(p)
    assert [(b[0], b[2]) for b in blocks] == [(3, None), (7, "needs a robot"), (10, None)]
    assert blocks[0][1] == "x = 1\n"
    assert "SafetyFilterCore" in blocks[2][1]


def test_readme_is_short() -> None:
    n = len((ROOT / "README.md").read_text(encoding="utf-8").splitlines())
    assert n <= README_MAX_LINES, f"README.md has {n} lines (at most {README_MAX_LINES}): move detail into docs/"


def test_readme_test_command_is_the_ci_command() -> None:
    """.ci/run runs the README's test command verbatim: the two must stay the same line."""
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    at = next(i for i, line in enumerate(ci) if "README's test command" in line)
    command = next(line.strip() for line in ci[at + 1:] if line.strip() and not line.lstrip().startswith("#"))
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert f"```bash\n{command}\n```" in readme, f"the README's bash blocks lack the CI command {command!r}"
    first = re.findall(r"```bash\n(.*?)\n```", readme, flags=re.S)[:2]
    assert command in first, "the test command is one of the README's two first commands"


PROCESS_WORDS = re.compile(r"\bissues?\s*#?\d+|\bsessions?\b|\bthis round\b|\bcommit [0-9a-f]{7,}", re.I)


def test_the_docs_speak_of_the_product_only() -> None:
    """No issue numbers, work sessions or commit-by-commit history in the README, the changelog
    or the site's pages (history belongs in CHANGELOG.md, by version)."""
    hits = [f"{p.relative_to(ROOT)}:{i}: {line.strip()[:80]}"
            for p in [ROOT / "CHANGELOG.md", *doc_pages()]
            for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1) if PROCESS_WORDS.search(line)]
    assert not hits, "\n".join(hits)


def test_version_is_stated_once() -> None:
    """pyproject's version is the package's __version__ and the changelog's newest entry."""
    version = pyproject()["project"]["version"]
    init = (ROOT / "esocbf_gym" / "__init__.py").read_text(encoding="utf-8")
    assert re.search(rf'^__version__ = "{re.escape(version)}"$', init, flags=re.M), "esocbf_gym.__version__"
    heads = re.findall(r"^## (\S+)", (ROOT / "CHANGELOG.md").read_text(encoding="utf-8"), flags=re.M)
    assert heads and heads[0] == version, f"CHANGELOG.md's newest version {heads[:1]} is not {version}"


def test_docs_extra_is_in_all() -> None:
    extras = pyproject()["project"]["optional-dependencies"]
    assert {"mkdocs", "mkdocs-material", "mkdocstrings[python]"} <= {re.split(r"[=<>]", r)[0] for r in extras["docs"]}
    assert "docs" in re.search(r"\[(.*)\]", extras["all"][0]).group(1).split(",")


def test_no_run_markers_are_rare_and_explained() -> None:
    marked = [(p.name, line, why) for p in doc_pages() for line, _, why in python_blocks(p) if why is not None]
    total = sum(len(python_blocks(p)) for p in doc_pages())
    assert total >= 10, f"only {total} python examples found: the extractor is broken"
    assert len(marked) <= max(2, total // 10), f"too many blocks marked no-run: {marked}"


def _tracked_state() -> str | None:
    """`git status` of the tracked files, or None outside a git checkout."""
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        return None
    r = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT, capture_output=True,
                       text=True, check=False)
    return r.stdout if r.returncode == 0 else None


# Runs one page's blocks in order in one namespace; each block is compiled under the Markdown
# file's name with its own line numbers, so a traceback points at the page's line.
RUNNER = r"""
import json, os, shutil, sys
blocks, sandbox = json.load(open(sys.argv[1], encoding="utf-8")), sys.argv[2]
import esocbf_gym.envs.spec as spec
for name in ("PANDA_SPHERES_PATH",):  # files a snippet may write: copies in the sandbox
    dst = os.path.join(sandbox, os.path.basename(getattr(spec, name)))
    shutil.copyfile(getattr(spec, name), dst)
    setattr(spec, name, dst)
ns = {"__name__": "__main__"}
for where, first, code in blocks:
    exec(compile("\n" * (first - 1) + code, where, "exec"), ns)
"""


@pytest.mark.slow
@pytest.mark.parametrize("page", [p for p in doc_pages() if any(w is None for _, _, w in python_blocks(p))],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_code_examples_run(page: Path, tmp_path: Path) -> None:
    blocks = [(str(page.relative_to(ROOT)), first, code) for first, code, why in python_blocks(page) if why is None]
    spec = tmp_path / "blocks.json"
    spec.write_text(json.dumps(blocks), encoding="utf-8")
    before = _tracked_state()
    env = {**os.environ, "MUJOCO_GL": "egl", "PYTHONHASHSEED": "0"}
    r = subprocess.run([sys.executable, "-c", RUNNER, str(spec), str(tmp_path)], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=900, check=False)
    assert r.returncode == 0, f"an example of {page.name} failed:\n{r.stdout[-3000:]}\n{r.stderr[-6000:]}"
    after = _tracked_state()
    assert before == after, f"the examples of {page.name} changed tracked files:\n{after}"


def test_mkdocs_build_strict(tmp_path: Path) -> None:
    """`mkdocs build --strict`: a broken link, a missing page or anchor, or an API object that
    mkdocstrings cannot find fails; the API pages hold the public names."""
    for module in ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers.python"):
        pytest.importorskip(module, reason=f"{module} is not installed (pip install -e '.[docs]'; [all] has it)")
    site = tmp_path / "site"
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1", "MUJOCO_GL": "egl"}
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(ROOT / "mkdocs.yml"),
                        "-d", str(site)], cwd=ROOT, env=env, capture_output=True, text=True, timeout=600, check=False)
    assert r.returncode == 0, f"mkdocs build --strict failed:\n{r.stdout[-3000:]}\n{r.stderr[-6000:]}"
    api = (site / "api" / "filter" / "index.html").read_text(encoding="utf-8")
    for anchor in ("esocbf_gym.filter.wrapper.ESOCBFSafetyFilter", "esocbf_gym.filter.config.FilterConfig",
                   "esocbf_gym.filter.core.SafetyFilterCore"):
        assert f'id="{anchor}"' in api, f"the API page lacks {anchor}"
    models = (site / "api" / "models" / "index.html").read_text(encoding="utf-8")
    assert 'id="esocbf_gym.models.robot_model.PinocchioRobotModel"' in models
    agents = (site / "api" / "agents" / "index.html").read_text(encoding="utf-8")
    assert 'id="agents.pid.PIDController"' in agents
    # the docstring's doctest is a code block (docs/hooks/doctest_blocks.py), not nested quotes
    assert '<span class="gp">&gt;&gt;&gt; </span>' in agents and "<blockquote>" not in agents
    assert (site / "img" / "episode_strip.png").is_file()
    changelog = (site / "changelog" / "index.html").read_text(encoding="utf-8")
    version = pyproject()["project"]["version"]
    assert version in changelog, "the changelog page includes CHANGELOG.md"
