"""`python -m app` as a process: a bad flag exits with one line, a taken port is said, SIGTERM ends it."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run_app(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "app", *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout
    )


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--port", "70000"), "a port is 0 to 65535"),
        (("--port", "-5"), "a port is 0 to 65535"),
        (("--port", "eighty"), "not a port number"),
        (("--host", "203.0.113.7"), "not an address of this machine"),
        (("--host", "no-such-host.invalid"), "cannot resolve --host"),
        (("--no-such-flag",), "unrecognized arguments: --no-such-flag"),
    ],
)
def test_a_bad_port_or_host_exits_with_one_line_and_code_2(args, message):
    """Nothing is served and nothing hangs: one line on stderr naming the problem (not argparse's
    usage block as well), exit code 2."""
    result = run_app(*args)
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in result.stderr, lines


def _taken_port() -> socket.socket:
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen()
    return sock


def test_a_taken_port_given_explicitly_is_refused():
    """--port N when N is in use: refused, with the way out in the message."""
    with _taken_port() as sock:
        result = run_app("--port", str(sock.getsockname()[1]))
    assert result.returncode == 2 and "is in use" in result.stderr and "--port-fallback" in result.stderr


def test_the_server_moves_to_a_free_port_only_when_allowed_and_says_so_and_sigterm_stops_it_cleanly():
    """With --port-fallback the next port is taken and printed; junk on the socket logs no traceback;
    SIGTERM ends the process with code 0 and every thread joined."""
    with _taken_port() as sock:
        taken = sock.getsockname()[1]
        proc = subprocess.Popen(
            [sys.executable, "-m", "app", "--port", str(taken), "--port-fallback"],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        try:
            line = ""
            while "smc-lab dashboard:" not in line:  # the URL, once serving (viser prints a banner)
                line = proc.stdout.readline()
                assert line, proc.stderr.read()
            port = int(line.rsplit(":", 1)[1].split()[0])
            assert port != taken and "smc-lab dashboard: http://localhost:" in line
            with socket.create_connection(("127.0.0.1", port)) as raw:  # not HTTP at all
                raw.sendall(b"\x16\x03\x01 hello, not http\r\n\r\n")
                raw.settimeout(5.0)
                with contextlib.suppress(OSError):
                    raw.recv(100)
            sys.path.insert(0, os.path.join(ROOT, "tests"))
            from wsclient import WsClient

            c = WsClient(f"ws://127.0.0.1:{port}")
            c.send(b"\x00\x01 not msgpack")
            c.wait_closed(5.0)
            c.close()
            time.sleep(0.5)
            proc.send_signal(signal.SIGTERM)
            _, err = proc.communicate(timeout=30)
        finally:
            if proc.poll() is None:
                proc.kill()
    assert proc.returncode == 0, err
    assert f"port {taken} is in use: serving on port {port}" in err
    assert "Traceback" not in err, err


def test_the_lan_addresses_come_from_the_kernels_table_without_loopback(monkeypatch):
    """--host 0.0.0.0 prints the addresses students type: the local ones of /proc/net/fib_trie and
    the machine's own name, never 127.x (the dashboard printed http://0.0.0.0:PORT)."""
    import socket
    from pathlib import Path

    from app.__main__ import lan_addresses

    table = "\n".join(
        ["Main:", "  +-- 0.0.0.0/0 3 0 5", "     |-- 127.0.0.1", "        /32 host LOCAL",
         "     |-- 10.1.2.3", "        /32 host LOCAL", "     |-- 10.1.2.255", "        /32 link BROADCAST"]
    )  # fmt: skip
    monkeypatch.setattr(Path, "read_text", lambda self, **_: table)
    monkeypatch.setattr(socket, "getaddrinfo", lambda *a, **k: [(2, 1, 6, "", ("127.0.1.1", 0))])
    assert lan_addresses() == ["10.1.2.3"]
