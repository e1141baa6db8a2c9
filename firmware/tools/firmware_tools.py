"""Build and run the firmware's host and rv32 programs (for tests/firmware and benchmarks/device_encoder.py).

The Debian packages the builds need are installed by firmware/tools/install-toolchain.sh
(apt-get update, then install; we are root on CI). :func:`ensure_toolchain` says why
when that cannot work, so callers can skip with the reason.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]  # firmware/tools/ -> the repository
FIRMWARE = ROOT / "firmware"
PACKAGES = ("gcc", "make", "gcc-riscv64-unknown-elf", "picolibc-riscv64-unknown-elf", "qemu-user")
QEMU = "qemu-riscv32"


class ToolchainUnavailable(RuntimeError):
    """apt cannot install the packages here (no apt-get, not root)."""


def ensure_toolchain(packages=PACKAGES) -> None:
    """Install missing Debian packages; ToolchainUnavailable if apt is unavailable, else errors raise."""
    if shutil.which("dpkg-query") is None and shutil.which("apt-get") is None:
        missing = [p for p in ("gcc", "riscv64-unknown-elf-gcc", QEMU) if shutil.which(p) is None]
        if missing:
            raise ToolchainUnavailable(f"not a Debian system (no apt-get) and {', '.join(missing)} missing")
        return
    proc = subprocess.run(["sh", str(FIRMWARE / "tools" / "install-toolchain.sh"), *packages],
                          capture_output=True, text=True)
    if proc.returncode == 3:
        raise ToolchainUnavailable(proc.stderr.strip())
    if proc.returncode != 0:
        raise RuntimeError(f"installing {' '.join(packages)} with apt-get failed "
                           f"(exit {proc.returncode}):\n{proc.stderr[-3000:]}")


def build(out_dir: Path, targets=("host", "rv32")) -> dict:
    """``make -C firmware`` into ``out_dir``; returns {'host': path, 'rv32': path}."""
    proc = subprocess.run(["make", "-s", "-C", str(FIRMWARE), f"BUILD={out_dir}", *targets],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"firmware build failed:\n{proc.stdout}\n{proc.stderr}")
    paths = {"host": Path(out_dir) / "host" / "lp_host", "rv32": Path(out_dir) / "rv32" / "lp_vectors.elf"}
    return {k: paths[k] for k in targets}


def run_vectors(program, text: str, qemu: bool = False, timeout: float = 300, raw: bool = False):
    """Run a test-vector command (firmware/host/lp_vectors.h); its output as str (bytes if ``raw``)."""
    cmd = [QEMU, str(program)] if qemu else [str(program)]
    proc = subprocess.run(cmd, input=text.encode(), capture_output=True, timeout=timeout)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed (exit {proc.returncode}): "
                           f"{proc.stderr.decode(errors='replace')[-2000:]}")
    return proc.stdout if raw else proc.stdout.decode()


def trial_text(raw: np.ndarray, fs: int, calibration: np.ndarray, seed: int = 0, trial: int = 0,
               gamma_dynamic: float = 70.0, gamma_static: float = 70.0) -> str:
    """A trial (C, samples) in the input format of the firmware's ``encode``/``stream``."""
    n_ch, n = raw.shape
    lines = [f"{n_ch} {int(fs)} {seed} {trial} {n}",
             " ".join(repr(float(v)) for v in calibration.reshape(-1)),
             " ".join([repr(float(gamma_dynamic))] * n_ch),
             " ".join([repr(float(gamma_static))] * n_ch)]
    lines += [" ".join(repr(float(v)) for v in raw[:, k]) for k in range(n)]
    return "\n".join(lines) + "\n"


def parse_encode(out: str, n_channels: int) -> dict:
    """Output of ``encode``: steps (n,), held sample (n,), ia/ii (C, n) float32, spikes (2C, n) bool."""
    rows = [ln.split() for ln in out.splitlines() if ln and not ln.startswith("clipped")]
    a = np.array(rows)
    rates = np.array([int(x, 16) for x in a[:, 2:2 + 2 * n_channels].reshape(-1)],
                     dtype=np.uint32).view(np.float32).reshape(len(rows), 2 * n_channels)
    masks = np.array([int(x, 16) for x in a[:, -1]], dtype=np.int64)
    spikes = ((masks[None, :] >> np.arange(2 * n_channels)[:, None]) & 1).astype(bool)
    return {"step": a[:, 0].astype(np.int64), "sample": a[:, 1].astype(np.int64),
            "ia": rates[:, 0::2].T.copy(), "ii": rates[:, 1::2].T.copy(), "spikes": spikes}


class PtyBoard:
    """``lp_host stream`` on the master side of a raw pseudo-terminal: a board without hardware.

    ``url`` is the slave device, to be opened like a USB serial port. ``log``
    gets every line the board sent (:meth:`sent` parses it). Use as a context
    manager; closing stops the board.
    """

    def __init__(self, program, trial_text: str, workdir: Path, fmt: str = "readings", baud: float = 0,
                 seconds: float = 60.0, t0: int = 1_000_000):
        import tty

        workdir = Path(workdir)
        self.trial_file = workdir / f"board-trial-{id(self)}.txt"
        self.trial_file.write_text(trial_text)
        self.log = workdir / f"board-log-{id(self)}.txt"
        master, self._slave = os.openpty()
        tty.setraw(self._slave)  # no echo, no line-end translation
        self.url = os.ttyname(self._slave)
        self.proc = subprocess.Popen(
            [str(program), "stream", "--input", str(self.trial_file), "--fd", str(master), "--format", fmt,
             "--baud", str(baud), "--seconds", str(seconds), "--t0", str(t0), "--log", str(self.log)],
            pass_fds=(master,), stderr=subprocess.PIPE)
        os.close(master)

    def sent(self, n_channels: int):
        """What the board has sent so far: (readings [(t, values)], spike steps [(t, spikes)], parser)."""
        from lava_proprio.sensors.protocol import LineParser

        parser = LineParser(n_channels, spikes=True)
        readings = parser.feed(self.log.read_bytes())
        return readings, parser.pop_spikes(), parser

    def close(self) -> str:
        """Stop the board; returns its report (lines sent, dropped)."""
        if self.proc.poll() is None:
            self.proc.terminate()
        _, err = self.proc.communicate(timeout=10)
        if self._slave is not None:
            os.close(self._slave)
            self._slave = None
        return err.decode(errors="replace")

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
