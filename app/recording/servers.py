"""Loopback rerun processes: the rerun CLI as a gRPC proxy plus web viewer on 127.0.0.1, and their URLs."""
from __future__ import annotations

import time


def rerun_binary() -> str:
    """Path of the rerun CLI shipped with rerun-sdk (no shell shim in between)."""
    import shutil
    from pathlib import Path

    try:
        import rerun_cli

        p = Path(rerun_cli.__file__).parent / "rerun"
        if p.exists():
            return str(p)
    except ImportError:
        pass
    exe = shutil.which("rerun")
    if exe is None:
        raise FileNotFoundError("the rerun CLI is not installed (pip install rerun-sdk)")
    return exe


def viewer_url(web_port: int, grpc_uri: str) -> str:
    from urllib.parse import quote

    return f"http://127.0.0.1:{web_port}/?url={quote(grpc_uri, safe='')}"


# The rerun server's keeper: a small Python process between footlab and the rerun CLI. It starts the CLI, then
# waits on a pipe whose other end only footlab holds; the pipe closes when footlab exits however it exits, even
# by SIGKILL, and the keeper then stops the CLI. A SIGTERM (stop_process) stops it the same way. Without it a
# killed footlab left the server running, holding its ports, in its own session (below).
_KEEPER = r"""
import os, signal, subprocess, sys, threading
fd = int(sys.argv[1])
child = subprocess.Popen(sys.argv[2:], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)
done = threading.Event()
signal.signal(signal.SIGTERM, lambda *_: done.set())
def watch():
    while os.read(fd, 64):
        pass
    done.set()
def reap():
    child.wait()
    done.set()
for f in (watch, reap):
    threading.Thread(target=f, daemon=True).start()
while not done.wait(0.5):
    pass
if child.poll() is None:
    child.terminate()
    try:
        child.wait(5)
    except subprocess.TimeoutExpired:
        child.kill()
        child.wait()
sys.exit(max(child.returncode, 0))
"""


def start_rerun_server(grpc_port: int, web_port: int, files: tuple = (), memory_limit: str = "1GiB",
                       timeout_s: float = 20.0):
    """The rerun CLI as a loopback gRPC proxy (127.0.0.1:grpc_port) plus web viewer (127.0.0.1:web_port)
    connected to it, serving `files` (.rrd) and whatever SDK streams send to `rr.GrpcSink(grpc_uri(grpc_port))`.
    Returns the Popen of its keeper (`_KEEPER`): the server ends with this process, even when it is SIGKILLed."""
    import os
    import subprocess
    import sys
    import urllib.request

    env = dict(os.environ, RERUN_ANALYTICS="0")
    read_end, write_end = os.pipe()
    try:
        proc = subprocess.Popen([sys.executable, "-c", _KEEPER, str(read_end), rerun_binary(), "--serve-web",
                                 "--bind", "127.0.0.1", "--port", str(grpc_port), "--web-viewer-port", str(web_port),
                                 "--server-memory-limit", memory_limit, *[str(f) for f in files]],
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                env=env, pass_fds=(read_end,),
                                # its own session: a terminal's Ctrl-C (SIGINT to the whole foreground group)
                                # reaches footlab only, which closes its recorders first and then stops this
                                # server (stop_process); before, the server died first and every recorder's
                                # last flush failed
                                start_new_session=True)
    except BaseException:
        os.close(write_end)
        raise
    finally:
        os.close(read_end)
    proc.keeper_fd = write_end  # held for the process's life; closed by stop_process (or by the OS at exit)
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if proc.poll() is not None:
            stop_process(proc)  # closes the keeper's pipe
            raise RuntimeError(f"the rerun web viewer exited at start (ports {grpc_port}/{web_port} in use?)")
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{web_port}/", timeout=1).close()
            return proc
        except OSError:
            time.sleep(0.1)
    stop_process(proc)
    raise RuntimeError(f"the rerun web viewer did not answer on 127.0.0.1:{web_port} within {timeout_s:g} s")


def start_rerun_server_for_file(path, grpc_port: int, web_port: int):
    """(Popen, gRPC uri) of a loopback rerun server and web viewer showing the recording `path`."""
    return start_rerun_server(grpc_port, web_port, files=(path,)), grpc_uri(grpc_port)


def grpc_uri(grpc_port: int) -> str:
    return f"rerun+http://127.0.0.1:{int(grpc_port)}/proxy"


def grpc_reachable(url: str, timeout_s: float = 2.0) -> bool:
    """Whether the gRPC server of a rerun URL (rerun+http://HOST:PORT/proxy) accepts a TCP connection."""
    import socket
    from urllib.parse import urlparse

    u = urlparse(url.replace("rerun+", "", 1).replace("rerun://", "http://", 1))
    try:
        with socket.create_connection((u.hostname or "127.0.0.1", u.port or 9876), timeout=timeout_s):
            return True
    except OSError:
        return False


def stop_process(proc, timeout_s: float = 5.0) -> None:
    """Terminate a child we started, then kill it if it does not exit; close a rerun keeper's pipe."""
    if proc is None:
        return
    try:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout_s)
            except Exception:
                proc.kill()
                proc.wait(timeout_s)
    finally:
        fd = getattr(proc, "keeper_fd", None)
        if fd is not None:
            proc.keeper_fd = None
            import os

            os.close(fd)
