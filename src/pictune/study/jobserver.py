"""A warm process that runs a local study's jobs in forks of itself, so that a job does not pay for
importing numpy, pandas, xarray, numba and matplotlib and for setting numba's compiler up.

Each job of the workflow is a Python process that Snakemake starts (the ``script:`` directive). On
this machine such a process spends about 1.2 to 1.6 s before its first solve or figure, most of it
importing libraries (docs/performance.md, "The job server"): in the default study that was more
than half the cores' time outside the solvers. So, in a local run, the first job of a Snakemake
process starts a *job server* beside it, and every later job hands itself to that server: the job's
own process (the client) sends its ``snakemake`` object, working folder, environment and standard
streams over a Unix socket, the server forks, and the fork runs the job function while the client
waits for its exit status. The server preloads the third-party libraries and the package's modules
that every job can execute; a job is served only by a server whose package sources are byte for
byte the ones on disk (their hash is part of the server's address), so a served job runs the code
on disk, as a fresh process would, and a job started after an edit of the package finds no server
of that code and starts one.

- **One server per Snakemake process.** Its address (an abstract Unix socket, nothing on disk)
  holds that process's pid, the user and a hash of what the server fixes at its start (the
  interpreter, numba's and the BLAS's environment variables, the package's folder and the sources
  of all its modules). The server stops when that Snakemake process has ended, or after
  :data:`IDLE_SECONDS` without a job.
- **Nothing is lost when there is no server.** A job that finds none (the first ones, while it
  starts) runs in its own process as before; so does every job under SLURM (``SLURM_JOB_ID``: each
  cluster job is a Snakemake process of its own), outside Linux, outside Snakemake, and when
  ``PICTUNE_JOB_SERVER=0``.
- **A job is still a job.** Its exit status is the client's; its output and log go where the
  client's go; a signal the client gets (Snakemake's SIGTERM, a Ctrl-C) is passed to the fork, and
  a client killed outright (SIGKILL) takes the fork with it (the fork watches the socket).
  Only the client's own resources appear in Snakemake's benchmark files (their wall time ``s`` is
  the job's); a study whose memory use is being measured runs with ``PICTUNE_JOB_SERVER=0``.
- Only a process of the same user may connect (the peer's credentials are checked).
"""

from __future__ import annotations

import gc
import hashlib
import importlib
import importlib.util
import os
import pickle
import signal
import socket
import struct
import sys
import threading
import time
from pathlib import Path

ENV = "PICTUNE_JOB_SERVER"  # "0": every job runs in its own process
IDLE_SECONDS = 120.0  # the server stops after this long without a job
# Environment variables read once, when a library loads: a server serves only jobs that agree.
FIXED_AT_START = ("NUMBA_", "OMP_", "OPENBLAS_", "MKL_", "MPLBACKEND", "PYTHONHASHSEED")
# Libraries the server loads before it serves (what a job would import); then the package's modules
# that every job can execute (:func:`_preload_package`).
PRELOAD = ("numpy", "pandas", "xarray", "netCDF4", "numba", "matplotlib", "psutil", "yaml", "snakemake.iocontainers")

_HEADER = struct.Struct("!Q")
_INT = struct.Struct("!i")

# Set in a fork of the server: the client's start (for the job's fixed cost) and the functions to
# run before the fork reports its exit status (instead of atexit, which a fork's os._exit skips).
_served = False
_client_started: float | None = None
_at_exit: list = []


def enabled() -> bool:
    """Whether jobs of this process may be handed to a job server (see the module's notes)."""
    return (
        os.environ.get(ENV, "1") != "0"
        and not os.environ.get("SLURM_JOB_ID")
        and sys.platform.startswith("linux")
        and not _served
    )


def served() -> bool:
    """True in a job that a job server runs (a fork of the server)."""
    return _served


def started() -> float:
    """The epoch time the job's process started: its client's, in a served job."""
    if _client_started is not None:
        return _client_started
    return _process_start()


def _process_start() -> float:
    """The epoch time this process started. On Linux from its start in clock ticks since boot
    (/proc/self/stat) and the time since boot (/proc/uptime), to 10 ms; psutil's create_time adds
    the boot time, which /proc/stat gives in whole seconds, so its ages are up to a second off."""
    try:
        ticks = int(Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()[19])
        uptime = float(Path("/proc/uptime").read_text().split()[0])
    except (OSError, IndexError, ValueError):
        import psutil

        return psutil.Process().create_time()
    return time.time() - (uptime - ticks / os.sysconf("SC_CLK_TCK"))


def at_exit(function) -> None:
    """Run ``function`` when the job ends: atexit in a job's own process; in a served job, before the
    fork reports its exit status (so it is done when Snakemake sees the job end)."""
    if _served:
        _at_exit.append(function)
    else:
        import atexit

        atexit.register(function)


def is_snakemake(cmdline) -> bool:
    """``snakemake ...``, ``python .../snakemake ...`` and ``python -m snakemake ...`` alike."""
    return any(Path(a).name == "snakemake" for a in cmdline)


def _owner() -> int | None:
    """The pid of the Snakemake process this job runs under (its nearest ancestor that is one)."""
    import psutil

    try:
        proc = psutil.Process().parent()
        while proc is not None:
            if is_snakemake(proc.cmdline()):
                return proc.pid
            proc = proc.parent()
    except psutil.Error:
        return None
    return None


def _fixed() -> str:
    """A hash of what a server fixes when it starts (see the module's notes)."""
    h = hashlib.sha256()
    h.update(sys.executable.encode())
    h.update(sys.version.encode())
    for key in sorted(k for k in os.environ if k.startswith(FIXED_AT_START)):
        h.update(f"{key}={os.environ[key]}\n".encode())
    package = Path(importlib.util.find_spec("pictune").origin).parent
    h.update(str(package).encode())
    for source in sorted(package.rglob("*.py")):  # what the server imports (3 ms for all, measured)
        h.update(source.relative_to(package).as_posix().encode())
        h.update(source.read_bytes())
    return h.hexdigest()[:16]


def address(owner: int) -> str:
    """The abstract socket address of the server of Snakemake process ``owner``."""
    return f"\0pictune-jobserver-{os.getuid()}-{owner}-{_fixed()}"


def _connect(addr: str):
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        sock.connect(addr)
    except OSError:
        sock.close()
        return None
    return sock


def _start(owner: int) -> None:
    """Start the server of ``owner`` beside this job (a server already there or starting exits at
    once: its address is taken)."""
    import subprocess

    log = Path(".snakemake", "log")
    err = open(log / f"pictune-jobserver-{owner}.log", "ab") if log.is_dir() else subprocess.DEVNULL
    try:
        subprocess.Popen(
            [sys.executable, "-c", f"from {__name__} import serve; serve({owner})"],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=err,
            start_new_session=True,  # not in Snakemake's process group: a Ctrl-C reaches the jobs only
            close_fds=True,
        )
    finally:
        if err is not subprocess.DEVNULL:
            err.close()


def _recv_exact(sock, n: int) -> bytes | None:
    data = b""
    while len(data) < n:
        chunk = sock.recv(n - len(data))
        if not chunk:
            return None
        data += chunk
    return data


def delegate(module: str, function: str, smk) -> int | None:
    """Run ``module.function(smk)`` as a served job: its exit status, or None when no server runs
    it (then the caller runs the job itself; nothing of it has run)."""
    if not enabled():
        return None
    owner = _owner()
    if owner is None:
        return None
    addr = address(owner)
    sock = _connect(addr)
    if sock is None:
        _start(owner)
        return None
    with sock:
        payload = pickle.dumps((module, function, smk, os.getcwd(), dict(os.environ), list(sys.path), started()))
        try:
            socket.send_fds(sock, [_HEADER.pack(len(payload))], [0, 1, 2])
            sock.sendall(payload)
            pid = _recv_exact(sock, _INT.size)
        except OSError:
            pid = None
        if pid is None:  # the fork could not take the job up: it has not run, so run it here
            return None
        (pid,) = _INT.unpack(pid)
        for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP, signal.SIGQUIT):
            signal.signal(sig, lambda signum, frame: os.kill(pid, signum))
        status = _recv_exact(sock, _INT.size)
    if status is None:
        print(f"pictune job server: the job's process {pid} ended without an exit status", file=sys.stderr)
        return 1
    return _INT.unpack(status)[0]


def _preload() -> None:
    for name in PRELOAD:
        try:
            importlib.import_module(name)
        except ImportError:
            continue
    if "matplotlib" in sys.modules:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot

        _draw_once(matplotlib.pyplot)
    if "xarray" in sys.modules:
        import xarray

        xarray.backends.list_engines()  # the backends' entry points, read once
    if "numba" in sys.modules:
        import numba

        numba.njit(lambda x: x + 1)(1)  # numba's compiler and its type registries, set up once
    _preload_package()


def _preload_package() -> None:
    """Import the package's modules that every job function can execute
    (:func:`pictune.study.jobs.modules`; 50 of its 69 modules, the solvers among them), so that a
    fork finds them loaded: a batch job imported them in 0.12 to 0.2 s. Those only, so that what a
    served job records as loaded (tests/test_integrity.py) is still what its own code hash covers.
    The hash of the package's sources in the server's address keeps a served job on the code on
    disk. Only imports: no kernel is loaded or compiled here, because a cold numba cache would keep
    the server compiling while the first jobs compile the same kernels, and numba's parallel
    kernels must not start their threads in a process that forks."""
    # imported by name, not by an import statement: pictune.provenance reads this module's import
    # statements into the code hash of every job (pictune.study.jobs imports this module), and the
    # job functions' module would put every job's modules into each job's hash
    try:
        jobs = importlib.import_module("pictune.study.jobs")
        names = [n for n, f in vars(jobs).items() if hasattr(f, "__wrapped__") and f.__module__ == jobs.__name__]
        common = set.intersection(*(set(jobs.modules(n)) for n in names))
    except Exception:  # noqa: BLE001 (the server serves without them: each fork imports what it needs)
        return
    for name in sorted(common):
        try:
            importlib.import_module(name)
        except Exception:  # noqa: BLE001 (a module that fails to import fails in the job, as before)
            continue


def _draw_once(plt) -> None:
    """Draw and save one small figure with what the study's figures use (text, mathtext, a log
    axis, a colour bar, a legend), so that the font cache, the fonts and the mathtext parser are
    loaded once in the server and every fork inherits them: the first map of a figure job then
    took 0.14 against 0.21 to 0.26 s (a /tmp script drawing a scene's stability map in a fresh
    process with and without this first)."""
    import io

    fig, ax = plt.subplots(figsize=(2, 2))
    mesh = ax.pcolormesh([[0.0, 1.0], [2.0, 3.0]])
    fig.colorbar(mesh, ax=ax)
    ax.plot([1, 2], [1, 2], "o-", label="a")
    ax.set_xscale("log")
    ax.set_title(r"$\sigma$, $h$")
    ax.legend()
    fig.savefig(io.BytesIO(), format="png")
    plt.close(fig)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def serve(owner: int) -> None:
    """The server of Snakemake process ``owner`` (started by :func:`delegate`'s first caller)."""
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        sock.bind(address(owner))
    except OSError:  # a server of this Snakemake process holds the address
        return
    _preload()
    # The preloaded heap (about 150,000 objects) is never garbage: frozen, the forks' collections
    # do not walk it (a figure job's collections took 0.50 to 0.60 s of the paper scene's figures
    # before, 0.22 to 0.31 s frozen; /tmp script timing gc.callbacks), nor touch its pages.
    gc.collect()
    gc.freeze()
    sock.listen(64)
    sock.settimeout(1.0)
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)  # the forks are reaped by the kernel
    last = time.monotonic()
    while _alive(owner) and time.monotonic() - last < IDLE_SECONDS:
        try:
            conn, _ = sock.accept()
        except TimeoutError:
            continue
        last = time.monotonic()
        creds = conn.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED, struct.calcsize("3i"))
        if struct.unpack("3i", creds)[1] != os.getuid():
            conn.close()
            continue
        if os.fork() == 0:  # the fork never returns into this loop
            status = 1
            try:
                sock.close()
                signal.signal(signal.SIGCHLD, signal.SIG_DFL)  # the job's own subprocesses are its to wait for
                status = _run(conn)
            finally:
                os._exit(status)
        conn.close()


def _watch(conn) -> None:
    """In a served job: end the job when its client is gone (the socket reads end-of-file)."""
    try:
        conn.recv(1)
    except OSError:
        pass
    os.kill(os.getpid(), signal.SIGKILL)


def _run(conn) -> int:
    """A fork of the server: take the client's job up, run it, report its exit status."""
    global _served, _client_started
    conn.settimeout(None)
    try:
        header, fds, _, _ = socket.recv_fds(conn, _HEADER.size, 3)
        rest = _recv_exact(conn, _HEADER.size - len(header)) if len(header) < _HEADER.size else b""
        (size,) = _HEADER.unpack(header + rest)
        module, function, smk, cwd, environ, path, client_started = pickle.loads(_recv_exact(conn, size))
    except Exception:  # noqa: BLE001 (the client then runs the job itself)
        return 1
    sys.stdout.flush()
    sys.stderr.flush()
    for target, fd in enumerate(fds):
        os.dup2(fd, target)
        os.close(fd)
    os.chdir(cwd)
    os.environ.clear()
    os.environ.update(environ)
    sys.path[:] = path
    _served, _client_started = True, client_started
    conn.sendall(_INT.pack(os.getpid()))
    threading.Thread(target=_watch, args=(conn,), daemon=True).start()
    status = 0
    try:
        getattr(importlib.import_module(module), function)(smk)
    except SystemExit as exc:
        if isinstance(exc.code, int):
            status = exc.code
        elif exc.code is not None:
            print(exc.code, file=sys.stderr)
            status = 1
    except BaseException:  # noqa: BLE001 (a job's error, reported as its own process would)
        sys.excepthook(*sys.exc_info())
        status = 1
    for fn in reversed(_at_exit):
        try:
            fn()
        except Exception:  # noqa: BLE001
            sys.excepthook(*sys.exc_info())
    import logging

    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    conn.sendall(_INT.pack(status))
    return status


__all__ = ["ENV", "IDLE_SECONDS", "address", "at_exit", "delegate", "enabled", "is_snakemake", "serve", "served"]
