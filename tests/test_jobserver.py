"""The job server (pictune.study.jobserver): a local study's jobs run in forks of one warm process.

A stand-in for Snakemake (a script named ``snakemake``, the process a server belongs to) starts job
processes (clients) that hand a job function of a module of this test's own to the server. Each test
checks what a job of the workflow relies on: that the job ran in a fork and not in its client, that
its output, errors and exit status are the client's, that signals and a killed client reach it, that
the server ends with its Snakemake process, and that nothing is served where it must not be.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import psutil
import pytest

from pictune.study import jobserver

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the job server is Linux-only")

JOBS = """
import os, sys, time
from pictune.study import jobserver

def record(smk):
    Path = __import__("pathlib").Path
    Path(smk["out"]).write_text(f"{os.getpid()} {jobserver.served()} {__import__('gc').get_freeze_count()}")
    print("the job's own output")

def fails(smk):
    raise ValueError("the job's own error")

def exits(smk):
    sys.exit(3)

def sleeps(smk):
    __import__("pathlib").Path(smk["out"]).write_text(str(os.getpid()))
    time.sleep(60)
"""

# A job process as the workflow's scripts are: hand the job over, or run it here when not served.
CLIENT = """
import os, sys
sys.path.insert(0, sys.argv[1])
from pictune.study import jobserver
import testjobs
smk = {"out": sys.argv[3]}
status = jobserver.delegate("testjobs", sys.argv[2], smk)
if status is None:
    print(f"ran in its own process {os.getpid()}")
    getattr(testjobs, sys.argv[2])(smk)
    status = 0
sys.exit(status)
"""

# The stand-in for Snakemake: runs or starts clients on request (one JSON line each), answering with
# one JSON line.
OWNER = """
import json, subprocess, sys
started = {}
for line in sys.stdin:
    cmd = json.loads(line)
    if cmd["op"] == "run":
        done = subprocess.run(cmd["argv"], capture_output=True, text=True, env=cmd["env"])
        print(json.dumps({"rc": done.returncode, "out": done.stdout, "err": done.stderr}), flush=True)
    elif cmd["op"] == "start":
        p = subprocess.Popen(cmd["argv"], env=cmd["env"])
        started[p.pid] = p
        print(json.dumps({"pid": p.pid}), flush=True)
    elif cmd["op"] == "wait":
        print(json.dumps({"rc": started[cmd["pid"]].wait()}), flush=True)
"""


def _servers(owner: int) -> list:
    """The job server processes of Snakemake process ``owner`` (by their command line)."""
    return [p for p in psutil.process_iter(["cmdline"]) if f"serve({owner})" in " ".join(p.info["cmdline"] or [])]


class Owner:
    """The stand-in Snakemake process, and the clients it runs."""

    def __init__(self, tmp: Path, env: dict):
        (tmp / "testjobs.py").write_text(textwrap.dedent(JOBS))
        (tmp / "bin").mkdir()
        (tmp / "bin" / "snakemake").write_text(OWNER)
        self.tmp, self.env = tmp, env
        self.proc = subprocess.Popen(
            [sys.executable, str(tmp / "bin" / "snakemake")],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            cwd=tmp,
            env=env,
        )

    def _ask(self, **cmd) -> dict:
        self.proc.stdin.write(json.dumps(cmd) + "\n")
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())

    def argv(self, job, out="out.txt"):
        return [sys.executable, "-c", CLIENT, str(self.tmp), job, str(self.tmp / out)]

    def run(self, job, out="out.txt", env=None) -> dict:
        return self._ask(op="run", argv=self.argv(job, out), env=env or self.env)

    def start(self, job, out="out.txt") -> int:
        return self._ask(op="start", argv=self.argv(job, out), env=self.env)["pid"]

    def wait(self, pid) -> int:
        return self._ask(op="wait", pid=pid)["rc"]

    def server(self, timeout=30.0) -> psutil.Process:
        """The server of this owner, once it serves (started by the first client that found none)."""
        addr = self._address()
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            sock = jobserver._connect(addr)
            if sock is not None:
                sock.close()  # a connection that sends nothing: the server's fork of it just ends
                break
            time.sleep(0.1)
        else:
            raise AssertionError(f"no job server for owner {self.proc.pid} after {timeout} s")
        return next(iter(_servers(self.proc.pid)))

    def _address(self):
        old = dict(os.environ)
        os.environ.clear()
        os.environ.update(self.env)
        try:
            return jobserver.address(self.proc.pid)
        finally:
            os.environ.clear()
            os.environ.update(old)

    def close(self):
        self.proc.stdin.close()
        self.proc.wait(timeout=30)


@pytest.fixture
def owner(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in (jobserver.ENV, "SLURM_JOB_ID")}
    o = Owner(tmp_path, env)
    yield o
    if o.proc.poll() is None:
        o.close()


def _served(owner) -> dict:
    """The server up, by a first client that runs its own job (no server was there)."""
    first = owner.run("record")
    assert first["rc"] == 0 and "ran in its own process" in first["out"], first
    owner.server()
    return first


def test_a_job_runs_in_a_fork_of_the_server_with_its_clients_output_and_status(owner):
    _served(owner)
    done = owner.run("record", out="served.txt")
    assert done["rc"] == 0, done
    assert "ran in its own process" not in done["out"]
    assert "the job's own output" in done["out"]  # the fork wrote to its client's standard output
    pid, served, frozen = (owner.tmp / "served.txt").read_text().split()
    assert served == "True"
    assert int(frozen) > 10_000  # the server's preloaded heap, frozen before it forks
    server = owner.server()
    assert int(pid) != server.pid  # a fork of the server, not the server itself


def test_a_failing_job_fails_its_client_with_its_traceback_and_its_exit_status(owner):
    _served(owner)
    failed = owner.run("fails")
    assert failed["rc"] == 1
    assert "ValueError: the job's own error" in failed["err"]
    assert "ran in its own process" not in failed["out"]
    assert owner.run("exits")["rc"] == 3


def _gone(pid, timeout=10.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if psutil.Process(pid).status() == psutil.STATUS_ZOMBIE:
                return True
        except psutil.NoSuchProcess:  # ended (also between a pid_exists and a Process call, as before)
            return True
        time.sleep(0.05)
    return False


def _job_pid(path: Path, timeout=10.0) -> int:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.is_file() and path.read_text():
            return int(path.read_text())
        time.sleep(0.05)
    raise AssertionError(f"the job did not start ({path} not written)")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_a_signalled_or_killed_client_takes_its_job_with_it(owner, sig):
    """SIGTERM (Snakemake stopping a job) is passed on to the job; after SIGKILL, which the client
    cannot pass on, the job sees its socket close and ends itself."""
    _served(owner)
    client = owner.start("sleeps", out="sleeping.txt")
    job = _job_pid(owner.tmp / "sleeping.txt")
    assert job != client
    os.kill(client, sig)
    assert _gone(job), f"the job {job} outlived its client {client} (signal {sig})"
    assert owner.wait(client) != 0


def test_the_server_ends_with_its_snakemake_process(owner):
    _served(owner)
    server = owner.server()
    owner.close()  # the stand-in for Snakemake ends
    server.wait(timeout=15)  # the server polls its owner every second


@pytest.mark.parametrize("env", [{jobserver.ENV: "0"}, {"SLURM_JOB_ID": "1"}])
def test_no_server_is_started_or_used_when_turned_off_or_under_slurm(owner, env):
    for _ in range(2):
        done = owner.run("record", env={**owner.env, **env})
        assert done["rc"] == 0 and "ran in its own process" in done["out"], done
    time.sleep(1.0)
    assert not _servers(owner.proc.pid)


def test_outside_snakemake_a_job_runs_in_its_own_process(tmp_path):
    """No Snakemake process above this one (a test, or a job script run by hand): not served."""
    assert jobserver.delegate("testjobs", "record", {"out": str(tmp_path / "x")}) is None
    assert not (tmp_path / "x").exists()


def test_a_server_serves_only_the_package_sources_it_loaded(tmp_path, monkeypatch):
    """The server imports every module of the package (jobserver._preload_package), so its address
    holds a hash of all their sources: an edit of any module, or the same sources in another
    folder, gives another address, and the next job starts a server of the code on disk instead of
    being served the old one. (A stand-in package in tmp_path, found as the package's spec.)"""
    import importlib.util
    from types import SimpleNamespace

    package = tmp_path / "pkg"
    (package / "sub").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    module = package / "sub" / "kernels.py"
    module.write_text("X = 1\n")
    spec = SimpleNamespace(origin=str(package / "__init__.py"))
    monkeypatch.setattr(importlib.util, "find_spec", lambda name: spec)
    before = jobserver.address(123)
    assert jobserver.address(123) == before
    module.write_text("X = 2\n")
    edited = jobserver.address(123)
    assert edited != before
    copy = tmp_path / "copy"
    copy.mkdir()
    (copy / "sub").mkdir()
    (copy / "__init__.py").write_text("")
    (copy / "sub" / "kernels.py").write_text("X = 2\n")
    spec.origin = str(copy / "__init__.py")
    assert jobserver.address(123) != edited
