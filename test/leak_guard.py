"""The DDS leak guard: tcpdump counts RTPS packets that do not come from loopback.

A packet counts when it is RTPS (its UDP payload starts with the RTPS magic ``RTPS``,
as every RTPS message does, DDS-RTPS 2.5 §9.4.4.1) or when it goes to a multicast group
DDS discovers on (239.255.0.0/16, or an IPv6 multicast group on the RTPS port range), and
its source is not loopback. DNS lookups, NTP, a pip install in another terminal: UDP on
ephemeral ports that is not RTPS, and no longer counts (the guard used to match any UDP
port from 7400 up, so DNS answers to ephemeral ports failed clean runs).

``ip6[48:4]`` reads the payload's first word behind a 40-byte IPv6 header and an 8-byte
UDP header; an IPv6 packet with extension headers before UDP is not looked into (Fast
DDS sends none).
"""

from __future__ import annotations

import os
import selectors
import shutil
import signal
import subprocess
import time
from pathlib import Path

RTPS_MAGIC = b"RTPS"

FILTER = ("((udp and udp[8:4] = 0x52545053)"
          " or (ip6 and ip6[6] = 17 and ip6[48:4] = 0x52545053)"
          " or (udp and dst net 239.255.0.0/16)"
          " or (ip6 and udp and dst net ff00::/8 and dst portrange 7400-7700))"
          " and not src net 127.0.0.0/8 and not (ip6 and src host ::1)")


class GuardUnavailable(RuntimeError):
    pass


class LeakGuard:
    """tcpdump with :data:`FILTER` on every interface, writing to ``pcap``.

    ``--immediate-mode``: without it, packets wait in the kernel's capture ring for up to
    a second, and those of the last second before SIGINT are never written.

    ``prefix`` runs it elsewhere (``["ip", "netns", "exec", ns]``)."""

    def __init__(self, pcap: Path, prefix: list[str] | None = None) -> None:
        self.tcpdump = shutil.which("tcpdump")
        if self.tcpdump is None:
            raise GuardUnavailable("tcpdump not installed")
        if os.geteuid() != 0:
            raise GuardUnavailable("not root")
        self.pcap = Path(pcap)
        self.prefix = list(prefix or [])
        self.proc: subprocess.Popen | None = None

    def start(self, timeout_s: float = 10.0) -> None:
        self.proc = subprocess.Popen(
            [*self.prefix, self.tcpdump, "-i", "any", "-n", "-U", "--immediate-mode",
             "-w", str(self.pcap),
             FILTER], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
            start_new_session=True)
        sel = selectors.DefaultSelector()
        sel.register(self.proc.stderr, selectors.EVENT_READ)
        seen = b""
        deadline = time.monotonic() + timeout_s
        while b"listening on" not in seen and time.monotonic() < deadline:
            if sel.select(timeout=0.5):
                chunk = os.read(self.proc.stderr.fileno(), 4096)
                if not chunk:
                    break
                seen += chunk
        sel.close()
        if self.proc.poll() is not None or b"listening on" not in seen:
            self.proc.kill()
            self.proc.wait(5)
            raise GuardUnavailable("tcpdump did not start: "
                                   + seen.decode(errors="replace")[-200:])
        time.sleep(0.2)  # the filter is attached once it prints "listening on"

    def stop(self) -> list[str]:
        """Stop capturing; the packets seen, one line each."""
        if self.proc is None:
            return []
        time.sleep(0.3)
        self.proc.send_signal(signal.SIGINT)
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(5)
        self.proc = None
        try:
            return read_pcap(self.pcap, self.tcpdump)
        finally:
            self.pcap.unlink(missing_ok=True)


def read_pcap(pcap: Path, tcpdump: str | None = None, bpf: str | None = None) -> list[str]:
    """The packets of a capture file (through ``bpf`` if given), one line each."""
    cmd = [tcpdump or shutil.which("tcpdump") or "tcpdump", "-n", "-r", str(pcap)]
    if bpf:
        cmd.append(bpf)
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"tcpdump -r {pcap}: {out.stderr.strip()}")
    return [ln for ln in out.stdout.splitlines() if ln.strip()]
