"""Ctrl-C at any stage ends with exit 130 and one line, never a traceback, and leaves no
half-written output file."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.conftest import EXAMPLES, ROOT


@pytest.mark.parametrize("delay", [2.5, 5.0])
def test_ctrl_c_exits_130_and_keeps_the_old_output(tmp_path: Path, delay: float) -> None:
    plot = tmp_path / "front.png"
    plot.write_bytes(b"old")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get(
        "PYTHONPATH", "")])}
    proc = subprocess.Popen([sys.executable, "-m", "prefc", "solve",
                             str(EXAMPLES / "garden.pref"), "--front", "--plot", str(plot)],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(delay)  # past start-up (Python's own, which no program can guard): compiling
    # or computing the front, both far from done
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    if proc.returncode == 0:
        pytest.skip("the run finished before the interrupt arrived")
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == ["prefc: interrupted"], err
    assert "Traceback" not in err + out
    assert plot.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["front.png"]


def test_a_ctrl_c_after_the_work_is_ignored(monkeypatch: pytest.MonkeyPatch) -> None:
    """Once the command has finished, a late Ctrl-C (during interpreter shutdown, where Python
    restores the default handler, which would kill the process) must not change its exit."""
    from prefc.cli import core

    monkeypatch.setattr(core, "app", lambda: sys.exit(0))
    before = signal.getsignal(signal.SIGINT)
    try:
        with pytest.raises(SystemExit) as exc:
            core.main()
        assert exc.value.code == 0
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, before)


def test_an_interrupted_run_ends_without_interpreter_finalisation() -> None:
    """After a Ctrl-C the process ends with 130 at once: nothing left by an interrupted stage
    (a worker thread inside a C call) can crash the interpreter's shutdown."""
    script = ("import atexit\n"
              "from prefc.cli import core\n"
              "atexit.register(lambda: print('finalised'))\n"
              "def app():\n"
              "    raise KeyboardInterrupt\n"
              "core.app = app\n"
              "core.main()\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get(
        "PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 130, proc.stderr
    assert "finalised" not in proc.stdout
