"""MeshcatServer: loopback-only ports, survives output floods and browser disconnects, no strays."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
from urllib.parse import urlparse

import pytest
import websocket

from footteleop.viewer import MeshcatServer, ViewerError


@pytest.fixture(scope="module")
def server():
    with MeshcatServer() as s:
        yield s


def _listening(port: int) -> list[tuple[str, str]]:
    """(local address hex, table) of LISTEN sockets on ``port`` from /proc/net/tcp{,6}."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not os.path.exists(table):
            continue
        with open(table) as f:
            next(f)
            for row in f:
                cols = row.split()
                addr, hexport = cols[1].rsplit(":", 1)
                if int(hexport, 16) == port and cols[3] == "0A":  # 0A = LISTEN
                    found.append((addr, table))
    return found


def _non_loopback_ip() -> str | None:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.connect(("10.255.255.255", 1))  # no packet is sent for UDP connect
        ip = s.getsockname()[0]
    except OSError:
        return None
    finally:
        s.close()
    return None if ip.startswith("127.") else ip


def _ports(server):
    return urlparse(server.web_url).port, int(server.zmq_url.rsplit(":", 1)[1])


def test_web_and_zmq_ports_listen_on_loopback_only(server):
    for port in _ports(server):
        entries = _listening(port)
        assert entries, f"nothing listens on {port}"
        assert all(addr == "0100007F" for addr, _ in entries), entries  # 127.0.0.1 only


def test_non_loopback_address_is_refused(server):
    ip = _non_loopback_ip()
    if ip is None:
        pytest.skip("this machine has no non-loopback IPv4 address")
    web_port, _ = _ports(server)
    with pytest.raises(OSError):
        socket.create_connection((ip, web_port), timeout=2).close()
    socket.create_connection(("127.0.0.1", web_port), timeout=2).close()  # loopback works


def test_page_is_served(server):
    import urllib.request

    html = urllib.request.urlopen(server.web_url, timeout=5).read().decode()
    assert "MeshCat.Viewer" in html


def _ws(server):
    u = urlparse(server.web_url)
    return websocket.create_connection(f"ws://{u.hostname}:{u.port}/", timeout=5)


def test_survives_output_flood(server):
    # Each bad message makes the bridge print a traceback to stderr (~1 KB). 600 of them are
    # ~10x a pipe buffer: meshcat's own start_zmq_server_as_subprocess hangs after this.
    before = server.lines_read
    for _ in range(120):
        ws = _ws(server)
        try:
            for _ in range(5):
                ws.send("not json " * 50)
        except (websocket.WebSocketException, OSError):
            pass  # the bridge drops the connection after the first bad message
        finally:
            ws.close()
    assert server.roundtrip(timeout=5)
    assert server.lines_read - before > 2000  # the output was really produced and drained


def test_survives_browser_disconnects(server):
    for _ in range(30):
        ws = _ws(server)
        ws.close()
        ws = _ws(server)
        ws.sock.close()  # abrupt drop, no close frame
    assert server.roundtrip(timeout=5)
    vis = server.visualizer()
    import meshcat.geometry as g

    vis["footteleop/probe"].set_object(g.Sphere(0.05))  # would raise zmq.Again if hung
    vis["footteleop/probe"].delete()


def test_stop_is_clean_and_idempotent():
    s = MeshcatServer().start()
    pid = s.pid
    s.stop()
    s.stop()
    assert not s.running
    assert not _alive(pid)
    with pytest.raises(ViewerError, match="not running"):
        s.visualizer()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie is dead for our purposes
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


_OWNER = textwrap.dedent("""
    import sys, time
    from footteleop.viewer import MeshcatServer
    s = MeshcatServer().start()
    print(s.pid, flush=True)
    time.sleep(60)
""")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
def test_no_stray_server_when_owner_is_interrupted(sig):
    owner = subprocess.Popen([sys.executable, "-c", _OWNER], stdout=subprocess.PIPE,
                             stderr=subprocess.DEVNULL)
    try:
        child = int(owner.stdout.readline())
        assert _alive(child)
        owner.send_signal(sig)
        owner.wait(10)
        deadline = time.monotonic() + 30   # the child goes within ~1 s (SIGKILL: via its
        while time.monotonic() < deadline:  # stdin EOF); a loaded host may take longer
            if not _alive(child):
                break
            time.sleep(0.05)
        assert not _alive(child), f"meshcat server {child} outlived its owner ({sig.name})"
    finally:
        owner.kill()
        owner.wait()
