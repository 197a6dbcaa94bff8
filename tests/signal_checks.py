"""What the SIGTERM tests share (issue 30): run a command line in its own process, send it
SIGTERM once it is at work, and check that it ended as Ctrl-C ends it: one line, exit 143,
no temporary file left, every process it started gone."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

TERMINATED_LINE = "error: terminated (SIGTERM); re-run the same command to resume"
DATA = [sys.executable, "-c", "from simxr_data.cli import main; main()"]
BENCH = [sys.executable, "-c", "from simxr_bench.cli import main; main()"]


def children(pid: int) -> list:
    """Every process ``pid`` started (workers, resource tracker), recursively."""
    psutil = pytest.importorskip("psutil")
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def wait_for(condition: Callable[[], object], timeout: float = 180.0, what: str = "") -> None:
    deadline = time.time() + timeout
    while time.time() < deadline:
        if condition():
            return
        time.sleep(0.02)
    pytest.fail(f"timed out waiting for {what}")


def temporaries(folder: Path) -> list[Path]:
    """The hidden ``.*.tmp`` files anywhere under ``folder``."""
    return sorted(folder.rglob(".*.tmp")) if folder.exists() else []


def terminate_when(
    command: list[str],
    ready: Callable[[subprocess.Popen], object],
    what: str,
    group: bool = False,
    timeout: float = 60.0,
) -> tuple[str, list]:
    """Start ``command``, wait until ``ready(proc)``, send SIGTERM (to the process, or with
    ``group`` to its process group, as ``timeout`` and schedulers do) and check the outcome;
    returns (stderr, the processes it had started)."""
    psutil = pytest.importorskip("psutil")
    proc = subprocess.Popen(command, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: proc.poll() is not None or ready(proc), what=what)
        assert proc.poll() is None, f"ended before it was {what}: {proc.communicate()[1]}"
        started = children(proc.pid)
        if group:
            os.killpg(proc.pid, signal.SIGTERM)
        else:
            os.kill(proc.pid, signal.SIGTERM)
        try:
            _, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            pytest.fail(f"did not end within {timeout} s of SIGTERM")
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 143, (proc.returncode, err)
    assert "Traceback" not in err, err
    assert err.strip().splitlines()[-1].split("\r")[-1] == TERMINATED_LINE, err
    assert sum(line.startswith("error:") for line in err.replace("\r", "\n").splitlines()) == 1, err
    _, alive = psutil.wait_procs(started, timeout=10)
    assert not alive, [c.cmdline() for c in alive]
    return err, started
