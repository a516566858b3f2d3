"""The README's own usage snippet runs as printed (a new user's first lines must work)."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_the_use_snippet_runs_without_warnings(capsys):
    text = README.read_text()
    use = text[text.index("\n## Use\n"):]
    snippet = re.search(r"```python\n(.*?)```", use, re.S).group(1)
    assert "gym.make(" in snippet and "policy.predict" in snippet
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        namespace: dict = {}
        exec(compile(snippet, str(README), "exec"), namespace)  # noqa: S102 - the repository's own README
    # an out-of-date id or a deprecated call of this project's: the README must not show one
    packages = [README.parent / name for name in ("seat_env", "baselines", "train")]
    ours = [str(w.message) for w in caught if "SeatEnv/" in str(w.message)
            or any(Path(w.filename).resolve().is_relative_to(p) for p in packages)]
    assert not ours, ours
    tracking, comfort = map(float, capsys.readouterr().out.split())
    assert 0.0 < tracking < 0.01 and 0.0 < comfort < 10.0  # an episode of smc_qft: m and m/s^2
    assert namespace["venv"].num_envs == 4096
