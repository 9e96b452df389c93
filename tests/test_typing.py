"""The package and a user's script type-check with ``mypy --strict``.

``python/cohydra`` is checked against the stub of the extension module (``_core.pyi``, compared with
the runtime module by ``tests/test_stubs.py``) and the stubs of its typed dependencies (the ``test``
extra installs mypy, pandas-stubs and types-tqdm); ``tests/typing/user_script.py`` uses the public
API as a user would. The settings are ``[tool.mypy]`` of pyproject.toml. mypy runs in-process with
a fresh cache under the test's ``tmp_path`` (nothing is reused between runs): about 20 s here.
"""

from __future__ import annotations

from pathlib import Path

from mypy import api

ROOT = Path(__file__).resolve().parents[1]


def test_mypy_strict_passes(tmp_path: Path) -> None:
    args = ["--strict", "--config-file", str(ROOT / "pyproject.toml"), "--cache-dir", str(tmp_path / "mypy-cache"),
            str(ROOT / "python" / "cohydra"), str(ROOT / "tests" / "typing" / "user_script.py")]
    stdout, stderr, status = api.run(args)
    assert status == 0, f"mypy --strict failed (exit {status}):\n{stdout}{stderr}"
