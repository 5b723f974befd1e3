"""The command line's start: the console script names the launcher, and importing the package,
its command line or its launcher leaves the process's signal handlers alone, whatever the
process's name (the start-up signal tests themselves are in test_hostile.py and
test_outputs_and_readers.py)."""

import os
import subprocess
import sys
import tomllib
from importlib import import_module
from pathlib import Path

ROOT = Path(__file__).parent.parent
SRC = str(ROOT / "src")


def test_the_console_script_is_the_launcher():
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    module, _, name = scripts["irb6-plan"].partition(":")
    assert (module, name) == ("irb6_plan.__main__", "run")
    assert callable(getattr(import_module(module), name))


def test_importing_the_command_line_installs_no_signal_handler():
    """A process named irb6-plan (as the console script is) that only imports: every
    termination signal keeps its disposition."""
    code = (
        "import signal, sys\n"
        "sys.argv[0] = '/usr/bin/irb6-plan'\n"
        "names = ('SIGINT', 'SIGTERM', 'SIGHUP', 'SIGQUIT')\n"
        "before = [signal.getsignal(getattr(signal, n)) for n in names]\n"
        "import irb6_plan, irb6_plan.cli, irb6_plan.__main__\n"
        "after = [signal.getsignal(getattr(signal, n)) for n in names]\n"
        "print(before == after, 'numpy' in sys.modules)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                       env=dict(os.environ, PYTHONPATH=SRC))
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["True", "False"]
