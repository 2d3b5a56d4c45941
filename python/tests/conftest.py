import os
import subprocess

import pytest

SOURCE = os.environ.get("PCMPC_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
CLI = os.environ.get("PCMPC_CLI", os.path.join(SOURCE, "build", "framework", "pcmpc"))


def example(name):
    return os.path.join(SOURCE, "examples", name)


def run_cli(*args):
    """Runs the pcmpc command; returns (exit status, stdout + stderr)."""
    p = subprocess.run([CLI, *args], capture_output=True, text=True)
    return p.returncode, p.stdout + p.stderr


@pytest.fixture(scope="session")
def cs1():
    import pcmpc

    return pcmpc.load(example("cs1-linear.json"))
