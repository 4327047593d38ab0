"""The command line and pyproject's optional extras: ``inbetween --version``; a command whose
extra is not installed says in one line which one to install (exit status 2, no traceback);
:data:`inbetween.cli.EXTRAS` names the same modules as the extras' requirements."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import pytest

from inbetween.cli import EXTRAS, main

PYPROJECT = Path(__file__).resolve().parents[3] / "pyproject.toml"


def test_version_is_the_installed_distributions(capsys) -> None:
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out == f"inbetween {metadata.version('inbetween')}\n"


def test_a_missing_extra_is_one_line_naming_it(tmp_path) -> None:
    """The studio with wsproto absent (``None`` in sys.modules: its import fails as a missing
    module's does)."""
    code = ("import sys\nsys.modules['wsproto'] = None\n"
            "from inbetween.cli import main\nraise SystemExit(main(['studio']))\n")
    run = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                         text=True, timeout=120)
    assert (run.returncode, run.stderr) == (
        2, "inbetween studio needs the studio extra: pip install 'inbetween[studio]'\n")


@pytest.mark.skipif(not PYPROJECT.exists(), reason="needs the source checkout's pyproject.toml")
def test_the_table_names_the_modules_of_the_extras_requirements() -> None:
    extras = tomllib.loads(PYPROJECT.read_text())["project"]["optional-dependencies"]
    for extra in set(EXTRAS.values()):
        names = {re.match(r"[\w-]+", r).group(0).lower() for r in extras[extra]}
        assert names == {m for m, e in EXTRAS.items() if e == extra}, extra
