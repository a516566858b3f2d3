"""The code blocks of ``README.md`` and ``docs/integrations.md`` run as pasted.

**The rule.** A fenced block whose language is ``python`` (also ``py``, ``python3``) is a complete
script: this module saves it to a file in a fresh temporary folder and runs it there in a new
process, ``python <file>.py`` with this interpreter (so ``__name__ == "__main__"``, and
``SubprocVecEnv``'s ``spawn`` workers import the file again, as when a user saves and runs it).
It must exit with status 0 within ``TIMEOUT`` seconds; on failure the test shows its stderr.
The process gets this checkout first on ``PYTHONPATH``, ``MPLBACKEND=Agg`` and, unless set
already, ``OMP_NUM_THREADS=1`` (see ``ENV``); nothing in the block is changed.
Anything else takes another fence language and is not run: shell commands ``bash``, printed
output ``text``, patches ``diff``, interactive sessions ``pycon``, fragments ``text``. Every fence
names its language (``test_every_fence_names_its_language``), so that choice is always explicit.

**Which blocks need other packages.** The imports of each block are read with ``ast`` and
compared with what ``seat_env[all,test]`` requires (``pyproject.toml``): a module of the standard
library, of this project (``seat_env``, ``baselines``, ``train``) or of a distribution those extras
pull in is covered; a module of another distribution (``rl_zoo3``, ``moviepy``, ...) or a
``pkg.sub`` module where ``pkg``'s distribution has an extra named ``sub`` that the project does
not request (``ray.rllib``: the project asks for ``ray[tune]``, not ``ray[rllib]``) is not. A block
with such an import is marked ``integration`` (not in the default run; ``pytest -m integration``)
and skips when those modules do not import here. ``HIDDEN_NEEDS`` adds the few needs no import
shows (``RecordVideo`` writes through ``moviepy``).

**Cost.** A block should finish in seconds (small ``total_timesteps``, short ``episode_duration``);
a longer one is marked ``slow`` by an HTML comment ``<!-- recipe: slow -->`` on the line before
its fence. Test ids are ``file:line:heading`` of the block's opening fence.
"""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from functools import lru_cache
from importlib import metadata
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = ("README.md", "docs/integrations.md")
PYTHON = {"python", "py", "python3"}
TIMEOUT = 300  # s; a cold numba cache costs ~15 s per fresh process, a warm one ~1 s
EXTRAS = ("all", "test")  # what the default suite's environment installs
# needs that no import shows: a name the block uses -> the module it needs
HIDDEN_NEEDS = {"RecordVideo": "moviepy", "progress_bar": "rich"}
# the process a block runs in: this checkout first on the path, no plot windows, and (unless set
# already) one torch/BLAS thread: on a shared 2-core machine torch's two spinning threads made a
# 4096-step PPO run 15x slower (27 s against 1.8 s), which says nothing about the recipe
ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", **os.environ, "MPLBACKEND": "Agg",
       "PYTHONPATH": os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)}


# ------------------------------------------------------------------ Markdown
@dataclass(frozen=True)
class Block:
    path: str       # relative to the repository root
    line: int       # 1-based line of the opening fence
    heading: str    # the nearest heading above it
    lang: str       # the fence's language ("" if none)
    code: str
    marks: frozenset[str]  # from <!-- recipe: ... --> on the line before the fence

    @property
    def id(self) -> str:
        slug = re.sub(r"[^a-z0-9]+", "-", self.heading.lower()).strip("-") or "top"
        return f"{self.path}:{self.line}:{slug}"


OPEN = re.compile(r"^(?P<indent>\s*)(?P<fence>`{3,}|~{3,})(?P<info>.*)$")
HEADING = re.compile(r"^ {0,3}#{1,6}\s+(?P<title>.*?)(?:\s+#+)?\s*$")
MARKS = re.compile(r"<!--\s*recipe:\s*(?P<marks>[\w ,-]*?)\s*-->")


def code_blocks(text: str, path: str = "<text>") -> list[Block]:
    """The fenced code blocks of a CommonMark text (backtick or tilde fences, indented ones in
    list items included), each with its line, language and the heading it sits under."""
    blocks: list[Block] = []
    lines = text.splitlines()
    heading, i = "", 0
    while i < len(lines):
        m = OPEN.match(lines[i])
        if m and not (m["fence"][0] == "`" and "`" in m["info"]):
            indent, fence = len(m["indent"]), m["fence"]
            close = re.compile(rf"^\s*{re.escape(fence[0])}{{{len(fence)},}}\s*$")
            previous = next((lines[k] for k in range(i - 1, -1, -1) if lines[k].strip()), "")
            marks = MARKS.search(previous)
            body, j = [], i + 1
            while j < len(lines) and not close.match(lines[j]):
                body.append(lines[j][indent:] if not lines[j][:indent].strip() else lines[j].lstrip())
                j += 1
            lang = m["info"].strip().split()[0].lower() if m["info"].strip() else ""
            blocks.append(Block(path, i + 1, heading, lang, "\n".join(body) + "\n",
                                frozenset(re.split(r"[\s,]+", marks["marks"])) - {""} if marks else frozenset()))
            i = j + 1
            continue
        if h := HEADING.match(lines[i]):
            heading = h["title"]
        i += 1
    return blocks


def _document_blocks() -> list[Block]:
    blocks = []
    for name in DOCUMENTS:
        path = ROOT / name
        if path.exists():  # README.md may be mid-rewrite
            blocks += code_blocks(path.read_text(encoding="utf-8"), name)
    return blocks


# ------------------------------------------------------------------ what the project installs
def _project_requirements() -> tuple[str, list[str], dict[str, list[str]]]:
    """(name, dependencies, optional dependencies) of the project, from pyproject.toml (the
    source) or, on Python 3.10 without tomllib, from the installed metadata."""
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        tomllib = None
    if tomllib is not None:
        project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
        return project["name"], project.get("dependencies", []), project.get("optional-dependencies", {})
    name, dist = "seat_env", metadata.distribution("seat_env")
    reqs = [Requirement(r) for r in dist.requires or []]

    def bare(r: Requirement) -> str:
        r = Requirement(str(r))
        r.marker = None
        return str(r)

    base = [bare(r) for r in reqs if not r.marker or r.marker.evaluate({"extra": ""})]
    optional = {e: [bare(r) for r in reqs if r.marker and r.marker.evaluate({"extra": e})
                    and not r.marker.evaluate({"extra": ""})]
                for e in dist.metadata.get_all("Provides-Extra") or []}
    return name, base, optional


def _dist_extras(dist: str, extras: set[str]) -> set[str]:
    """``extras`` of an installed distribution, closed under its own self-references
    (``ray[tune]`` asking for ``ray[data]`` ...)."""
    try:
        reqs = [Requirement(r) for r in metadata.distribution(dist).requires or []]
    except metadata.PackageNotFoundError:
        return extras
    todo, done = list(extras), set()
    while todo:
        extra = todo.pop()
        if extra in done:
            continue
        done.add(extra)
        for r in reqs:
            if canonicalize_name(r.name) == dist and r.marker and r.marker.evaluate({"extra": extra}):
                todo += [canonicalize_name(e) for e in r.extras]
    return done


@lru_cache(maxsize=None)
def provided() -> dict[str, set[str]]:
    """{distribution: the extras of it} that ``pip install seat_env[all,test]`` installs."""
    name, base, optional = _project_requirements()
    me, out = canonicalize_name(name), {}
    todo, seen = [*base, *[r for e in EXTRAS for r in optional.get(e, [])]], set(EXTRAS)
    while todo:
        req = Requirement(todo.pop())
        if req.marker and not req.marker.evaluate({"extra": ""}):
            continue
        dist = canonicalize_name(req.name)
        if dist == me:
            for e in req.extras - seen:
                seen.add(e)
                todo += optional.get(e, [])
        else:
            out.setdefault(dist, set()).update(canonicalize_name(e) for e in req.extras)
    return {dist: _dist_extras(dist, extras) for dist, extras in out.items()}


@lru_cache(maxsize=None)
def _module_dists() -> dict[str, list[str]]:
    return {k: [canonicalize_name(d) for d in v] for k, v in metadata.packages_distributions().items()}


LOCAL = {p.name for p in ROOT.iterdir() if (p / "__init__.py").is_file()}  # seat_env, baselines, train


def missing_requirement(module: str) -> str | None:
    """What ``module`` needs beyond ``seat_env[all,test]`` (``"rl_zoo3"``, ``"ray[rllib]"``), or
    None when those extras provide it."""
    top, *rest = module.split(".")
    if top in sys.stdlib_module_names or top in LOCAL or top == "__future__":
        return None
    dists = _module_dists().get(top)
    if not dists:
        return top  # not installed here, so no requirement of ours installed it
    have = provided()
    ours = [d for d in dists if d in have]
    if not ours:
        return dists[0]
    if rest:
        sub = canonicalize_name(rest[0])
        for dist in ours:
            declared = {canonicalize_name(e) for e in metadata.distribution(dist).metadata.get_all("Provides-Extra") or []}
            if sub in declared and sub not in have[dist]:
                return f"{dist}[{sub}]"
    return None


def imported_modules(code: str) -> list[str]:
    """The absolute modules a block imports (``from a import b`` gives ``a`` and ``a.b``, since
    ``b`` may be a submodule), then the modules of ``HIDDEN_NEEDS`` it uses."""
    try:
        tree = ast.parse(code)
    except SyntaxError:
        return []  # running it shows the error
    found: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found += [node.module] + [f"{node.module}.{a.name}" for a in node.names if a.name != "*"]
        names = {getattr(node, "id", None), getattr(node, "attr", None), getattr(node, "arg", None),
                 node.name.rsplit(".", 1)[-1] if isinstance(node, ast.alias) else None}
        found += [HIDDEN_NEEDS[n] for n in names if n in HIDDEN_NEEDS]
    return list(dict.fromkeys(found))


def needs(code: str) -> dict[str, str]:
    """{module the block imports: the requirement it needs beyond seat_env[all,test]}."""
    out = {}
    for module in imported_modules(code):
        req = missing_requirement(module)
        # "from a import b" also lists "a.b": keep it only if b makes a difference (an extra)
        if req is not None and not any(module.startswith(m + ".") and out[m] == req for m in out):
            out[module] = req
    return out


# ------------------------------------------------------------------ the tests
def _params():
    params = []
    for block in _document_blocks():
        if block.lang not in PYTHON:
            continue
        marks = [pytest.mark.integration] if needs(block.code) else []
        marks += [pytest.mark.slow] if "slow" in block.marks else []
        params.append(pytest.param(block, id=block.id, marks=marks))
    return params


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(args, cwd=cwd, env=ENV, capture_output=True, text=True, timeout=TIMEOUT)


def _tail(text: str, head: int = 4000, tail: int = 8000) -> str:
    """The start and the end of a long stream (a worker's first error may be far above the
    parent's last traceback)."""
    return text if len(text) <= head + tail else f"{text[:head]}\n[... {len(text) - head - tail} chars ...]\n{text[-tail:]}"


@pytest.mark.parametrize("block", _params())
def test_block_runs_as_a_script(block: Block, tmp_path: Path):
    required = needs(block.code)
    if required:  # skip when the packages are not here (a spec is not enough: ray.rllib exists without its deps)
        probe = "import importlib, sys\nfor m in sys.argv[1:]:\n    try:\n        importlib.import_module(m)\n" \
                "    except Exception as e:\n        print(m, type(e).__name__, e)\n"
        out = _run([sys.executable, "-c", probe, *required], tmp_path)
        if out.stdout.strip() or out.returncode:
            pytest.skip(f"needs {sorted(set(required.values()))}: {out.stdout.strip() or out.stderr[-500:]}")
    script = tmp_path / f"recipe_{re.sub(r'[^A-Za-z0-9]+', '_', block.path)}_{block.line}.py"
    script.write_text(block.code, encoding="utf-8")
    try:
        out = _run([sys.executable, str(script)], tmp_path)
    except subprocess.TimeoutExpired as e:
        stderr = e.stderr.decode(errors="replace") if isinstance(e.stderr, bytes) else e.stderr or ""
        pytest.fail(f"{block.id} ran past {TIMEOUT} s\n--- stderr ---\n{_tail(stderr)}", pytrace=False)
    assert out.returncode == 0, (f"{block.id} exited with status {out.returncode}\n--- stderr ---\n"
                                 f"{_tail(out.stderr)}\n--- stdout ---\n{_tail(out.stdout, 500, 1500)}")


@pytest.mark.parametrize("path", DOCUMENTS)
def test_every_fence_names_its_language(path: str):
    """A bare fence would leave open whether the block is a script (``python``) or not."""
    if not (ROOT / path).exists():
        pytest.skip(f"{path} is not there")
    bare = [b.id for b in code_blocks((ROOT / path).read_text(encoding="utf-8"), path) if not b.lang]
    assert not bare, f"fences without a language (use python, bash, text, ...): {bare}"


def test_the_integration_recipes_are_found():
    blocks = [b for b in _document_blocks() if b.path == "docs/integrations.md" and b.lang in PYTHON]
    headings = {b.heading for b in blocks}
    assert len(blocks) >= 5 and {"stable-baselines3", "Gymnasium"} <= headings, headings
    guarded = [b for b in blocks if "SubprocVecEnv" in b.code]
    assert guarded and all('if __name__ == "__main__":' in b.code for b in guarded)


def test_markdown_parser():
    text = ("# Top\n\n```python\nprint(1)\n```\n\n## Sub `x` ##\n\n<!-- recipe: slow -->\n"
            "~~~~py\n```\nnot a close\n~~~~\n\n* item\n\n  ```bash\n  echo hi\n    indented\n  ```\n\n"
            "````\n```python\nnested\n```\n````\n\nInline ```code``` is no fence.\n\n```text\nunclosed\n")
    blocks = code_blocks(text, "t.md")
    assert [(b.line, b.heading, b.lang, b.code, b.marks) for b in blocks] == [
        (3, "Top", "python", "print(1)\n", frozenset()),
        (10, "Sub `x`", "py", "```\nnot a close\n", frozenset({"slow"})),
        (17, "Sub `x`", "bash", "echo hi\n  indented\n", frozenset()),
        (22, "Sub `x`", "", "```python\nnested\n```\n", frozenset()),
        (30, "Sub `x`", "text", "unclosed\n", frozenset()),
    ]
    assert blocks[0].id == "t.md:3:top" and blocks[1].id == "t.md:10:sub-x"


def test_integration_is_decided_by_the_imports():
    covered = "import gymnasium as gym\nimport numpy, os\nfrom stable_baselines3 import PPO\n" \
              "from seat_env.envs.sb3 import make_sb3_vec_env\nimport ray\nfrom ray import tune\nimport yaml\n"
    assert needs(covered) == {}
    assert needs("from ray.rllib.algorithms.ppo import PPOConfig\n") == {"ray.rllib.algorithms.ppo": "ray[rllib]"}
    assert needs("from ray import rllib\n") == {"ray.rllib": "ray[rllib]"}
    assert needs("import rl_zoo3\n") == {"rl_zoo3": "rl_zoo3"}
    assert needs("from gymnasium.wrappers import RecordVideo\n") == {"moviepy": "moviepy"}
    assert needs("def broken(:\n") == {}
