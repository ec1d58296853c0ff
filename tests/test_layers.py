"""The layers of the architecture (pyproject.toml, [tool.importlinter]) hold: import-linter over the package."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_import_contracts_are_kept():
    run = "import sys; from importlinter.cli import lint_imports_command; sys.argv = ['lint-imports', '--no-cache']; " \
          "lint_imports_command()"
    out = subprocess.run([sys.executable, "-c", run], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0 and " 0 broken" in out.stdout, out.stdout + out.stderr
    assert out.stdout.count(" KEPT") >= 8  # every contract of pyproject.toml was checked
